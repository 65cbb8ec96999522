//! Gain, phase and delay margins of `L(s) = G0(s) e^{-s tau}` with the exact delay, all
//! crossovers, exact-delay closed-loop stability, and the critical delay of Pade loops.
//!
//! Conventions follow python-control `stability_margins`: the reported gain margin is the one
//! closest to 0 dB among all phase crossovers, the phase margin the smallest in magnitude
//! (`PM = (phase mod 360) - 180`). The delay margin follows MATLAB `allmargin`: per gain
//! crossover `PM_i / w_i` with `PM_i` in rad taken into (0, 2 pi], minimum over crossovers,
//! 0 when the closed loop is already unstable, infinite without gain crossover.

use super::error::{check_delay, finite, AnalysisError, Breakdown, Refusal, Result, Uncovered};
use super::freq::{logspace, LoopFreq};
use super::pade::{check_order, pade};
use super::roots1d::brent;
use super::tf::Tf;
use nalgebra::Complex;
use std::f64::consts::PI;

/// Search settings; the defaults are what every public entry point uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginOptions {
    /// Log-grid density used to bracket crossovers (default 500 per decade).
    pub points_per_decade: usize,
    /// Phase crossovers are searched only up to the frequency beyond which `|L|` stays below
    /// `min(1, max|L|)` times this many dB (default -80 dB): with a delay there are infinitely
    /// many, and those past it have gain margins above 80 dB.
    pub phase_floor_db: f64,
    /// Relative accuracy of refined crossover frequencies (default 1e-13).
    pub xtol_rel: f64,
}

impl Default for MarginOptions {
    fn default() -> Self {
        Self {
            points_per_decade: 500,
            phase_floor_db: -80.0,
            xtol_rel: 1e-13,
        }
    }
}

/// A frequency where `|L(jw)| = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainCrossover {
    /// rad/s.
    pub w: f64,
    /// Unwrapped phase of L there, degrees.
    pub phase_deg: f64,
    /// `(phase mod 360) - 180`, degrees, in [-180, 180).
    pub phase_margin_deg: f64,
    /// Extra delay that puts this crossover on -1: `PM_i / w_i`, PM_i in (0, 2 pi] rad.
    pub delay_margin_s: f64,
}

/// A frequency where the phase of L is -180 deg modulo 360.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseCrossover {
    /// rad/s.
    pub w: f64,
    /// `|L(jw)|` there.
    pub mag: f64,
    /// `1/|L|` (linear).
    pub gain_margin: f64,
    /// `-20 log10 |L|`.
    pub gain_margin_db: f64,
}

/// Everything `allmargin` reports, plus exact-delay closed-loop stability.
#[derive(Debug, Clone, PartialEq)]
pub struct AllMargins {
    /// Dead time of the analysed loop, s.
    pub tau: f64,
    /// All gain crossovers in the search range, ascending.
    pub gain_crossovers: Vec<GainCrossover>,
    /// Phase crossovers in the search range, ascending.
    pub phase_crossovers: Vec<PhaseCrossover>,
    /// Gain margin (linear) closest to 0 dB; `None` = infinite (no phase crossover).
    pub gain_margin: Option<f64>,
    /// Frequency of that gain margin.
    pub phase_crossover_w: Option<f64>,
    /// Phase margin of smallest magnitude, degrees; `None` = infinite (no gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that phase margin.
    pub gain_crossover_w: Option<f64>,
    /// Additional delay the loop tolerates, s: 0 if unstable, infinite if no gain crossover.
    pub delay_margin_s: f64,
    /// Gain crossover that sets the delay margin.
    pub delay_margin_w: Option<f64>,
    /// Closed-loop stability with the exact delay.
    pub stable: bool,
    /// Frequency range searched, rad/s.
    pub w_range: (f64, f64),
}

impl AllMargins {
    /// Gain margin in dB (`None` = infinite).
    pub fn gain_margin_db(&self) -> Option<f64> {
        self.gain_margin.map(|g| 20.0 * g.log10())
    }
}

/// Refuses loops the counting argument cannot handle: improper ones and neutral-type loops
/// (`|L(inf)| >= 1` with a delay), whose root chains hug the imaginary axis.
fn check_covered(g0: &Tf, tau: f64) -> Result<()> {
    match g0.relative_degree() {
        None => Ok(()),
        Some(r) if r < 0 => Err(AnalysisError::LoopNotCovered(Uncovered::Improper)),
        Some(0) if tau > 0.0 && (g0.num.leading() / g0.den.leading()).abs() >= 1.0 => {
            Err(AnalysisError::LoopNotCovered(Uncovered::Neutral))
        }
        Some(_) => Ok(()),
    }
}

/// All margins of `G0(s) e^{-s tau}` with default options.
pub fn all_margins(g0: &Tf, tau: f64) -> Result<AllMargins> {
    all_margins_with(g0, tau, &MarginOptions::default())
}

/// Gain crossovers of G0 on `[lo, hi]` (independent of the delay).
fn gain_crossover_freqs(f: &LoopFreq, ws: &[f64], opts: &MarginOptions) -> Result<Vec<f64>> {
    let g0 = f.g0();
    if g0.num.is_zero() {
        return Ok(Vec::new());
    }
    let lm = |w: f64| f.mag(w).ln();
    let mut out = Vec::new();
    let vals: Vec<f64> = ws.iter().map(|&w| lm(w)).collect();
    for i in 0..ws.len() - 1 {
        let (a, b) = (vals[i], vals[i + 1]);
        if a == 0.0 {
            out.push(ws[i]);
        } else if a.signum() != b.signum() && b != 0.0 {
            out.push(brent(&lm, ws[i], ws[i + 1], opts.xtol_rel)?);
        }
    }
    if *vals.last().unwrap_or(&1.0) == 0.0 {
        out.push(*ws.last().unwrap_or(&1.0));
    }
    // Seeds from the exact polynomial |N(jw)|^2 - |D(jw)|^2 in w^2 catch tangencies and
    // features narrower than the grid spacing.
    let wpoly = g0.num.mag2_in_w2().sub(&g0.den.mag2_in_w2());
    if let (Some(_), Ok(roots)) = (wpoly.degree(), wpoly.roots()) {
        let (lo, hi) = (ws[0], ws[ws.len() - 1]);
        for x in roots {
            if x.re <= 0.0 || x.im.abs() > 1e-6 * x.re {
                continue;
            }
            let mut w = x.re.sqrt();
            // Newton polish of ln|G0| (falls back to the seed if it misbehaves)
            for _ in 0..20 {
                let h = 1e-7 * w;
                let d = (lm(w + h) - lm(w - h)) / (2.0 * h);
                if d == 0.0 || !d.is_finite() {
                    break;
                }
                let step = lm(w) / d;
                if !step.is_finite() || step.abs() > 0.1 * w {
                    break;
                }
                w -= step;
                if step.abs() < 1e-15 * w {
                    break;
                }
            }
            if w < lo || w > hi || lm(w).abs() > 1e-8 {
                continue;
            }
            if !out.iter().any(|&o| ((o - w) / w).abs() < 1e-6) {
                out.push(w);
            }
        }
    }
    out.sort_by(f64::total_cmp);
    Ok(out)
}

/// Phase crossovers of the exact-delay loop on the grid, truncated by `phase_floor_db`.
fn phase_crossover_freqs(f: &LoopFreq, ws: &[f64], opts: &MarginOptions) -> Result<Vec<f64>> {
    if f.g0().num.is_zero() {
        return Ok(Vec::new());
    }
    let mags: Vec<f64> = ws.iter().map(|&w| f.mag(w)).collect();
    let peak = mags.iter().copied().fold(0.0, f64::max);
    let floor = peak.min(1.0) * 10f64.powf(opts.phase_floor_db / 20.0);
    // last grid index whose magnitude is still above the floor
    let last = mags.iter().rposition(|&m| m >= floor).unwrap_or(0);
    let end = (last + 1).min(ws.len() - 1);
    let ph: Vec<f64> = ws[..=end].iter().map(|&w| f.phase(w)).collect();
    let mut out: Vec<f64> = Vec::new();
    // a crossover found twice lies on the grid point two neighbouring cells share, so a
    // duplicate is looked for from the previous cell's first crossover on
    let mut this_cell = 0;
    for i in 0..end {
        if out.len() >= MAX_PHASE_CROSSOVERS {
            break;
        }
        let previous_cell = this_cell;
        this_cell = out.len();
        // targets -pi + 2 pi k strictly between or at the left end of the interval
        let (a, b) = (ph[i], ph[i + 1]);
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let k_lo = ((lo + PI) / (2.0 * PI)).ceil() as i64;
        let k_hi = ((hi + PI) / (2.0 * PI)).floor() as i64;
        for k in k_lo..=k_hi {
            if out.len() >= MAX_PHASE_CROSSOVERS {
                break;
            }
            let target = -PI + 2.0 * PI * k as f64;
            let g = |w: f64| f.phase(w) - target;
            let w = if g(ws[i]) == 0.0 {
                ws[i]
            } else if g(ws[i + 1]) == 0.0 {
                ws[i + 1]
            } else {
                match brent(&g, ws[i], ws[i + 1], opts.xtol_rel) {
                    Ok(w) => w,
                    Err(_) => continue,
                }
            };
            // a phase jump (pole or zero on the imaginary axis) is not a crossing
            if g(w).abs() > 1e-6 {
                continue;
            }
            if !out[previous_cell..]
                .iter()
                .any(|&o| ((o - w) / w).abs() < 1e-10)
            {
                out.push(w);
            }
        }
    }
    out.sort_by(f64::total_cmp);
    Ok(out)
}

/// `PM_i` in rad reduced into (0, 2 pi]: the extra phase lag that puts L(jw_i) on -1.
fn lag_to_minus_one(phase: f64) -> f64 {
    let r = (phase + PI).rem_euclid(2.0 * PI);
    if r == 0.0 {
        2.0 * PI
    } else {
        r
    }
}

/// At most this many phase crossovers are searched (lowest frequencies first): with a delay
/// they are infinitely many, and the later ones have ever larger gain margins.
pub const MAX_PHASE_CROSSOVERS: usize = 5000;

/// All margins with explicit search options.
pub fn all_margins_with(g0: &Tf, tau: f64, opts: &MarginOptions) -> Result<AllMargins> {
    check_delay(tau)?;
    check_covered(g0, tau)?;
    if opts.points_per_decade < 10 || !opts.phase_floor_db.is_finite() || opts.xtol_rel <= 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::MarginOptions));
    }
    let f = LoopFreq::new(g0, tau)?;
    let (lo, hi) = f.default_range();
    let ws = search_grid(&f, opts);
    let wgc = gain_crossover_freqs(&f, &ws, opts)?;
    let wpc = phase_crossover_freqs(&f, &ws, opts)?;
    let stable = stable_exact_with(&f, &wgc)?;

    let gain_crossovers: Vec<GainCrossover> = wgc
        .iter()
        .map(|&w| {
            let ph = f.phase(w);
            GainCrossover {
                w,
                phase_deg: ph.to_degrees(),
                phase_margin_deg: ph.to_degrees().rem_euclid(360.0) - 180.0,
                delay_margin_s: lag_to_minus_one(ph) / w,
            }
        })
        .collect();
    let phase_crossovers: Vec<PhaseCrossover> = wpc
        .iter()
        .map(|&w| {
            let mag = f.mag(w);
            PhaseCrossover {
                w,
                mag,
                gain_margin: 1.0 / mag,
                gain_margin_db: -20.0 * mag.log10(),
            }
        })
        .collect();
    let gm = phase_crossovers
        .iter()
        .filter(|p| p.mag > 0.0)
        .min_by(|a, b| a.mag.ln().abs().total_cmp(&b.mag.ln().abs()));
    let pm = gain_crossovers.iter().min_by(|a, b| {
        a.phase_margin_deg
            .abs()
            .total_cmp(&b.phase_margin_deg.abs())
    });
    let dm = gain_crossovers
        .iter()
        .min_by(|a, b| a.delay_margin_s.total_cmp(&b.delay_margin_s));
    let (delay_margin_s, delay_margin_w) = if !stable {
        (0.0, None)
    } else {
        match dm {
            Some(d) => (d.delay_margin_s, Some(d.w)),
            None => (f64::INFINITY, None),
        }
    };
    Ok(AllMargins {
        tau,
        gain_margin: gm.map(|p| p.gain_margin),
        phase_crossover_w: gm.map(|p| p.w),
        phase_margin_deg: pm.map(|g| g.phase_margin_deg),
        gain_crossover_w: pm.map(|g| g.w),
        gain_crossovers,
        phase_crossovers,
        delay_margin_s,
        delay_margin_w,
        stable,
        w_range: (lo, hi),
    })
}

/// Sign of `Re(ds/dtau)` of the characteristic root through `s = j w` at delay `tau`, for
/// `D(s) + N(s) e^{-s tau} = 0`: `ds/dtau = s N e^{-s tau} / (D' + (N' - tau N) e^{-s tau})`.
fn crossing_direction(g0: &Tf, w: f64, tau: f64) -> f64 {
    let s = Complex::new(0.0, w);
    let e = Complex::from_polar(1.0, -w * tau);
    let n = g0.num.eval_complex(s);
    let dn = g0.num.derivative().eval_complex(s);
    let dd = g0.den.derivative().eval_complex(s);
    let v = s * n * e / (dd + (dn - n * tau) * e);
    // a tangential crossing (Re = 0) is counted as destabilising: the conservative choice
    if v.re >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// Exact-delay stability by root counting: unstable roots of `D + N` at tau = 0, then each
/// crossing of the imaginary axis (only at gain crossovers, at delays
/// `tau_ik = (PM_i + 2 pi k)/w_i`) adds or removes a conjugate pair by its direction.
fn stable_exact_with(f: &LoopFreq, wgc: &[f64]) -> Result<bool> {
    let g0 = f.g0();
    let tau = f.tau();
    let mut count = g0.char_poly().count_unstable()? as i64;
    if tau > 0.0 {
        for &w in wgc {
            let first = lag_to_minus_one(f.phase_g0(w)) / w;
            let period = 2.0 * PI / w;
            if first > tau * (1.0 + 1e-12) {
                continue;
            }
            // crossings at first + k period <= tau; the direction does not depend on k
            // (Cooke & van den Driessche 1986: its sign is that of d(|D|^2 - |N|^2)/dw)
            let k_max = ((tau - first) / period + 1e-12).floor();
            let tk = first + k_max * period;
            if ((tk - tau) / tau).abs() < 1e-10 {
                return Ok(false); // a root sits on the imaginary axis
            }
            if k_max > 1e15 {
                return Err(AnalysisError::Numerical(Breakdown::TooManyCrossings));
            }
            let dir = crossing_direction(g0, w, first);
            // Checked: many crossovers with up to 1e15 crossings each overflow an i64 (in a
            // release build that wrapped silently into a wrong verdict).
            count = (k_max as i64 + 1)
                .checked_mul(2 * dir as i64)
                .and_then(|n| count.checked_add(n))
                .ok_or(AnalysisError::Numerical(Breakdown::TooManyCrossings))?;
        }
    }
    Ok(count == 0)
}

/// The log grid of the margin search over the loop's default range.
fn search_grid(f: &LoopFreq, opts: &MarginOptions) -> Vec<f64> {
    let (lo, hi) = f.default_range();
    // In f64 until clamped: a range of more decades than a usize holds (hi / lo = inf) took
    // the cast to usize::MAX, and the + 1 wrapped to a 2-point grid in a release build.
    let n = ((hi / lo).log10() * opts.points_per_decade as f64).ceil() + 1.0;
    let n = if n.is_nan() { 2.0 } else { n.clamp(2.0, 2e6) };
    logspace(lo, hi, n as usize)
}

/// Closed-loop stability of `1 + G0 e^{-s tau} = 0` with the exact delay, as
/// [`all_margins`] decides it (from the gain crossovers alone: the phase crossovers, many
/// with a long delay, are not searched).
pub fn is_stable_exact(g0: &Tf, tau: f64) -> Result<bool> {
    let opts = MarginOptions::default();
    check_delay(tau)?;
    check_covered(g0, tau)?;
    let f = LoopFreq::new(g0, tau)?;
    let wgc = gain_crossover_freqs(&f, &search_grid(&f, &opts), &opts)?;
    stable_exact_with(&f, &wgc)
}

/// Smallest total delay at which the closed loop is unstable: 0 if already unstable without
/// delay, `None` if it stays stable for every delay (no gain crossover).
pub fn critical_delay(g0: &Tf) -> Result<Option<f64>> {
    let m = all_margins(g0, 0.0)?;
    Ok(if m.delay_margin_s.is_finite() {
        Some(m.delay_margin_s)
    } else {
        None
    })
}

/// Largest real part of the closed-loop poles of `1 + G0 Pade_r(tau)`.
pub fn pade_max_real_pole(g0: &Tf, tau: f64, r: usize) -> Result<f64> {
    let l = g0.series(&pade(tau, r)?);
    l.char_poly().max_real_root()
}

/// Critical delay of the Pade-approximated loop of order `r`: scan `tau` for the first loss
/// of stability (max real part of the closed-loop poles crossing 0), then bisection to
/// 1e-12 relative. `None` if no crossing up to 100 times the exact critical delay.
pub fn pade_critical_delay(g0: &Tf, r: usize) -> Result<Option<f64>> {
    check_order(r)?;
    check_covered(g0, 0.0)?;
    if !g0.char_poly().is_hurwitz()? {
        return Ok(Some(0.0));
    }
    // Pade_r lags less than the true delay, so its critical delay is beyond the exact one:
    // the exact value sets the scan scale. No gain crossover: |Pade| = 1, so never unstable.
    let Some(exact) = critical_delay(g0)? else {
        return Ok(None);
    };
    let fmax = |tau: f64| pade_max_real_pole(g0, tau, r);
    let mut prev = 0.0;
    let mut tau = 0.0;
    let tau_max = 100.0 * exact;
    while tau < tau_max {
        let step = (exact / 200.0).max(0.005 * tau);
        tau = (tau + step).min(tau_max);
        if fmax(tau)? >= 0.0 {
            // max Re is continuous in tau: bisect for its zero
            let mut a = prev;
            let mut b = tau;
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if (b - a) <= 1e-12 * b || m == a || m == b {
                    break;
                }
                if fmax(m)? >= 0.0 {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Ok(Some(0.5 * (a + b)));
        }
        prev = tau;
    }
    Ok(None)
}

/// Closed-form cross-check of [`pade_critical_delay`]: at each gain crossover solve
/// `lag_r(w tau) = PM_i` for tau (the Pade lag is monotone in `w tau`).
pub fn pade_critical_delay_by_phase(g0: &Tf, r: usize) -> Result<Option<f64>> {
    check_order(r)?;
    let m = all_margins(g0, 0.0)?;
    if !m.stable {
        return Ok(Some(0.0));
    }
    let mut best: Option<f64> = None;
    for gc in &m.gain_crossovers {
        let need = lag_to_minus_one(gc.phase_deg.to_radians());
        if need >= r as f64 * PI {
            continue;
        }
        let g = |x: f64| super::pade::pade_phase_lag(r, x).unwrap_or(f64::NAN) - need;
        let mut hi = need.max(1e-9);
        while g(hi) < 0.0 {
            hi *= 2.0;
            if hi > 1e12 {
                break;
            }
        }
        if let Ok(x) = brent(&g, 0.0, hi, 1e-14) {
            let t = x / gc.w;
            best = Some(best.map_or(t, |b: f64| b.min(t)));
        }
    }
    Ok(best)
}

/// Rejects NaN in a list of delays.
pub fn check_delays(taus: &[f64]) -> Result<()> {
    for &t in taus {
        finite("delay", t)?;
        check_delay(t)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_g0() -> Tf {
        // kp Gcl with Kc Km = 0.5, Tc = 0.2, Tm = 1, kp = 1
        Tf::from_descending(&[0.1, 0.5], &[0.2, 0.3, 0.5]).unwrap()
    }

    #[test]
    fn paper_numbers() {
        let m = all_margins(&paper_g0(), 0.1).unwrap();
        assert_eq!(format!("{:.1}", m.gain_margin_db().unwrap()), "27.8");
        assert_eq!(format!("{:.1}", m.phase_margin_deg.unwrap()), "88.3");
        assert!((m.gain_crossover_w.unwrap() - 3f64.sqrt()).abs() < 1e-12);
        assert!(m.stable);
        let m6 = all_margins(&paper_g0(), 0.6).unwrap();
        assert_eq!(format!("{:.2}", m6.gain_margin_db().unwrap()), "3.74");
        assert_eq!(format!("{:.1}", m6.phase_margin_deg.unwrap()), "38.7");
        let crit = critical_delay(&paper_g0()).unwrap().unwrap();
        assert!(crit > 0.6);
        // delay margins are consistent across delays
        assert!((m.delay_margin_s + 0.1 - crit).abs() < 1e-12);
        assert!((m6.delay_margin_s + 0.6 - crit).abs() < 1e-12);
        assert!(!is_stable_exact(&paper_g0(), crit + 1e-6).unwrap());
        assert!(is_stable_exact(&paper_g0(), crit - 1e-6).unwrap());
        // no delay: phase never reaches -180, so the gain margin is infinite
        let m0 = all_margins(&paper_g0(), 0.0).unwrap();
        assert_eq!(m0.gain_margin, None);
        assert!(m0.phase_crossovers.is_empty());
    }

    #[test]
    fn pade_critical_agrees_with_phase_solution() {
        for r in [1, 2, 3, 6, 12, 20] {
            let scan = pade_critical_delay(&paper_g0(), r).unwrap().unwrap();
            let closed = pade_critical_delay_by_phase(&paper_g0(), r)
                .unwrap()
                .unwrap();
            assert!(
                ((scan - closed) / closed).abs() < 1e-7,
                "r={r}: {scan} vs {closed}"
            );
        }
        let exact = critical_delay(&paper_g0()).unwrap().unwrap();
        let p20 = pade_critical_delay(&paper_g0(), 20).unwrap().unwrap();
        assert!(((p20 - exact) / exact).abs() < 1e-9);
        assert_eq!(
            pade_critical_delay(&paper_g0(), 0),
            Err(AnalysisError::PadeOrder(0))
        );
    }

    #[test]
    fn loops_without_gain_crossover_tolerate_any_delay() {
        let g = Tf::from_descending(&[0.5], &[1.0, 1.0]).unwrap();
        let m = all_margins(&g, 3.0).unwrap();
        assert!(m.stable);
        assert_eq!(m.phase_margin_deg, None);
        assert!(m.delay_margin_s.is_infinite());
        assert!(m.gain_margin.unwrap() > 1.0);
        assert_eq!(critical_delay(&g).unwrap(), None);
        assert_eq!(pade_critical_delay(&g, 5).unwrap(), None);
    }

    #[test]
    fn unstable_loops_have_zero_delay_margin() {
        // 0.5/(s-1): closed loop s - 0.5, unstable at any delay
        let g = Tf::from_descending(&[0.5], &[1.0, -1.0]).unwrap();
        let m = all_margins(&g, 0.2).unwrap();
        assert!(!m.stable);
        assert_eq!(m.delay_margin_s, 0.0);
        // 2/(s-1): stable without delay, DM = (pi/3)/sqrt(3)
        let g = Tf::from_descending(&[2.0], &[1.0, -1.0]).unwrap();
        let m = all_margins(&g, 0.0).unwrap();
        assert!(m.stable);
        assert!((m.delay_margin_s - PI / 3.0 / 3f64.sqrt()).abs() < 1e-12);
        assert!(!is_stable_exact(&g, 0.61).unwrap());
        assert!(is_stable_exact(&g, 0.60).unwrap());
    }

    #[test]
    fn rejects_bad_loops() {
        let improper = Tf::from_descending(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(matches!(
            all_margins(&improper, 0.1),
            Err(AnalysisError::LoopNotCovered(_))
        ));
        let neutral = Tf::from_descending(&[2.0, 1.0], &[1.0, 1.0]).unwrap();
        assert!(matches!(
            all_margins(&neutral, 0.1),
            Err(AnalysisError::LoopNotCovered(_))
        ));
        assert!(all_margins(&neutral, 0.0).is_ok());
        assert!(matches!(
            all_margins(&neutral, -1.0),
            Err(AnalysisError::NegativeDelay(_))
        ));
        assert!(all_margins(&neutral, f64::NAN).is_err());
        // zero loop: stable, nothing crosses
        let zero = Tf::new(
            super::super::poly::Poly::zero(),
            super::super::poly::Poly::constant(1.0),
        )
        .unwrap();
        let m = all_margins(&zero, 0.3).unwrap();
        assert!(m.stable && m.gain_margin.is_none() && m.phase_margin_deg.is_none());
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::analysis::poly::Poly;
    use proptest::prelude::*;

    fn loop_strategy() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, f64)> {
        (
            prop::collection::vec(-5.0f64..5.0, 1..=2),
            prop::collection::vec(0.1f64..5.0, 2..=4),
            0.0f64..1.5,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

        /// Exact-delay stability by crossing counts agrees with the roots of the order-20
        /// Pade loop (accurate far beyond the crossover frequencies here), away from the
        /// delays where a root sits on the imaginary axis.
        #[test]
        fn counting_agrees_with_pade20((num, den, tau) in loop_strategy()) {
            let g0 = Tf::new(Poly::new(num).unwrap(), Poly::new(den).unwrap()).unwrap();
            prop_assume!(g0.is_strictly_proper());
            let m = all_margins(&g0, tau).unwrap();
            let m0 = all_margins(&g0, 0.0).unwrap();
            // distance of tau from every crossing delay
            let near = m0.gain_crossovers.iter().any(|g| {
                let period = 2.0 * PI / g.w;
                let k = ((tau - g.delay_margin_s) / period).round();
                let tk = g.delay_margin_s + k * period;
                (tau - tk).abs() < 0.05 * tk.max(1e-3)
            });
            prop_assume!(!near);
            // Pade-20 is accurate (< 1 deg) for w tau < ~30: keep the crossovers there
            prop_assume!(m0.gain_crossovers.iter().all(|g| g.w * tau < 20.0));
            let pade_stable = pade_max_real_pole(&g0, tau, 20).unwrap() < 0.0;
            prop_assert_eq!(m.stable, pade_stable, "margins {:?}", m);
        }

        /// No input of finite coefficients makes the margin search panic (a panic fails the
        /// case), and what it answers is a typed error or margins whose every number is
        /// finite, or `None` / infinite where the documentation says so.
        #[test]
        fn never_panics(
            num in prop::collection::vec(-1e3f64..1e3, 0..=4),
            den in prop::collection::vec(-1e3f64..1e3, 1..=5),
            tau in 0.0f64..5.0,
        ) {
            let (Ok(n), Ok(d)) = (Poly::new(num), Poly::new(den)) else {
                return Ok(());
            };
            let Ok(g0) = Tf::new(n, d) else {
                return Ok(());
            };
            if let Ok(m) = all_margins(&g0, tau) {
                prop_assert_eq!(m.tau, tau);
                let (lo, hi) = m.w_range;
                prop_assert!(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi, "{:?}", m);
                let in_range = |w: f64| w.is_finite() && w > 0.0;
                for c in &m.gain_crossovers {
                    prop_assert!(in_range(c.w) && c.phase_deg.is_finite(), "{:?}", m);
                    prop_assert!((-180.0..180.0).contains(&c.phase_margin_deg), "{:?}", m);
                    prop_assert!(c.delay_margin_s.is_finite() && c.delay_margin_s >= 0.0, "{:?}", m);
                }
                for c in &m.phase_crossovers {
                    prop_assert!(in_range(c.w) && c.mag.is_finite() && c.mag >= 0.0, "{:?}", m);
                    prop_assert!(c.gain_margin_db.is_finite() || c.mag == 0.0, "{:?}", m);
                }
                let ascending = |ws: Vec<f64>| ws.windows(2).all(|p| p[0] <= p[1]);
                prop_assert!(ascending(m.gain_crossovers.iter().map(|c| c.w).collect()), "{:?}", m);
                prop_assert!(ascending(m.phase_crossovers.iter().map(|c| c.w).collect()), "{:?}", m);
                // `None` exactly when nothing crosses; a value is finite where there is one.
                prop_assert_eq!(m.phase_margin_deg.is_none(), m.gain_crossovers.is_empty());
                prop_assert_eq!(m.gain_crossover_w.is_none(), m.gain_crossovers.is_empty());
                let no_gm = m.phase_crossovers.iter().all(|c| c.mag == 0.0);
                prop_assert_eq!(m.gain_margin.is_none(), no_gm);
                prop_assert_eq!(m.phase_crossover_w.is_none(), no_gm);
                for v in [m.phase_margin_deg, m.gain_crossover_w, m.phase_crossover_w, m.delay_margin_w]
                    .into_iter()
                    .flatten()
                {
                    prop_assert!(v.is_finite(), "{:?}", m);
                }
                if let Some(g) = m.gain_margin {
                    prop_assert!(g > 0.0 && !g.is_nan(), "{:?}", m);
                }
                // The delay margin: 0 if unstable, infinite only without a gain crossover.
                prop_assert!(m.delay_margin_s >= 0.0, "{:?}", m);
                if !m.stable {
                    prop_assert_eq!(m.delay_margin_s, 0.0);
                }
                if m.delay_margin_s.is_infinite() {
                    prop_assert!(m.gain_crossovers.is_empty(), "{:?}", m);
                }
            }
            // finite when it is a value (the margin at tau = 0), else None
            if let Ok(Some(t)) = critical_delay(&g0) {
                prop_assert!(t.is_finite() && t >= 0.0, "{}", t);
            }
        }
    }
}
