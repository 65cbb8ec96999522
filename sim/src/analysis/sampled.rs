//! Sampled-data view of the loop at the camera frame period `T`, matching the simulator's
//! timing: the camera samples `y(kT)`, the measurement arrives at `kT + tau`, and the inner
//! setpoint computed from it is held until the next arrival. With `tau = m T + delta`
//! (`0 <= delta < T`) the input over one frame is `u_{j-m-1}` on `[jT, jT + delta)` and
//! `u_{j-m}` on `[jT + delta, (j+1)T)`, so
//! `x_{j+1} = Phi x_j + G1 u_{j-m-1} + G0 u_{j-m}` with `G0 = int_0^{T-delta} e^{As} ds B`,
//! `G1 = e^{A (T-delta)} int_0^delta e^{As} ds B` (Astrom & Wittenmark, ch. 2).
//!
//! The simulator rounds each arrival up to its physics step `dt`, so its stability limit
//! agrees with [`sampled_delay_margin`] to within `dt`.
//!
//! The PI law's integral accumulates `T e_k` at each arrival (`u_k = kp e_k + ki I_k`,
//! `I_k = I_{k-1} + T e_k`).

use super::error::{check_delay, AnalysisError, Refusal, Result};
pub use super::law_gains::{law_gains, LawGains};
use super::margins::critical_delay;
use super::model::LoopModel;
use super::ss::{spectral_radius, switched_hold};
use super::unit_circle::{self, Circle, FrameLoop};
use nalgebra::DMatrix;

/// Largest augmented state (`n + controller + m + 1`) whose spectral radius is taken from a
/// dense eigen-solve of the lifted matrix; longer delays are counted on the unit circle
/// ([`unit_circle`]), in time independent of the frames.
pub const MAX_SAMPLED_STATES: usize = 64;

/// Delay steps per frame period in the scan of [`sampled_delay_margin`].
pub const SCAN_STEPS_PER_FRAME: u64 = 20;

/// Most changes of the root count followed per fractional delay in the scan (each a few
/// operations; a loop whose count changes more often below its scan limit is an error).
pub const MAX_COUNT_CHANGES: u64 = 200_000;

/// Spectral radius and verdict of the sampled closed loop at one delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledStability {
    /// Delay, s.
    pub tau: f64,
    /// Whole frames of delay `m`.
    pub frames: usize,
    /// Fractional part `delta` in s.
    pub delta_s: f64,
    /// Largest eigenvalue modulus of the closed-loop transition matrix.
    pub spectral_radius: f64,
    /// `spectral_radius < 1`.
    pub stable: bool,
}

fn check_period(t: f64) -> Result<f64> {
    super::error::positive_time("frame period", t)
}

/// Splits `tau = m T + delta`, snapping `delta` within 1e-12 T of a frame boundary to it.
pub fn split_delay(tau: f64, t: f64) -> (usize, f64) {
    let q = tau / t;
    let mut m = q.floor();
    let mut frac = q - m;
    if 1.0 - frac < 1e-12 {
        m += 1.0;
        frac = 0.0;
    }
    (m as usize, frac * t)
}

/// Closed-loop transition matrix of the state `[x_j, xi_{j-1}, u_{j-1}, ..., u_{j-m-1}]`
/// (xi: PI integral, present only for the `pi` law) with the reference at zero.
pub fn sampled_closed_loop_matrix(model: &LoopModel, t: f64, tau: f64) -> Result<DMatrix<f64>> {
    check_period(t)?;
    check_delay(tau)?;
    let ss = model.inner.state_space()?;
    let n = ss.order();
    let (m, delta) = split_delay(tau, t);
    let LawGains { g, nc, cc, bc } = law_gains(model, t)?;
    let dim = n.saturating_add(nc).saturating_add(m).saturating_add(1);
    if dim > MAX_SAMPLED_STATES {
        return Err(AnalysisError::InvalidInput(Refusal::LiftedFrames {
            tau_s: tau,
            frames: m,
            t_frame_s: t,
            most: MAX_SAMPLED_STATES - n - nc - 1,
        }));
    }
    let np = m + 1;
    let (phi, g0, g1) = switched_hold(&ss.a, &ss.b, t, delta)?;
    // row vector giving u_j from the current augmented state
    let mut u_row = DMatrix::<f64>::zeros(1, dim);
    for i in 0..n {
        u_row[(0, i)] = -g * ss.c[i];
    }
    if nc == 1 {
        u_row[(0, n)] = cc;
    }
    let past = |p: usize| n + nc + p; // column of u_{j-1-p}
    let mut f = DMatrix::<f64>::zeros(dim, dim);
    // x_{j+1} = Phi x_j + G0 u_{j-m} + G1 u_{j-m-1}
    f.view_mut((0, 0), (n, n)).copy_from(&phi);
    for i in 0..n {
        if m == 0 {
            for c in 0..dim {
                f[(i, c)] += g0[(i, 0)] * u_row[(0, c)];
            }
        } else {
            f[(i, past(m - 1))] += g0[(i, 0)];
        }
        f[(i, past(m))] += g1[(i, 0)];
    }
    if nc == 1 {
        // xi_j = xi_{j-1} - bc C x_j
        f[(n, n)] = 1.0;
        for i in 0..n {
            f[(n, i)] = -bc * ss.c[i];
        }
    }
    // shift register: new u_{j} then u_{j-1} ... u_{j-m}
    for c in 0..dim {
        f[(past(0), c)] = u_row[(0, c)];
    }
    for p in 1..np {
        f[(past(p), past(p - 1))] = 1.0;
    }
    Ok(f)
}

/// The loop at frame period `t` with its measurement `delta` after each capture, for
/// counting on the unit circle.
pub fn frame_loop(model: &LoopModel, t: f64, delta: f64) -> Result<FrameLoop> {
    let ss = model.inner.state_space()?;
    FrameLoop::new(&ss, &law_gains(model, t)?, t, delta)
}

/// Stability of the sampled loop at frame period `t` and delay `tau`: the lifted matrix'
/// eigenvalues up to [`MAX_SAMPLED_STATES`] states, the count on circles beyond.
pub fn sampled_stability(model: &LoopModel, t: f64, tau: f64) -> Result<SampledStability> {
    check_period(t)?;
    check_delay(tau)?;
    let (frames, delta_s) = split_delay(tau, t);
    let states = model.inner.state_space()?.order() + law_gains(model, t)?.nc + frames + 1;
    let rho = if states <= MAX_SAMPLED_STATES {
        spectral_radius(&sampled_closed_loop_matrix(model, t, tau)?)?
    } else {
        unit_circle::spectral_radius(&frame_loop(model, t, delta_s)?, frames as u64)?
    };
    Ok(SampledStability {
        tau,
        frames,
        delta_s,
        spectral_radius: rho,
        stable: rho < 1.0,
    })
}

/// Frames scanned by [`sampled_delay_margin`] when the continuous loop tolerates any delay
/// (no gain crossover): the sampled loop is then stable too unless aliasing lifts the loop
/// gain above 1, which a scan over 50 frames finds.
pub const SCAN_FRAMES_WITHOUT_CONTINUOUS_LIMIT: usize = 50;

/// Upper end of the delay scan of [`sampled_delay_margin`]: twice the continuous critical
/// delay plus two frames, or [`SCAN_FRAMES_WITHOUT_CONTINUOUS_LIMIT`] frames without one.
pub fn sampled_scan_limit(model: &LoopModel, t: f64) -> Result<f64> {
    check_period(t)?;
    Ok(match critical_delay(&model.open_loop()?)? {
        Some(c) => 2.0 * c + 2.0 * t,
        None => SCAN_FRAMES_WITHOUT_CONTINUOUS_LIMIT as f64 * t,
    })
}

/// Whether the pipelined loop is stable at `tau` (the verdict of [`sampled_stability`]
/// without its spectral radius), counted on the unit circle.
pub fn sampled_is_stable(model: &LoopModel, t: f64, tau: f64) -> Result<bool> {
    check_period(t)?;
    check_delay(tau)?;
    Ok(!unstable_by_count(model, t, tau)?)
}

/// Whether the pipelined loop is unstable at `tau`, counted on the unit circle.
fn unstable_by_count(model: &LoopModel, t: f64, tau: f64) -> Result<bool> {
    let (m, delta) = split_delay(tau, t);
    let fl = frame_loop(model, t, delta)?;
    Ok(!Circle::new(&fl, 0.0, m as u64)?.all_inside(m as u64))
}

/// Smallest delay at which the sampled loop is unstable: the first unstable delay of the
/// scan `k T / 20` below [`sampled_scan_limit`] (then the limit itself), then bisection to
/// 1e-7 s. `Some(0)` if unstable without delay; `None` if stable over the whole scan.
///
/// The scan's delays share 20 fractional parts, so each is set up on the unit circle once
/// and asked for its first unstable whole-frame count directly ([`Circle`]): the cost does
/// not grow with the frames the delay spans.
pub fn sampled_delay_margin(model: &LoopModel, t: f64) -> Result<Option<f64>> {
    let cap = sampled_scan_limit(model, t)?;
    if !sampled_stability(model, t, 0.0)?.stable {
        return Ok(Some(0.0));
    }
    let step = t / SCAN_STEPS_PER_FRAME as f64;
    let k_max = last_scan_index_below(cap, step);
    let ss = model.inner.state_space()?;
    let law = law_gains(model, t)?;
    let mut first: Option<u64> = None;
    for i in 0..SCAN_STEPS_PER_FRAME {
        let k_limit = first.map_or(k_max, |k| k - 1);
        if k_limit < i {
            break;
        }
        let fl = FrameLoop::new(&ss, &law, t, i as f64 * step)?;
        let from = u64::from(i == 0);
        let to = (k_limit - i) / SCAN_STEPS_PER_FRAME;
        if let Some(m) =
            Circle::new(&fl, 0.0, 0)?.first_unstable_frames(from, to, MAX_COUNT_CHANGES)?
        {
            first = Some(m * SCAN_STEPS_PER_FRAME + i);
        }
    }
    let unstable = |tau: f64| unstable_by_count(model, t, tau);
    match first {
        Some(k) => bisect_delay((k - 1) as f64 * step, k as f64 * step, &unstable).map(Some),
        None if unstable(cap)? => bisect_delay(k_max as f64 * step, cap, &unstable).map(Some),
        None => Ok(None),
    }
}

/// The largest `k` with `k step < cap` (0 if none).
fn last_scan_index_below(cap: f64, step: f64) -> u64 {
    let mut k = ((cap / step).ceil() as u64).saturating_sub(1);
    while k > 0 && k as f64 * step >= cap {
        k -= 1;
    }
    while ((k + 1) as f64 * step) < cap {
        k += 1;
    }
    k
}

/// The delay scan of the single-worker limit ([`super::timing`]; the pipelined one asks each
/// fractional delay for its first unstable frame count instead): `Some(0)` if `unstable(0)`;
/// else the delays `step, 2 step, ...` up to `cap` until one is unstable, whose bracket
/// `[previous, that]` `refine` narrows to the limit; `None` if none is up to `cap`.
pub(super) fn first_unstable_delay(
    step: f64,
    cap: f64,
    unstable: &dyn Fn(f64) -> Result<bool>,
    refine: impl FnOnce(f64, f64) -> Result<f64>,
) -> Result<Option<f64>> {
    if unstable(0.0)? {
        return Ok(Some(0.0));
    }
    let mut k = 1usize;
    loop {
        let tau = (k as f64 * step).min(cap);
        if unstable(tau)? {
            return refine((k - 1) as f64 * step, tau).map(Some);
        }
        if tau >= cap {
            return Ok(None);
        }
        k += 1;
    }
}

/// Bisection of a stable-to-unstable bracket `[a, b]` to 1e-7 s (its midpoint).
pub(super) fn bisect_delay(
    mut a: f64,
    mut b: f64,
    unstable: &dyn Fn(f64) -> Result<bool>,
) -> Result<f64> {
    while b - a > 1e-7 {
        let mid = 0.5 * (a + b);
        if unstable(mid)? {
            b = mid;
        } else {
            a = mid;
        }
    }
    Ok(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::LinearLaw;

    /// Every entry refuses a frame period that is not a positive number of seconds, naming
    /// it, before any work.
    #[test]
    fn a_bad_frame_period_is_refused_by_every_entry() {
        let m = LoopModel::paper_reference();
        for t in [0.0, -0.04, f64::NAN, f64::INFINITY] {
            let results = [
                sampled_closed_loop_matrix(&m, t, 0.1).map(|_| ()),
                sampled_stability(&m, t, 0.1).map(|_| ()),
                sampled_scan_limit(&m, t).map(|_| ()),
                sampled_is_stable(&m, t, 0.1).map(|_| ()),
                sampled_delay_margin(&m, t).map(|_| ()),
            ];
            for (i, r) in results.into_iter().enumerate() {
                let err = r.unwrap_err();
                assert!(
                    matches!(
                        err,
                        AnalysisError::InvalidInput(_) | AnalysisError::NonFinite { .. }
                    ) && err.to_string().contains("frame period"),
                    "entry {i}, period {t}: {err}"
                );
            }
        }
    }

    /// The lifted state grows by one per frame of delay: the refusal says how many frames
    /// fit, and exactly that many do (a 64-state matrix) while one more is refused.
    #[test]
    fn the_lifted_state_is_refused_one_frame_past_its_limit() {
        let paper = LoopModel::paper_reference();
        let pi = LoopModel {
            outer: LinearLaw::Pi {
                kp: 1.0,
                ki_per_s: 0.5,
            },
            ..paper.clone()
        };
        // the PI law's integral is one more state, so one frame less fits
        let most: Vec<usize> = [paper, pi].iter().map(lifted_limit).collect();
        assert_eq!(most[0], most[1] + 1);
    }

    /// The frames of delay that fit `m`'s lifted state, checked at and one past the limit.
    fn lifted_limit(m: &LoopModel) -> usize {
        let t = 0.04;
        let err = sampled_closed_loop_matrix(m, t, 100.0 * t).unwrap_err();
        let AnalysisError::InvalidInput(Refusal::LiftedFrames { frames, most, .. }) = err else {
            panic!("{err}");
        };
        assert_eq!(frames, 100);
        let fits = sampled_closed_loop_matrix(m, t, most as f64 * t).unwrap();
        assert_eq!(fits.nrows(), MAX_SAMPLED_STATES);
        let past = sampled_closed_loop_matrix(m, t, (most + 1) as f64 * t).unwrap_err();
        assert!(
            matches!(past, AnalysisError::InvalidInput(Refusal::LiftedFrames { frames, .. }) if frames == most + 1),
            "{past}"
        );
        // sampled_stability takes the matrix up to the limit and the unit circle past it:
        // both answer at either side, and agree where both apply
        for frames in [most, most + 1] {
            let tau = frames as f64 * t;
            let r = sampled_stability(m, t, tau).unwrap();
            assert_eq!(r.frames, frames);
            let on_circle =
                unit_circle::spectral_radius(&frame_loop(m, t, 0.0).unwrap(), frames as u64)
                    .unwrap();
            assert!(
                (r.spectral_radius - on_circle).abs() < 1e-9,
                "{r:?} vs {on_circle}"
            );
        }
        most
    }

    /// The scan's upper end: twice the continuous critical delay plus two frames, or 50
    /// frames for a loop that tolerates any constant delay.
    #[test]
    fn the_scan_ends_past_twice_the_continuous_limit() {
        let paper = LoopModel::paper_reference();
        let c = critical_delay(&paper.open_loop().unwrap())
            .unwrap()
            .unwrap();
        assert_eq!(
            sampled_scan_limit(&paper, 0.04).unwrap(),
            2.0 * c + 2.0 * 0.04
        );
        let gentle = LoopModel {
            outer: LinearLaw::Paper { kp: 1e-3 },
            ..paper
        };
        assert_eq!(critical_delay(&gentle.open_loop().unwrap()).unwrap(), None);
        assert_eq!(sampled_scan_limit(&gentle, 0.04).unwrap(), 50.0 * 0.04);
    }

    #[test]
    fn split_is_exact_at_frame_boundaries() {
        assert_eq!(split_delay(0.12, 0.04), (3, 0.0));
        let (m, d) = split_delay(0.13, 0.04);
        assert_eq!(m, 3);
        assert!((d - 0.01).abs() < 1e-12);
        assert_eq!(split_delay(0.0, 0.04), (0, 0.0));
        // 0.3 / 0.1 is 2.9999999999999996 in floating point: snapped to the boundary; a
        // delay 1e-9 s short of it is not
        assert_eq!(split_delay(0.3, 0.1), (3, 0.0));
        let (m, d) = split_delay(0.3 - 1e-9, 0.1);
        assert!(m == 2 && (d - (0.1 - 1e-9)).abs() < 1e-15, "{m} {d}");
    }

    #[test]
    fn limit_is_continuous_at_frame_boundaries() {
        // the transition matrices just below and at a frame boundary describe the same loop
        let m = LoopModel::paper_reference();
        let a = sampled_stability(&m, 0.04, 0.12 - 1e-9)
            .unwrap()
            .spectral_radius;
        let b = sampled_stability(&m, 0.04, 0.12).unwrap().spectral_radius;
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }

    #[test]
    fn sampled_limit_is_below_continuous_and_converges() {
        let m = LoopModel::paper_reference();
        let cont = critical_delay(&m.open_loop().unwrap()).unwrap().unwrap();
        let s40 = sampled_delay_margin(&m, 0.04).unwrap().unwrap();
        let s20 = sampled_delay_margin(&m, 0.02).unwrap().unwrap();
        assert!(s40 < s20 && s20 < cont, "{s40} {s20} {cont}");
        // a ZOH acts like about half a frame of extra delay
        assert!((cont - s40 - 0.02).abs() < 0.01, "{}", cont - s40);
        assert!((cont - s20 - 0.01).abs() < 0.005, "{}", cont - s20);
        assert!(sampled_delay_margin(&m, -1.0).is_err());
        assert!(sampled_stability(&m, 0.04, -0.1).is_err());
    }

    /// The last scan index strictly below the cap, in floating point as the scan computes
    /// its delays (`3 * 0.1` is 0.30000000000000004, past a cap of 0.3), also where the first
    /// guess `ceil(cap / step) - 1` is off by one either way.
    #[test]
    fn the_scan_stops_at_the_last_delay_below_its_cap() {
        for (cap, step, k) in [
            (1.0, 0.1, 9),
            (1.05, 0.1, 10),
            (0.3, 0.1, 2),
            (0.31, 0.1, 3),
            (0.05, 0.1, 0),
            (0.0, 0.1, 0),
            (2.0 * 0.6 + 0.08, 0.002, 639),
            // where cap / step rounds so that the first guess is one too high, or one low
            (0.300_000_000_000_000_04, 0.1, 2),
            (0.900_000_000_000_000_1, 0.1, 9),
            // the same 16 times over (exact in binary): steps longer than a second
            (16.0 * 0.300_000_000_000_000_04, 1.6, 2),
            (16.0 * 0.900_000_000_000_000_1, 1.6, 9),
        ] {
            assert_eq!(last_scan_index_below(cap, step), k, "{cap} {step}");
        }
        // A scan of ~1e12 steps: the first guess lands next to the answer (a walk from a
        // poor guess would not end in a test's time), which meets the definition.
        for (cap, step) in [(1e6, 1e-6), (3.7e5, 2.9e-7), (1e12, 1.0)] {
            let k = last_scan_index_below(cap, step);
            assert!(k as f64 * step < cap, "{cap} {step}: {k}");
            assert!((k + 1) as f64 * step >= cap, "{cap} {step}: {k}");
            assert!(k > 900_000_000_000, "{cap} {step}: {k}");
        }
    }

    /// The margin is the stability boundary to the bisection's 1e-7 s: stable 1e-6 s below
    /// it, unstable 1e-6 s above, by the unit-circle count and by the lifted matrix alike.
    #[test]
    fn the_sampled_margin_is_the_stability_boundary() {
        let m = LoopModel::paper_reference();
        for t in [0.04, 0.02, 0.1] {
            let margin = sampled_delay_margin(&m, t).unwrap().unwrap();
            for (tau, stable) in [(margin - 1e-6, true), (margin + 1e-6, false)] {
                assert_eq!(sampled_is_stable(&m, t, tau).unwrap(), stable, "{t} {tau}");
                assert_eq!(sampled_stability(&m, t, tau).unwrap().stable, stable);
            }
        }
    }
}
