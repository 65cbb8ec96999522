//! The **jitter margin** (Kao & Lincoln 2004, "Simple stability criteria for systems with
//! time-varying delays", Automatica 40; used for control co-design by Cervin et al. 2004):
//! with the loop `L(s) = G0(s) e^{-s tau0}` stable, the loop stays stable for any
//! time-varying extra delay `delta(t)` in `[0, J]` on top of `tau0` if
//! `|T(jw)| < 1 / (J w)` for all `w > 0`, `T = L / (1 + L)`. The largest such `J`,
//! `J = 1 / sup_w (w |T(jw)|)`, is [`jitter_margin`]. It is a sufficient condition (a small
//! gain bound on the delay operator), so the loop may tolerate more.
//!
//! This is the continuous-time margin: the camera's sampling and hold are not in it; the
//! sampled-data margin of a pipelined head is [`super::sampled_jitter`], and a single worker's
//! random delays are covered by the mean-square analysis of [`super::random`].
//!
//! The supremum is found on a grid (200 points per decade up to where `|G0| < 1e-8`, and
//! spacing at most 1/60 of the delay's ripple period `2 pi / tau0` where `|G0| >= 1e-4`; above
//! that the ripple of `|1 + L|` is below 1e-4 relative), its 40 largest local maxima refined
//! by golden-section search to 1e-13 relative, and the high-frequency end bounded: above
//! `w_top` (`|G0| < 1e-8`) `w |T| <= w |G0| / (1 - |G0|)`, whose limit is `|b_m / a_n|` for a
//! loop of relative degree one and 0 above; a biproper loop has `J = 0`.

use super::error::{check_delay, AnalysisError, Breakdown, Refusal, Result};
use super::freq::logspace;
use super::margins::all_margins;
use super::tf::Tf;
use nalgebra::Complex;

/// Largest grid the supremum search builds: a delay whose ripple needs more points (a loop
/// whose `|G0|` stays above 1e-4 up to `w` with `w tau0 > ~5e6`) is refused (InvalidInput);
/// the grid is streamed, not stored.
pub const MAX_JITTER_GRID: usize = 50_000_000;

/// A jitter margin and where it is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JitterMargin {
    /// `J`, s (0 for a biproper loop).
    pub j_s: f64,
    /// Frequency of the supremum of `w |T|`, rad/s (`None`: the high-frequency limit).
    pub w_rad_s: Option<f64>,
}

fn w_t(g0: &Tf, tau: f64, w: f64) -> f64 {
    let l = g0.eval(Complex::new(0.0, w)) * Complex::from_polar(1.0, -w * tau);
    w * (l / (l + 1.0)).norm()
}

pub(super) fn golden_max(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..200 {
        if (b - a).abs() <= 1e-13 * b.abs() {
            break;
        }
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc > fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

/// The margin of a loop that needs no search: infinite for a zero loop, 0 for a biproper one.
fn trivial_margin(g0: &Tf) -> Option<JitterMargin> {
    if g0.num.is_zero() {
        return Some(JitterMargin {
            j_s: f64::INFINITY,
            w_rad_s: None,
        });
    }
    let rel = g0.relative_degree().unwrap_or(1);
    if rel < 1 {
        return Some(JitterMargin {
            j_s: 0.0,
            w_rad_s: None,
        });
    }
    None
}

/// Adds the grid maxima of `val` over the frequencies `ws` to `cands` as brackets
/// `(value, a, b)`, streamed (the ripple grid is not stored): past 400 candidates only the
/// 40 largest are kept.
fn scan_maxima(
    cands: &mut Vec<(f64, f64, f64)>,
    val: &dyn Fn(f64) -> f64,
    ws: &mut dyn Iterator<Item = f64>,
) -> Result<()> {
    let (mut w0, mut v0) = (f64::NAN, f64::NEG_INFINITY);
    let (mut w1, mut v1) = (f64::NAN, f64::NEG_INFINITY);
    for w in ws {
        let v = val(w);
        if v.is_nan() {
            return Err(AnalysisError::Numerical(Breakdown::JitterNan));
        }
        if !w1.is_nan() && v1 >= v0 && v1 >= v {
            cands.push((v1, if w0.is_nan() { w1 } else { w0 }, w));
            if cands.len() >= 400 {
                cands.sort_by(|a, b| b.0.total_cmp(&a.0));
                cands.truncate(40);
            }
        }
        (w0, v0, w1, v1) = (w1, v1, w, v);
    }
    if !w1.is_nan() && v1 >= v0 {
        cands.push((v1, if w0.is_nan() { w1 } else { w0 }, w1));
    }
    Ok(())
}

/// The largest of the 40 best candidates, each refined by golden-section search, and
/// `tail_limit`: `(frequency, value)`, no frequency when the limit is the largest.
fn refine_maxima(
    mut cands: Vec<(f64, f64, f64)>,
    val: &dyn Fn(f64) -> f64,
    tail_limit: f64,
) -> (Option<f64>, f64) {
    cands.sort_by(|a, b| b.0.total_cmp(&a.0));
    cands.truncate(40);
    let mut best = (None, tail_limit);
    for (v0, a, b) in cands {
        let (w, v) = if b > a {
            golden_max(val, a, b)
        } else {
            (a, v0)
        };
        let (w, v) = if v0 > v { (0.5 * (a + b), v0) } else { (w, v) };
        if v > best.1 {
            best = (Some(w), v);
        }
    }
    best
}

/// `best` raised to the bound `w |G0| / (1 - |G0|)` of the tail above `w_top` where it is
/// larger.
fn bound_tail(
    mut best: (Option<f64>, f64),
    w_top: f64,
    mag: &dyn Fn(f64) -> f64,
) -> (Option<f64>, f64) {
    for w in logspace(w_top, w_top * 1e6, 1201) {
        let m = mag(w);
        let b = if m < 1.0 {
            w * m / (1.0 - m)
        } else {
            f64::INFINITY
        };
        if b > best.1 {
            best = (Some(w), b);
        }
    }
    best
}

/// The continuous jitter margin of `G0 e^{-s tau0}`; `None` when the nominal loop is
/// unstable (no margin exists).
pub fn jitter_margin(g0: &Tf, tau0: f64) -> Result<Option<JitterMargin>> {
    Ok(search(g0, tau0)?.map(|(m, _)| m))
}

/// Index ranges `(first, last)` of the delay's ripple grid, in the order scanned.
type Scanned = Vec<(usize, usize)>;

/// [`jitter_margin`], and the ranges of the delay's ripple grid it evaluated (what the bands
/// save, and that no point is evaluated twice: tested).
fn search(g0: &Tf, tau0: f64) -> Result<Option<(JitterMargin, Scanned)>> {
    check_delay(tau0)?;
    if !all_margins(g0, tau0)?.stable {
        return Ok(None);
    }
    if let Some(m) = trivial_margin(g0) {
        return Ok(Some((m, Vec::new())));
    }
    let rel = g0.relative_degree().unwrap_or(1);
    let tail_limit = if rel == 1 {
        (g0.num.leading() / g0.den.leading()).abs()
    } else {
        0.0
    };
    let mag = |w: f64| g0.eval(Complex::new(0.0, w)).norm();
    let f = super::freq::LoopFreq::new(g0, tau0)?;
    let (lo, hi0) = f.default_range();
    // four more decades, but not past where |G0(jw)| stops being a number
    let hi = (hi0 * 1e4).min(f.representable_limit()).max(hi0);
    let coarse = logspace(lo, hi, 200 * ((hi / lo).log10().ceil() as usize) + 2);
    // w_r: above it |G0| < 1e-4 (the delay's ripple of |1 + L| is below 1e-4 relative);
    // w_top: above it |G0| < 1e-8 (the tail, bounded)
    let above = |thr: f64| {
        coarse
            .iter()
            .rposition(|&w| mag(w) >= thr)
            .map_or(0, |i| (i + 1).min(coarse.len() - 1))
    };
    let w_r = coarse[above(1e-4)];
    let top_i = above(1e-8);
    let w_top = coarse[top_i];
    let val = |w: f64| w_t(g0, tau0, w);
    // candidate brackets (value, a, b) of grid maxima, streamed: the ripple grid is not stored
    let mut cands: Vec<(f64, f64, f64)> = Vec::new();
    let scan = |cands: &mut Vec<(f64, f64, f64)>, ws: &mut dyn Iterator<Item = f64>| {
        scan_maxima(cands, &val, ws)
    };
    scan(&mut cands, &mut coarse[..=top_i].iter().copied())?;
    let spacing = 2.0 * std::f64::consts::PI / tau0 / 60.0;
    let mut ripple = Vec::new();
    // a ripple slower than the whole range where |G0| >= 1e-4 is resolved by the coarse grid
    // (and a negligible delay's first ripple point would lie where |G0| overflows)
    if tau0 > 0.0 && spacing <= w_r {
        let n = (w_r / spacing).ceil();
        if n > MAX_JITTER_GRID as f64 {
            return Err(AnalysisError::InvalidInput(Refusal::JitterGrid {
                tau_s: tau0,
                w_rad_s: w_r,
                needed: n,
                most: MAX_JITTER_GRID,
            }));
        }
        // The ripple's grid where |G0| >= 0.1 first; above, only the bands where the bound
        // w |G0| / (1 - |G0|) (with 5 % for the coarse grid's step) reaches the best value
        // found: elsewhere no grid point could be the supremum.
        let w_loud = coarse[above(0.1)].min(w_r);
        let n_loud = (w_loud / spacing).ceil().min(n) as usize;
        scan(&mut cands, &mut (1..=n_loud).map(|i| i as f64 * spacing))?;
        ripple.push((1, n_loud));
        let best = cands.iter().map(|c| c.0).fold(tail_limit, f64::max);
        let reach = |w: f64| {
            let m = mag(w);
            m >= 1.0 || 1.05 * w * m / (1.0 - m) >= best
        };
        let mut i = n_loud + 1;
        let n = n as usize;
        for pair in coarse.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if b <= w_loud || a >= w_r || !(reach(a) || reach(b)) {
                continue;
            }
            let last = ((b.min(w_r) / spacing).ceil() as usize).min(n);
            let first = i.max((a / spacing).floor() as usize);
            if first <= last {
                scan(&mut cands, &mut (first..=last).map(|k| k as f64 * spacing))?;
                ripple.push((first, last));
                i = last + 1;
            }
        }
    }
    let best = refine_maxima(cands, &val, tail_limit);
    let best = bound_tail(best, w_top, &mag);
    if !best.1.is_finite() {
        return Err(AnalysisError::Numerical(Breakdown::JitterSupNotFinite));
    }
    let margin = JitterMargin {
        j_s: if best.1 > 0.0 {
            1.0 / best.1
        } else {
            f64::INFINITY
        },
        w_rad_s: best.0,
    };
    Ok(Some((margin, ripple)))
}

/// The largest nominal delay `m` whose spread `[a m, b m]` (`0 < a <= 1 <= b`: a delay
/// distribution that scales with its nominal, as a lognormal's quantiles with the median) the
/// jitter margin covers: `J(a m) >= (b - a) m`, so that any time-varying delay in the spread
/// keeps the loop stable (Kao-Lincoln, sufficient). `None` when the loop is stable for every
/// delay (no limit) or unstable without delay.
///
/// Found by a scan of 64 points up to `c / a` (`c` the continuous delay margin) and bisection
/// of the first sign change of `J(a m) - (b - a) m` to 1e-9 s.
pub fn jitter_limit(g0: &Tf, a: f64, b: f64) -> Result<Option<f64>> {
    if !(a > 0.0 && a <= 1.0 && b >= 1.0 && b.is_finite()) {
        return Err(AnalysisError::InvalidInput(Refusal::JitterSpread { a, b }));
    }
    let Some(c) = super::margins::critical_delay(g0)? else {
        return Ok(None);
    };
    let covered = |m: f64| -> Result<bool> {
        Ok(jitter_margin(g0, a * m)?.is_some_and(|j| j.j_s >= (b - a) * m))
    };
    if !covered(0.0)? {
        return Ok(None);
    }
    let top = c / a;
    let n = 64;
    let mut lo = 0.0;
    let mut hi = None;
    for k in 1..=n {
        let m = top * k as f64 / n as f64;
        if covered(m)? {
            lo = m;
        } else {
            hi = Some(m);
            break;
        }
    }
    let Some(mut hi) = hi else {
        return Ok(Some(lo));
    };
    while hi - lo > 1e-9 {
        let mid = 0.5 * (lo + hi);
        if covered(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(lo))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    /// `f`, with every point it was asked for kept.
    fn recorded(f: impl Fn(f64) -> f64) -> (impl Fn(f64) -> f64, std::rc::Rc<RefCell<Vec<f64>>>) {
        let seen = std::rc::Rc::new(RefCell::new(Vec::new()));
        let keep = seen.clone();
        (
            move |x| {
                keep.borrow_mut().push(x);
                f(x)
            },
            seen,
        )
    }

    /// Golden-section search: the maximiser of a smooth peak to the bracket's 1e-13 relative
    /// width, in as many evaluations as that width takes (two to start, one per step of ratio
    /// `r = 0.618`: `ceil(ln(1e-13 x / W) / ln r)` steps for a maximum at `x` in a bracket of
    /// width `W`), the best of every point it evaluated, and on a flat top the bracket's high
    /// end (a tie moves the bracket right) with the highest point evaluated.
    #[test]
    fn golden_section_finds_the_peak_in_the_steps_its_tolerance_takes() {
        let (f, seen) = recorded(|x: f64| -(x - 3.5).powi(2));
        let (w, v) = golden_max(&f, 1.0, 4.0);
        assert!((w - 3.5).abs() < 1e-6, "{w}");
        assert_eq!(v, f(w));
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let steps = ((1e-13 * 3.5 / 3.0f64).ln() / r.ln()).ceil() as i64;
        let evaluations = seen.borrow().len() as i64 - 1;
        assert!(
            (evaluations - (2 + steps)).abs() <= 1,
            "{evaluations} vs {}",
            2 + steps
        );
        // Falling over the bracket: the maximum is at its low end, the best point evaluated.
        let (f, seen) = recorded(|x: f64| -x);
        let (w, v) = golden_max(&f, 0.0, 1.0);
        let best = seen.borrow().iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!((w, v), (best, -best));
        // Rising: the high end.
        let (f, seen) = recorded(|x: f64| x);
        let (w, _) = golden_max(&f, 0.0, 1.0);
        let best = seen
            .borrow()
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(w, best);
        // Flat: ties move the bracket right, and the highest point is reported.
        let (f, seen) = recorded(|_| 1.0);
        let (w, v) = golden_max(&f, 0.0, 1.0);
        let highest = seen
            .borrow()
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!((w, v), (highest, 1.0));
        assert!(w > 1.0 - 1e-12, "{w}");
    }

    fn scanned(values: &[f64]) -> Vec<(f64, f64, f64)> {
        let mut cands = Vec::new();
        let val = |w: f64| values[w as usize - 1];
        let mut ws = (1..=values.len()).map(|i| i as f64);
        scan_maxima(&mut cands, &val, &mut ws).unwrap();
        cands
    }

    /// Grid maxima as brackets `(value, neighbour before, neighbour after)`: interior peaks,
    /// plateaus (each point not below both neighbours), an end that is highest, none from an
    /// empty grid, and every candidate kept up to 400.
    #[test]
    fn grid_maxima_are_bracketed_by_their_neighbours() {
        assert_eq!(
            scanned(&[0.0, 1.0, 0.0, 2.0, 0.5]),
            vec![(1.0, 1.0, 3.0), (2.0, 3.0, 5.0)]
        );
        // Falling steps are not maxima; a rising end is one.
        assert_eq!(scanned(&[0.0, 1.0, 2.0, 1.0, 0.0]), vec![(2.0, 2.0, 4.0)]);
        assert_eq!(scanned(&[0.0, 1.0, 2.0]), vec![(2.0, 2.0, 3.0)]);
        assert_eq!(scanned(&[3.0, 2.0]), vec![(3.0, 1.0, 2.0)]);
        assert_eq!(scanned(&[]), vec![]);
        let teeth: Vec<f64> = (0..201).map(|i| (i % 2) as f64).collect();
        assert_eq!(scanned(&teeth).len(), 100);
    }

    /// The largest of `f` on `n` log-spaced points from `lo` to `hi`, then on 10^4 points
    /// across the best one's two neighbours: an independent estimate of `sup f`.
    fn brute_force_sup(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let grid = logspace(lo, hi, n);
        let (i, _) = grid
            .iter()
            .enumerate()
            .map(|(i, w)| (i, f(*w)))
            .fold((0, 0.0), |b, c| if c.1 > b.1 { c } else { b });
        let (a, b) = (grid[i.saturating_sub(1)], grid[(i + 1).min(n - 1)]);
        (0..=10_000)
            .map(|k| f(a + (b - a) * k as f64 / 10_000.0))
            .fold(0.0, f64::max)
    }

    /// A lightly damped resonance (`z = 1e-3`: `T`'s peak is 0.2 % wide, narrower than the
    /// coarse grid's 1.2 % step) is found, against the brute-force scan of
    /// `the_supremum_is_the_brute_force_one` (5e6 points over five decades, then 1e4 across the
    /// best one's neighbours), to 1e-9 relative: `sup w |T| = 1750` at 8.573 rad/s.
    #[test]
    fn a_sharp_resonance_is_found() {
        let (w0, z) = (7.0f64, 1e-3);
        let g = Tf::from_descending(&[0.5 * w0 * w0], &[1.0, 2.0 * z * w0, w0 * w0]).unwrap();
        let m = jitter_margin(&g, 0.0).unwrap().unwrap();
        let sup = 1.0 / m.j_s;
        let scan = brute_force_sup(&|w| w_t(&g, 0.0, w), 1e-2, 1e3, 5_000_001);
        assert!(sup >= scan && (sup - scan) / scan < 1e-9, "{sup} vs {scan}");
        assert!((m.w_rad_s.unwrap() - 8.5732).abs() < 1e-3, "{m:?}");
    }

    /// A delay whose ripple would need more than `MAX_JITTER_GRID` points is refused before
    /// any is computed: `0.5 / (s + 1)` (stable for every delay) keeps `|G0| >= 1e-4` up to
    /// `w ~ 5e3`, and the ripple's spacing `2 pi / (60 tau)` at `tau = 2000 s` needs ~1e8
    /// points.
    #[test]
    fn a_ripple_grid_past_its_limit_is_refused_first() {
        let g = Tf::from_descending(&[0.5], &[1.0, 1.0]).unwrap();
        match jitter_margin(&g, 2000.0) {
            Err(AnalysisError::InvalidInput(Refusal::JitterGrid { needed, most, .. })) => {
                assert!(needed > most as f64 && most == MAX_JITTER_GRID, "{needed}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// The supremum of `w |T|` against a brute-force scan of the same function (2e6 points over
    /// six decades, then 1e4 across the best point's neighbours: steps of 1.4e-9 relative), for
    /// delays whose ripple the search must resolve, up to near the delay margin (0.99 s), where
    /// the peak is sharp: the search's supremum is never below the scan's and exceeds it by less
    /// than 1e-9 relative.
    #[test]
    fn the_supremum_is_the_brute_force_one() {
        let g = paper();
        // and a quiet loop whose supremum lies where |G0| ~ 0.005, in the bands scanned only
        // where the tail bound reaches the best value (a 10 % wide resonance at 100 rad/s,
        // rippled by 0.5 % every 6.3 rad/s by the 1 s delay)
        let quiet = Tf::from_descending(
            &[0.05 * 1e4],
            &[1.0, 1.0 + 2.0 * 0.05 * 100.0, 2.0 * 0.05 * 100.0 + 1e4, 1e4],
        )
        .unwrap();
        for (g, tau) in [
            (&g, 0.3),
            (&g, 0.6),
            (&g, 0.9),
            (&quiet, 1.0),
            (&quiet, 10.0),
        ] {
            let m = jitter_margin(g, tau).unwrap().unwrap();
            let sup = 1.0 / m.j_s;
            let scan = brute_force_sup(&|w| w_t(g, tau, w), 1e-3, 1e3, 2_000_001);
            assert!(sup >= scan, "tau {tau}: {sup} < {scan}");
            assert!((sup - scan) / scan < 1e-9, "tau {tau}: {sup} vs {scan}");
        }
    }

    /// A delay so long that the coarse grid's step spans many ripple lobes: 100 s, whose lobes
    /// are 0.063 rad/s apart where the coarse grid steps by 1.2 rad/s, so a bracket of it
    /// holds some 36 lobes and its golden-section search ends on any of them. Three loops with
    /// a 10 % wide resonance at 100 rad/s, each small-gain stable for any delay, put the
    /// highest lobe in each part of the ripple grid:
    /// - a band-pass whose peak `|G0| = 0.5` lies where `|G0| >= 0.1` (the grid scanned whole);
    /// - the quiet loop of `the_supremum_is_the_brute_force_one`, `|G0| = 0.005` at its peak;
    /// - 18 times that loop, `|G0| = 0.09` at its peak (just under the 0.1 where the bands
    ///   start), where the bands' bound `1.05 w |G0| / (1 - |G0|)` passes the best value of
    ///   the coarse grid by a few percent only.
    ///
    /// Reference: a scan of 4e6 points over 90..110 rad/s (some 12,000 a lobe), then 1e4
    /// across the best one's neighbours, good to ~1e-9 relative; asserted to 1e-8 (a lobe
    /// missed costs ~1e-4 and more).
    #[test]
    fn a_ripple_finer_than_the_coarse_grid_is_found_on_the_ripple_grid() {
        let resonance = |num: &[f64]| {
            let den = [1.0, 1.0 + 2.0 * 0.05 * 100.0, 2.0 * 0.05 * 100.0 + 1e4, 1e4];
            Tf::from_descending(num, &den).unwrap()
        };
        let loops = [
            ("band-pass", resonance(&[500.0, 0.0])),
            ("quiet", resonance(&[0.05 * 1e4])),
            ("louder", resonance(&[0.9 * 1e4])),
        ];
        let tau = 100.0;
        for (name, g) in &loops {
            let sup = 1.0 / jitter_margin(g, tau).unwrap().unwrap().j_s;
            let scan = brute_force_sup(&|w| w_t(g, tau, w), 90.0, 110.0, 4_000_001);
            assert!((sup - scan).abs() / scan < 1e-8, "{name}: {sup} vs {scan}");
        }
        // Each ripple point is evaluated once: the ranges scanned rise and do not overlap.
        // And the bands are worth having: the quiet loop's ripple grid, to w_r ~ 171 rad/s
        // (where |G0| < 1e-4), has some 163,000 points; the bands where the bound reaches the
        // best value (about 4.6 rad/s around the peak) hold 4,374 of them.
        for (name, g) in &loops {
            let (_, ranges) = search(g, tau).unwrap().unwrap();
            for pair in ranges.windows(2) {
                assert!(pair[0].1 < pair[1].0, "{name}: {ranges:?}");
            }
        }
        let (_, ranges) = search(&loops[1].1, tau).unwrap().unwrap();
        let points: usize = ranges.iter().map(|(a, b)| b + 1 - a).sum();
        assert!((2_000..=10_000).contains(&points), "{points} ripple points");
    }

    /// A loop of relative degree one: `w |T|` rises towards `|b_m / a_n|` at infinite
    /// frequency: for `G0 = 4 / (2 s + 20)`, `T = 4 / (2 s + 24)`, `w |T| = 4 w / |2 j w + 24|
    /// < 2`, so `J` is just under `1/2`: the tail's bound `w |G0| / (1 - |G0|)` at `w_top`
    /// (where `|G0| < 1e-8`) exceeds 2 by about `2 |G0|`, a conservative 1e-8 relative.
    #[test]
    fn a_relative_degree_one_loop_has_its_supremum_at_infinity() {
        let g = Tf::from_descending(&[4.0], &[2.0, 20.0]).unwrap();
        let m = jitter_margin(&g, 0.0).unwrap().unwrap();
        assert!(m.j_s <= 0.5 && m.j_s > 0.5 * (1.0 - 1e-7), "{m:?}");
    }

    /// The tail above `w_top` (six decades of it) bounds the supremum by `w m / (1 - m)`:
    /// raised to that bound where it is larger, at its frequency, infinite where `m >= 1`, and
    /// left alone where the bound is not larger (a zero tail).
    #[test]
    fn the_tail_bound_raises_the_supremum_where_it_is_larger() {
        let half = |_: f64| 0.5;
        let (w, b) = bound_tail((None, 0.0), 10.0, &half);
        assert!((w.unwrap() - 1e7).abs() < 1e-6 * 1e7 && (b - 1e7).abs() < 1e-6 * 1e7);
        assert_eq!(bound_tail((Some(3.0), 2e7), 10.0, &half), (Some(3.0), 2e7));
        let zero = |_: f64| 0.0;
        assert_eq!(bound_tail((None, 0.0), 10.0, &zero), (None, 0.0));
        // |G0| >= 1 from w_top up to 20: infinite, first met at w_top.
        let (w, b) = bound_tail((None, 0.0), 10.0, &|w: f64| 20.0 / w);
        assert!(
            (w.unwrap() - 10.0).abs() < 1e-9 && b == f64::INFINITY,
            "{w:?} {b}"
        );
    }

    /// Refining: a candidate whose grid value beats its golden-section search keeps the grid
    /// value at its bracket's middle; a tie between them keeps the search's point; of equal
    /// candidates the largest-valued first (in sorted order) stays; the tail limit wins when
    /// nothing exceeds it.
    #[test]
    fn refined_maxima_keep_the_better_of_grid_and_search() {
        let bowl = |w: f64| -(w - 1.0).powi(2);
        assert_eq!(
            refine_maxima(vec![(10.0, 0.0, 2.0)], &bowl, 0.0),
            (Some(1.0), 10.0)
        );
        let flat = |_: f64| 3.0;
        let (w, v) = refine_maxima(vec![(3.0, 0.0, 2.0)], &flat, 0.0);
        assert!(w.unwrap() > 1.5 && v == 3.0, "{w:?}");
        let (w, _) = refine_maxima(vec![(3.0, 0.0, 2.0), (3.0, 4.0, 6.0)], &flat, 0.0);
        assert!(w.unwrap() < 2.0, "{w:?}");
        assert_eq!(
            refine_maxima(vec![(1.0, 0.0, 2.0)], &bowl, 5.0),
            (None, 5.0)
        );
    }

    fn paper() -> Tf {
        Tf::from_descending(&[0.1, 0.5], &[0.2, 0.3, 0.5]).unwrap()
    }

    #[test]
    fn the_margin_shrinks_with_the_nominal_delay_and_is_none_when_unstable() {
        let g = paper();
        let j: Vec<f64> = [0.0, 0.1, 0.3, 0.6, 0.9]
            .iter()
            .map(|&t| jitter_margin(&g, t).unwrap().unwrap().j_s)
            .collect();
        assert!(j.windows(2).all(|p| p[1] < p[0]), "{j:?}");
        // a constant extra delay is a special case: J never exceeds the delay margin
        for (&t, &jj) in [0.0, 0.1, 0.3, 0.6, 0.9].iter().zip(&j) {
            assert!(jj < 0.98966 - t, "tau {t}: J {jj}");
        }
        assert!(jitter_margin(&g, 1.0).unwrap().is_none());
        // tau = 0 by hand: sup of w |T| with T = (0.1 s + 0.5) / (0.2 s^2 + 0.4 s + 1)
        let x_best = (1..200_000)
            .map(|i| i as f64 * 1e-4)
            .map(|x: f64| {
                let x2 = x * x;
                ((0.01 * x2 * x2 + 0.25 * x2) / (0.04 * x2 * x2 - 0.24 * x2 + 1.0)).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(
            (j[0] - 1.0 / x_best).abs() < 1e-6 * j[0],
            "{} {}",
            j[0],
            1.0 / x_best
        );
    }

    /// `jitter_limit(g, a, b)`, checked to be where the margin at the low end of the spread
    /// equals the spread (to 1e-6 s).
    fn limit_where_the_margin_meets_the_spread(g: &Tf, a: f64, b: f64) -> f64 {
        let m = jitter_limit(g, a, b).unwrap().unwrap();
        let j = jitter_margin(g, a * m).unwrap().unwrap().j_s;
        assert!(
            (j - (b - a) * m).abs() < 1e-6,
            "J {j} spread {}",
            (b - a) * m
        );
        m
    }

    #[test]
    fn the_jitter_limit_is_where_the_margin_meets_the_spread() {
        let g = paper();
        // no spread: the limit is the continuous delay margin (J -> 0 there)
        let c = crate::analysis::margins::critical_delay(&g)
            .unwrap()
            .unwrap();
        let l = jitter_limit(&g, 1.0, 1.0).unwrap().unwrap();
        assert!((l - c).abs() < 1e-6, "{l} vs {c}");
        // a lognormal's 1 %..99 % range at sigma 0.2: the margin at the low end equals the
        // spread at the limit, and the limit is below the constant-delay margin
        let z = 2.326_347_874_040_841;
        let (a, b) = ((-z * 0.2f64).exp(), (z * 0.2f64).exp());
        let m = limit_where_the_margin_meets_the_spread(&g, a, b);
        assert!(m < c && b * m < c, "{m}");
        let wider = jitter_limit(&g, a * a, b * b).unwrap().unwrap();
        assert!(wider < m, "{wider} {m}");
        // a spread below the nominal only (delays in [0.3 m, m]): the limit lies past
        // a c, where the scan would stop if it ended there rather than at c / a
        let (a, b) = (0.3, 1.0);
        let m = limit_where_the_margin_meets_the_spread(&g, a, b);
        assert!(m > a * c, "{m} vs {}", a * c);
        for (a, b) in [(1.5, 2.0), (0.0, 2.0), (0.5, 0.9), (0.5, f64::INFINITY)] {
            let err = jitter_limit(&g, a, b).unwrap_err();
            assert!(
                matches!(
                    err,
                    AnalysisError::InvalidInput(Refusal::JitterSpread { .. })
                ),
                "{a} {b}: {err}"
            );
        }
    }

    /// A loop with stability switches: `0.3 / (s^2 + 0.1 s + 1)` is stable up to
    /// c = 0.342 s, again in 3.39..5.90 s and 10.84..11.46 s (scanned with `all_margins`).
    /// The limit without spread is the first: the scan finds the first change, and the
    /// bisection never sees the pockets (a bisection of `[0, 64 c]` would end at 11.46 s).
    #[test]
    fn the_jitter_limit_is_the_first_delay_the_loop_stops_being_covered() {
        let g = Tf::from_descending(&[0.3], &[1.0, 0.1, 1.0]).unwrap();
        assert!(all_margins(&g, 11.0).unwrap().stable);
        let c = crate::analysis::margins::critical_delay(&g)
            .unwrap()
            .unwrap();
        let l = jitter_limit(&g, 1.0, 1.0).unwrap().unwrap();
        assert!(
            (l - c).abs() < 1e-6 && (c - 0.3418).abs() < 1e-3,
            "{l} vs {c}"
        );
    }

    #[test]
    fn biproper_loops_have_no_margin() {
        let g = Tf::from_descending(&[0.2, 0.1], &[1.0, 1.0]).unwrap();
        assert_eq!(jitter_margin(&g, 0.1).unwrap().unwrap().j_s, 0.0);
    }
}
