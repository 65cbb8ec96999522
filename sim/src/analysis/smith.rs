//! The Smith predictor with a fixed model delay `tau_m` (`[outer.params] assumed_delay_s`):
//! the law's linear form contains a delay, so the loop is
//!
//! ```text
//! L(s) = G1(s) e^{-s tau},   G1 = s_e C Gcl / (1 + k C Gcl (1 - e^{-s tau_m}))
//! ```
//!
//! with `C = kp + ki/s`, `k` the model's gain factor and `s_e` the error scale. `G1` is not
//! rational, so its frequency response is evaluated directly on a grid fine enough for the
//! model delay (`dw <= 0.02 / tau_m`) and a log grid (500 per decade), crossovers refined with
//! Brent, and the phase unwrapped along the grid.
//!
//! Stability with the exact delays. At `tau = tau_m` the loop is the one whose model delay
//! follows the loop's (`LoopModel::open_loop`, a rational `G0` times one delay), whose
//! stability the root-counting test of [`super::margins`] decides. As `tau` moves away from
//! `tau_m` (with `tau_m` fixed), closed-loop roots cross the imaginary axis only where
//! `G1(jw) e^{-jw tau} = -1`, i.e. at a gain crossover `w_i` of `G1` (`|G1(jw_i)| = 1`) and
//! `tau = (arg G1(jw_i) + pi + 2 pi m) / w_i`. The nearest such delays on either side of
//! `tau_m` bound the interval of plant delays `(lo, hi)` around `tau_m` that keeps the loop
//! stable; the loop is of retarded type (`C Gcl` strictly proper), so no root comes in from
//! infinity. Beyond the interval it may regain stability (stability switches); that is not
//! followed.

use super::error::{check_delay, AnalysisError, Refusal, Result};
use super::margins::is_stable_exact;
use super::model::LoopModel;
use super::roots1d::brent;
use super::tf::Tf;
use crate::model::LinearLaw;
use nalgebra::Complex;
use serde::Serialize;
use std::f64::consts::PI;

/// A gain crossover of `G1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossover {
    /// rad/s.
    pub w_rad_s: f64,
    /// Unwrapped phase of `G1` there, rad.
    pub phase_rad: f64,
}

/// The loop with a fixed model delay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedModelDelay {
    /// `tau_m`, s.
    pub model_delay_s: f64,
    /// `k`.
    pub model_gain_factor: f64,
    /// Closed loop stable when the plant's delay equals the model's.
    pub stable_at_model_delay: bool,
    /// Plant delays `(lo, hi)` around `tau_m` that keep the loop stable, s (`hi = None`:
    /// any larger delay); `None` when unstable at `tau_m`.
    pub stable_interval_s: Option<(f64, Option<f64>)>,
    /// All gain crossovers of `G1`.
    pub crossovers: Vec<Crossover>,
    /// Frequency range searched, rad/s.
    pub w_range: (f64, f64),
}

/// Margins of the fixed-model-delay loop at one plant delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedDelayPoint {
    /// Plant delay, s.
    pub delay_s: f64,
    /// Inside the stable interval.
    pub stable: bool,
    /// Phase margin of smallest magnitude, deg (`None`: no gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that phase margin, rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Extra plant delay tolerated, s (`None`: any; 0 when unstable).
    pub delay_margin_s: Option<f64>,
}

fn smith_parts(model: &LoopModel) -> Result<(Tf, f64, f64)> {
    let LinearLaw::Smith {
        model_gain_factor, ..
    } = model.outer
    else {
        return Err(AnalysisError::InvalidInput(Refusal::NotSmith));
    };
    let cg = model.smith_primary().series(&model.inner.closed_loop()?);
    Ok((cg, model_gain_factor, model.error_scale))
}

/// Step of the log grid of [`fixed_model_delay`]: 500 per decade.
fn grid_ratio() -> f64 {
    10f64.powf(1.0 / 500.0)
}

/// The fine step that resolves the model delay's ripple `e^{-j w tau_m}`.
fn fine_step(tau_m: f64) -> f64 {
    if tau_m > 0.0 {
        0.02 / tau_m
    } else {
        f64::INFINITY
    }
}

/// Start of the grid and the frequency past which it may stop: four decades below and one
/// above the corner frequencies of `C Gcl` and `1 / tau_m`.
fn grid_range(cg: &Tf, tau_m: f64) -> Result<(f64, f64)> {
    let mut corners: Vec<f64> = cg
        .poles()?
        .iter()
        .chain(cg.zeros()?.iter())
        .map(|z| z.norm())
        .filter(|m| *m > 0.0 && m.is_finite())
        .collect();
    // a model delay's ripple far above the loop's corners is outside its band (and 1 / tau_m
    // of a negligible delay would take the grid where C Gcl is not representable)
    let loop_top = corners.iter().copied().fold(0.0, f64::max);
    if tau_m > 0.0 && (loop_top == 0.0 || 1.0 / tau_m < 1e6 * loop_top) {
        corners.push(1.0 / tau_m);
    }
    if corners.is_empty() {
        corners.push(1.0);
    }
    let lo = 1e-4 * corners.iter().copied().fold(f64::INFINITY, f64::min);
    let top = 10.0 * corners.iter().copied().fold(0.0, f64::max);
    Ok((lo, top))
}

/// Frequencies [`fixed_model_delay`] takes for `model` with the model delay `tau_m`, from
/// where its ripple can reach `|G1| = 1` (above `lo`, below `100 top`) on a coarse scan.
pub fn grid_size(model: &LoopModel, tau_m: f64) -> Result<f64> {
    let (cg, k, se) = smith_parts(model)?;
    let (lo, top) = grid_range(&cg, tau_m)?;
    let mut w = lo;
    let mut last_loud = lo;
    while w < 100.0 * top {
        if !is_quiet(cg.freq(w).norm(), k, se) {
            last_loud = w;
        }
        w *= grid_ratio();
    }
    let decades = (100.0 * top / lo).log10();
    Ok((last_loud - lo) / fine_step(tau_m) + 500.0 * decades)
}

/// Most frequencies of all the fixed-model-delay grids of one analysis (the loop itself and
/// the mismatch region's cells): about 0.2 s each million here.
pub const MAX_SMITH_ANALYSIS_GRID: f64 = 3.5e6;

/// Refuses an analysis whose Smith grids would exceed [`MAX_SMITH_ANALYSIS_GRID`] (before any
/// of them is built), naming the delay and the largest one this loop takes.
pub fn check_analysis_size(model: &LoopModel, tau_m: f64, tau: f64) -> Result<()> {
    let mut total = grid_size(model, tau_m)?;
    let mut per_second = total / tau_m.max(f64::MIN_POSITIVE);
    for &k in &MISMATCH_GAINS {
        let m = with_model_gain(model, k);
        for &r in &MISMATCH_DELAY_RATIOS {
            let n = grid_size(&m, r * tau)?;
            total += n;
            per_second += n / tau.max(f64::MIN_POSITIVE);
        }
    }
    if total <= MAX_SMITH_ANALYSIS_GRID {
        return Ok(());
    }
    Err(AnalysisError::InvalidInput(Refusal::SmithAnalysisSize {
        tau_s: tau.max(tau_m),
        total,
        most: MAX_SMITH_ANALYSIS_GRID,
        max_delay_s: (MAX_SMITH_ANALYSIS_GRID / per_second).floor(),
    }))
}

fn with_model_gain(model: &LoopModel, k: f64) -> LoopModel {
    let mut m = model.clone();
    if let LinearLaw::Smith {
        ref mut model_gain_factor,
        ..
    } = m.outer
    {
        *model_gain_factor = k;
    }
    m
}

/// Most frequencies of one fixed-model-delay grid.
pub const MAX_SMITH_GRID: u64 = 4_000_000;

/// Where `|C Gcl| = c` keeps `|G1| <= s_e c / (1 - 2 k c)` below 1/2 and the model delay's
/// ripple in `arg G1` within 0.26 rad: no crossover, and the phase unwraps on the log grid.
fn is_quiet(c: f64, k: f64, se: f64) -> bool {
    let ripple = 2.0 * k.abs() * c;
    ripple < 0.25 && se * c / (1.0 - ripple) < 0.5
}

/// `G1(jw)`.
fn g1(cg: &Tf, k: f64, se: f64, tau_m: f64, w: f64) -> Complex<f64> {
    g1_of(cg.freq(w), k, se, tau_m, w)
}

/// `G1(jw)` from `C Gcl(jw) = c`.
fn g1_of(c: Complex<f64>, k: f64, se: f64, tau_m: f64, w: f64) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    se * c / (one + k * c * (one - Complex::from_polar(1.0, -w * tau_m)))
}

/// Whether the loop is stable when the plant delay equals the model delay `tau_m`: there the
/// Smith loop is its tracking form (the law without an assumed delay).
fn stable_at_model_delay(model: &LoopModel, tau_m: f64) -> Result<bool> {
    let mut tracking = model.clone();
    if let LinearLaw::Smith {
        ref mut assumed_delay_s,
        ..
    } = tracking.outer
    {
        *assumed_delay_s = None;
    }
    is_stable_exact(&tracking.open_loop()?, tau_m)
}

/// The interval of plant delays around `tau_m` that no crossover's phase reaches -180 deg in:
/// from the largest such delay below (at least 0) to the smallest above, if any.
fn stable_interval(crossovers: &[Crossover], tau_m: f64) -> (f64, Option<f64>) {
    let mut below = 0.0f64;
    let mut above: Option<f64> = None;
    for c in crossovers {
        // tau = (phi + pi + 2 pi m) / w for integer m
        let base = (c.phase_rad + PI) / c.w_rad_s;
        let period = 2.0 * PI / c.w_rad_s;
        let m = ((tau_m - base) / period).floor();
        let t_lo = base + m * period;
        let t_hi = t_lo + period;
        let (t_lo, t_hi) = if t_lo >= tau_m {
            (t_lo - period, t_lo)
        } else {
            (t_lo, t_hi)
        };
        if t_lo >= 0.0 {
            below = below.max(t_lo);
        }
        above = Some(above.map_or(t_hi, |a: f64| a.min(t_hi)));
    }
    (below, above)
}

/// Analyses the Smith loop of `model` with its model delay fixed at `tau_m`.
pub fn fixed_model_delay(model: &LoopModel, tau_m: f64) -> Result<FixedModelDelay> {
    check_delay(tau_m)?;
    let (cg, k, se) = smith_parts(model)?;
    let stable = stable_at_model_delay(model, tau_m)?;
    let (lo, top) = grid_range(&cg, tau_m)?;
    let ratio = grid_ratio();
    let dw_max = fine_step(tau_m);
    let lm = |w: f64| g1(&cg, k, se, tau_m, w).norm().ln();
    let mut crossovers = Vec::new();
    let mut w = lo;
    let mut c_now = cg.freq(w);
    let mut v = g1_of(c_now, k, se, tau_m, w);
    let mut phase = v.arg();
    let mut steps: u64 = 0;
    loop {
        // the model delay's ripple needs the fine step only where it can reach |G1| = 1
        // (the log step is tried first from a quiet point: one evaluation a step there)
        let w_log = w * ratio;
        let w_fine = w_log.min(w + dw_max);
        let quiet_log = (w_fine < w_log && is_quiet(c_now.norm(), k, se))
            .then(|| cg.freq(w_log))
            .filter(|c| is_quiet(c.norm(), k, se));
        let (w_next, c_next) = match quiet_log {
            Some(c_log) => (w_log, c_log),
            None => (w_fine, cg.freq(w_fine)),
        };
        let v_next = g1_of(c_next, k, se, tau_m, w_next);
        let dphi = (v_next / v).arg();
        let phase_next = phase + dphi;
        let (a, b) = (v.norm().ln(), v_next.norm().ln());
        if a.signum() != b.signum() || b == 0.0 {
            let wc = if b == 0.0 {
                w_next
            } else {
                brent(&lm, w, w_next, 1e-13)?
            };
            let vc = g1(&cg, k, se, tau_m, wc);
            let p = phase + (vc / v).arg();
            crossovers.push(Crossover {
                w_rad_s: wc,
                phase_rad: p,
            });
        }
        w = w_next;
        c_now = c_next;
        v = v_next;
        phase = phase_next;
        steps += 1;
        if steps > MAX_SMITH_GRID {
            return Err(AnalysisError::InvalidInput(Refusal::SmithGrid {
                tau_m_s: tau_m,
                most: MAX_SMITH_GRID,
            }));
        }
        if w >= top {
            // |G1| <= s_e |C Gcl| / (1 - 2 k |C Gcl|) stays below 1 from here when C Gcl
            // falls off: stop once that bound is below 1/2 and decreasing
            let c = cg.freq(w).norm();
            let c2 = cg.freq(w * 2.0).norm();
            if 2.0 * k * c < 0.5 && se * c / (1.0 - 2.0 * k * c) < 0.5 && c2 < c {
                break;
            }
        }
    }
    let stable_interval_s = stable.then(|| stable_interval(&crossovers, tau_m));
    Ok(FixedModelDelay {
        model_delay_s: tau_m,
        model_gain_factor: k,
        stable_at_model_delay: stable,
        stable_interval_s,
        crossovers,
        w_range: (lo, w),
    })
}

impl FixedModelDelay {
    /// Margins at plant delay `tau`.
    pub fn at(&self, tau: f64) -> FixedDelayPoint {
        let stable = self.stable_interval_s.is_some_and(|(lo, hi)| {
            tau >= lo && (tau > lo || lo == 0.0) && hi.is_none_or(|h| tau < h)
        });
        let mut pm: Option<(f64, f64)> = None;
        for c in &self.crossovers {
            let ph = c.phase_rad - c.w_rad_s * tau;
            let m = (ph + PI).rem_euclid(2.0 * PI) - PI; // (phase mod 360) - 180, in [-180, 180)
            let m_deg = m.to_degrees();
            if pm.is_none_or(|(p, _)| m_deg.abs() < p.abs()) {
                pm = Some((m_deg, c.w_rad_s));
            }
        }
        let dm = if !stable {
            Some(0.0)
        } else {
            self.stable_interval_s
                .and_then(|(_, hi)| hi)
                .map(|h| (h - tau).max(0.0))
        };
        FixedDelayPoint {
            delay_s: tau,
            stable,
            phase_margin_deg: pm.map(|p| p.0),
            gain_crossover_rad_s: pm.map(|p| p.1),
            delay_margin_s: dm,
        }
    }
}

/// One cell of the mismatch region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MismatchCell {
    /// `k`.
    pub model_gain_factor: f64,
    /// `tau_m / tau`.
    pub delay_ratio: f64,
    /// `tau_m`, s.
    pub model_delay_s: f64,
    /// Stable at the plant delay.
    pub stable: bool,
    /// Extra plant delay tolerated, s (`None`: any).
    pub delay_margin_s: Option<f64>,
}

/// Default grid of the mismatch region: model gain factors.
pub const MISMATCH_GAINS: [f64; 9] = [0.5, 0.67, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0];
/// Default grid of the mismatch region: model delay over plant delay.
pub const MISMATCH_DELAY_RATIOS: [f64; 9] = [0.0, 0.5, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0];

/// Stability over model gain x model delay at plant delay `tau` (the region of mismatch the
/// Smith predictor tolerates).
pub fn mismatch_region(
    model: &LoopModel,
    tau: f64,
    gains: &[f64],
    ratios: &[f64],
) -> Result<Vec<MismatchCell>> {
    check_delay(tau)?;
    let mut out = Vec::new();
    for &k in gains {
        let m = with_model_gain(model, k);
        for &r in ratios {
            let fd = fixed_model_delay(&m, r * tau)?;
            let p = fd.at(tau);
            out.push(MismatchCell {
                model_gain_factor: k,
                delay_ratio: r,
                model_delay_s: r * tau,
                stable: p.stable,
                delay_margin_s: p.delay_margin_s,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_smith(k: f64) -> LoopModel {
        let mut m = LoopModel::paper_reference();
        m.outer = LinearLaw::Smith {
            kp: 1.0,
            ki_per_s: 0.0,
            model_gain_factor: k,
            assumed_delay_s: None,
        };
        m
    }

    #[test]
    fn matched_model_has_no_crossover_of_the_delay() {
        // k = 1: the tracking open loop is zero, and with tau_m fixed G1 = C Gcl / (1 + C Gcl
        // - C Gcl e^{-s tau_m}): at tau = tau_m the loop is the delay-free one
        let m = paper_smith(1.0);
        assert!(m.open_loop().unwrap().num.is_zero());
        let fd = fixed_model_delay(&m, 2.0).unwrap();
        assert!(fd.stable_at_model_delay);
        let (lo, hi) = fd.stable_interval_s.unwrap();
        assert!(lo < 2.0 && hi.unwrap() > 2.0, "{lo} {hi:?}");
        assert!(fd.at(2.0).stable);
    }

    #[test]
    fn zero_model_delay_is_the_plain_loop() {
        // tau_m = 0: G1 = C Gcl, the paper loop: critical delay 0.9897 s
        let m = paper_smith(1.0);
        let fd = fixed_model_delay(&m, 0.0).unwrap();
        let (lo, hi) = fd.stable_interval_s.unwrap();
        assert_eq!(lo, 0.0);
        let want = crate::analysis::margins::all_margins(
            &LoopModel::paper_reference().open_loop().unwrap(),
            0.0,
        )
        .unwrap()
        .delay_margin_s;
        assert!((hi.unwrap() - want).abs() < 1e-9, "{hi:?} vs {want}");
    }

    #[test]
    fn stable_intervals_match_python_control_pade_reference() {
        // tools/make_smith_fixtures.py: stability from the poles with both delays replaced by
        // Pade order 14 (order 10 agreeing on the scan grid), edges by bisection. Tolerance
        // 1e-6 s: the Pade approximants' phase error at the crossover (~1.3 rad/s x 3 s) is
        // far below that at order 14, the bisection is to 1e-11 s.
        let path = format!(
            "{}/../tests/fixtures/analysis/smith.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let cases = v["cases"].as_array().unwrap();
        assert!(cases.len() >= 5);
        for c in cases {
            let k = c["k"].as_f64().unwrap();
            let tau_m = c["tau_m"].as_f64().unwrap();
            let fd = fixed_model_delay(&paper_smith(k), tau_m).unwrap();
            let (lo, hi) = fd.stable_interval_s.unwrap();
            assert!(
                (lo - c["lo"].as_f64().unwrap()).abs() < 1e-6,
                "{c}: lo {lo}"
            );
            match c["hi"].as_f64() {
                // the reference scans up to 3 tau_m + 2 s
                None => assert!(hi.is_none_or(|h| h > 3.0 * tau_m + 2.0), "{c}: hi {hi:?}"),
                Some(want) => assert!((hi.unwrap() - want).abs() < 1e-6, "{c}: hi {hi:?}"),
            }
        }
    }
}
