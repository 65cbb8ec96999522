//! Sampled-data view of the loop behind a **single vision worker** (`latency.processing =
//! "single_worker"`): a frame is processed only when the worker is free, so with a dead-time
//! `tau` above one frame period the loop samples slower than the camera.
//!
//! Processed frame `j` is captured at `a_j`; its measurement arrives at `a_j + tau` and the
//! worker takes the first frame captured at or after that arrival, so the interval to the next
//! processed frame is `h_j >= tau`. The setpoint in use over `[a_j, a_j + tau)` is still the
//! previous one, `u_{j-1}`, then `u_j` until the next arrival. With the state
//! `z_j = [x_j, xi_{j-1}, u_{j-1}]` (xi: PI integral, `pi` law only) one interval is
//! `x_{j+1} = Phi(h) x_j + G1 u_{j-1} + G0 u_j`, `G0 = int_0^{h-tau} e^{As} ds B`,
//! `G1 = e^{A (h-tau)} int_0^tau e^{As} ds B` (the pipelined model of
//! [`super::sampled`] with no whole frames of delay and the period `h`).
//!
//! Two timing rules give the intervals:
//! * [`Timing::Ideal`]: frames at `k T`, the delay exact: `h = N T` with
//!   `N = max(1, ceil(tau / T))` (a measurement arriving exactly at a capture lets that frame
//!   be processed);
//! * [`Timing::Engine`]: the simulator's own rule (`sim::engine`): frame `k` at the physics
//!   step `ceil(k T / dt)`, the arrival at the capture step plus `ceil(tau / dt)` steps. When
//!   `T` is not a multiple of `dt` the frame spacing alternates (30 fps at 1 ms: 33, 34, 33
//!   steps) and the processed intervals follow a cycle; stability is then that of the cycle's
//!   product (the monodromy matrix). Stability depends on `tau` only through its whole steps,
//!   so the limit is a multiple of `dt`, and the simulator's boundary lies within one `dt`
//!   of it.
//!
//! The spectral radius reported is per processed frame: the cycle's radius to the power
//! `1 / cycle length`.

use super::error::{check_delay, finite, AnalysisError, Breakdown, Refusal, Result};
use super::model::LoopModel;
use super::sampled::{
    bisect_delay, first_unstable_delay, law_gains, sampled_delay_margin, sampled_scan_limit,
    sampled_stability, LawGains, SampledStability, SCAN_STEPS_PER_FRAME,
};
use super::ss::{spectral_radius, switched_hold, StateSpace};
use crate::model::ProcessingKind;
use nalgebra::DMatrix;
use std::collections::HashMap;

/// How processed-frame times and arrivals are placed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    /// Frames at exact multiples of the frame period, the delay exact.
    Ideal,
    /// The simulator's rule at physics step `dt` (frames and arrivals on the step grid).
    Engine {
        /// Physics step, s.
        dt: f64,
    },
}

/// Longest repeat of the engine's frame schedule searched, in frames: a frame period that
/// repeats on the physics-step grid only after more frames is refused.
pub const MAX_SCHEDULE_CYCLE_FRAMES: u64 = 10_000;

/// Largest number of physics steps a delay may span in the engine-rule analysis (the
/// simulator's own cap on a latency is far above anything a vision head sees).
pub const MAX_DELAY_STEPS: u64 = 1 << 40;

/// One processed interval: length `h` and the delay `tau <= h` inside it, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Time to the next processed capture, s.
    pub h: f64,
    /// Arrival of this frame's measurement after its capture, s.
    pub delay: f64,
}

/// The processed-frame cycle of a single worker at constant delay `tau`.
pub fn single_worker_cycle(t: f64, tau: f64, timing: Timing) -> Result<Vec<Interval>> {
    finite("frame period", t)?;
    if t <= 0.0 {
        return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
            what: "frame period",
            unit: "s",
            value: t,
        }));
    }
    check_delay(tau)?;
    match timing {
        Timing::Ideal => {
            let q = tau / t;
            let n = (q - 1e-12).ceil().max(1.0);
            if n > 1e12 {
                return Err(AnalysisError::InvalidInput(Refusal::DelayFrames {
                    tau_s: tau,
                }));
            }
            Ok(vec![Interval {
                h: n * t,
                delay: tau,
            }])
        }
        Timing::Engine { dt } => {
            let d = delay_steps(tau, dt)?;
            Ok(engine_cycle_steps(t, dt, d)?
                .into_iter()
                .map(|h| Interval {
                    h: h as f64 * dt,
                    delay: d as f64 * dt,
                })
                .collect())
        }
    }
}

/// `ceil(tau / dt)` as the engine counts it ([`crate::model::latency_steps`]), bounded.
pub fn delay_steps(tau: f64, dt: f64) -> Result<u64> {
    check_dt(dt)?;
    let steps = (tau / dt - 1e-9).ceil();
    if steps > MAX_DELAY_STEPS as f64 {
        return Err(AnalysisError::InvalidInput(Refusal::DelaySteps {
            tau_s: tau,
            most: MAX_DELAY_STEPS,
            dt_s: dt,
        }));
    }
    Ok(crate::model::latency_steps(tau, dt))
}

fn check_dt(dt: f64) -> Result<f64> {
    super::error::positive_time("physics step", dt)
}

/// Capture step of frame `k`, exactly as `sim::engine` computes it.
fn capture_step(k: u64, t: f64, dt: f64) -> u64 {
    let s = ((k as f64 * t) / dt - 1e-9).ceil();
    if s <= 0.0 {
        0
    } else {
        s as u64
    }
}

/// Repeat of the engine's frame schedule: the smallest `q` frames after which the capture
/// steps repeat shifted by `p` steps (checked over three repeats).
fn schedule_period(t: f64, dt: f64) -> Result<(u64, u64)> {
    for q in 1..=MAX_SCHEDULE_CYCLE_FRAMES {
        let p = capture_step(q, t, dt);
        if (0..3 * q).all(|k| capture_step(k + q, t, dt) == capture_step(k, t, dt) + p) {
            return Ok((q, p));
        }
    }
    Err(AnalysisError::InvalidInput(Refusal::NoScheduleCycle {
        t_frame_s: t,
        dt_s: dt,
        most: MAX_SCHEDULE_CYCLE_FRAMES,
    }))
}

/// Processed intervals (in steps) of the engine's single worker with a delay of `d` steps,
/// over one cycle of the processed-frame phase.
pub fn engine_cycle_steps(t: f64, dt: f64, d: u64) -> Result<Vec<u64>> {
    check_dt(dt)?;
    let (q, p) = schedule_period(t, dt)?;
    // capture step of any frame from its index, through the period (no float drift)
    let step_of = |k: u64| (k / q) * p + capture_step(k % q, t, dt);
    let mut seen: HashMap<u64, usize> = HashMap::new();
    let mut k = 0u64;
    let mut steps = Vec::new();
    loop {
        if let Some(&i) = seen.get(&(k % q)) {
            return Ok(steps.split_off(i));
        }
        seen.insert(k % q, steps.len());
        let a = step_of(k);
        let free = a + d;
        // first frame after k captured at or after the arrival
        let mut next = (k + 1).max((free / p) * q);
        while next > k + 1 && step_of(next - 1) >= free {
            next -= 1;
        }
        while step_of(next) < free {
            next += 1;
        }
        steps.push(step_of(next) - a);
        k = next;
    }
}

/// Transition matrix of `z = [x, xi, u_prev]` over one interval.
fn interval_matrix(ss: &StateSpace, lg: &LawGains, iv: Interval) -> Result<DMatrix<f64>> {
    let n = ss.order();
    let nc = lg.nc;
    let dim = n + nc + 1;
    let (phi, g0, g1) = switched_hold(&ss.a, &ss.b, iv.h, iv.delay)?;
    let mut u_row = DMatrix::<f64>::zeros(1, dim);
    for i in 0..n {
        u_row[(0, i)] = -lg.g * ss.c[i];
    }
    if nc == 1 {
        u_row[(0, n)] = lg.cc;
    }
    let up = n + nc;
    let mut f = DMatrix::<f64>::zeros(dim, dim);
    f.view_mut((0, 0), (n, n)).copy_from(&phi);
    for i in 0..n {
        for c in 0..dim {
            f[(i, c)] += g0[(i, 0)] * u_row[(0, c)];
        }
        f[(i, up)] += g1[(i, 0)];
    }
    if nc == 1 {
        f[(n, n)] = 1.0;
        for i in 0..n {
            f[(n, i)] = -lg.bc * ss.c[i];
        }
    }
    for c in 0..dim {
        f[(up, c)] = u_row[(0, c)];
    }
    Ok(f)
}

/// Transition matrix of one processed interval for a model (used by the random-latency
/// analysis, where each frame draws its own delay).
pub fn single_worker_interval_matrix(
    model: &LoopModel,
    t: f64,
    iv: Interval,
) -> Result<DMatrix<f64>> {
    let ss = model.inner.state_space()?;
    let lg = law_gains(model, t)?;
    interval_matrix(&ss, &lg, iv)
}

/// Stability of the single-worker loop at a constant delay.
pub fn single_worker_stability(
    model: &LoopModel,
    t: f64,
    tau: f64,
    timing: Timing,
) -> Result<SampledStability> {
    let cycle = single_worker_cycle(t, tau, timing)?;
    let ss = model.inner.state_space()?;
    let lg = law_gains(model, t)?;
    let mut m: Option<DMatrix<f64>> = None;
    for &iv in &cycle {
        let f = interval_matrix(&ss, &lg, iv)?;
        m = Some(match m {
            None => f,
            Some(prev) => f * prev,
        });
    }
    let m = m.ok_or(AnalysisError::Numerical(Breakdown::EmptyFrameCycle))?;
    let rho = spectral_radius(&m)?.powf(1.0 / cycle.len() as f64);
    let frames = (cycle.iter().map(|c| c.h).sum::<f64>() / (cycle.len() as f64 * t)).round();
    Ok(SampledStability {
        tau,
        frames: frames as usize,
        delta_s: cycle[0].delay,
        spectral_radius: rho,
        stable: rho < 1.0,
    })
}

/// Most delays of the single-worker scan: its step is `T / 20`, or `1 / 4000` of the scanned
/// range where that is longer (a limit of more than 200 frames), so the scan's cost does not
/// grow with the frames; an instability window narrower than the step may then be missed.
pub const MAX_SINGLE_WORKER_SCAN: u32 = 4000;

/// Smallest delay at which the single-worker loop is unstable (scan in `T / 20` or
/// [`MAX_SINGLE_WORKER_SCAN`] steps, then
/// bisection: to 1e-7 s for [`Timing::Ideal`], to the whole step for [`Timing::Engine`],
/// where the result is `(D - 1) dt` with `D` the first unstable step count). `Some(0)` if
/// unstable without delay, `None` if stable over the scan.
pub fn single_worker_delay_margin(
    model: &LoopModel,
    t: f64,
    timing: Timing,
) -> Result<Option<f64>> {
    // the pipelined scan's range: twice the continuous limit plus two frames, or 50 frames
    let cap = sampled_scan_limit(model, t)?;
    let unstable =
        |tau: f64| -> Result<bool> { Ok(!single_worker_stability(model, t, tau, timing)?.stable) };
    let step = (t / SCAN_STEPS_PER_FRAME as f64).max(cap / f64::from(MAX_SINGLE_WORKER_SCAN));
    first_unstable_delay(step, cap, &unstable, |a, b| match timing {
        Timing::Ideal => bisect_delay(a, b, &unstable),
        Timing::Engine { dt } => {
            let (mut lo, mut hi) = (delay_steps(a, dt)?, delay_steps(b, dt)?);
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if unstable(mid as f64 * dt)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            Ok(crate::model::steps_to_latency(hi - 1, dt))
        }
    })
}

/// Name of a processing mode as in the scenario file.
pub fn processing_name(p: ProcessingKind) -> &'static str {
    match p {
        ProcessingKind::SingleWorker => "single_worker",
        ProcessingKind::Pipelined => "pipelined",
    }
}

/// The sampled-data limit for a processing mode: pipelined as [`sampled_delay_margin`],
/// single worker by the simulator's rule at physics step `dt`.
pub fn mode_delay_margin(
    model: &LoopModel,
    processing: ProcessingKind,
    t: f64,
    dt: f64,
) -> Result<Option<f64>> {
    match processing {
        ProcessingKind::Pipelined => sampled_delay_margin(model, t),
        ProcessingKind::SingleWorker => single_worker_delay_margin(model, t, Timing::Engine { dt }),
    }
}

/// Stability at one delay for a processing mode (see [`mode_delay_margin`]).
pub fn mode_stability(
    model: &LoopModel,
    processing: ProcessingKind,
    t: f64,
    dt: f64,
    tau: f64,
) -> Result<SampledStability> {
    match processing {
        ProcessingKind::Pipelined => sampled_stability(model, t, tau),
        ProcessingKind::SingleWorker => {
            single_worker_stability(model, t, tau, Timing::Engine { dt })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_cycle_takes_every_nth_frame() {
        let c = single_worker_cycle(0.04, 0.1, Timing::Ideal).unwrap();
        assert_eq!(c.len(), 1);
        assert!((c[0].h - 0.12).abs() < 1e-15);
        // an arrival exactly at a capture lets that frame through
        let c = single_worker_cycle(0.04, 0.08, Timing::Ideal).unwrap();
        assert!((c[0].h - 0.08).abs() < 1e-15);
        let c = single_worker_cycle(0.04, 0.0, Timing::Ideal).unwrap();
        assert!((c[0].h - 0.04).abs() < 1e-15);
    }

    #[test]
    fn engine_cycle_matches_the_delay_line() {
        // 25 fps at 1 ms: 40-step frames; 100 steps of delay -> every third frame
        assert_eq!(engine_cycle_steps(0.04, 0.001, 100).unwrap(), vec![120]);
        assert_eq!(engine_cycle_steps(0.04, 0.001, 80).unwrap(), vec![80]);
        assert_eq!(engine_cycle_steps(0.04, 0.001, 0).unwrap(), vec![40]);
        // 30 fps at 1 ms: captures at 0, 34, 67, 100, ...; 34 steps of delay lets frame 1
        // through from frame 0, but from frame 1 (34) the arrival at 68 misses frame 2 (67)
        let c = engine_cycle_steps(1.0 / 30.0, 0.001, 34).unwrap();
        assert_eq!(c.iter().sum::<u64>() % 100, 0, "{c:?}");
        assert!(c.contains(&66) || c.contains(&67), "{c:?}");
        // an independent replay of the engine's rule over many frames agrees on the mean rate
        let (t, dt, d) = (1.0 / 30.0, 0.001, 150u64);
        let cyc = engine_cycle_steps(t, dt, d).unwrap();
        let mut busy = 0u64;
        let mut processed = 0u64;
        let frames = 30_000u64;
        for k in 0..frames {
            let s = capture_step(k, t, dt);
            if s >= busy {
                processed += 1;
                busy = s + d;
            }
        }
        let mean_cycle = cyc.iter().sum::<u64>() as f64 / cyc.len() as f64;
        let mean_replay = capture_step(frames, t, dt) as f64 / processed as f64;
        assert!(
            (mean_cycle - mean_replay).abs() < 0.05,
            "{mean_cycle} {mean_replay}"
        );
    }

    /// Below one frame every frame is processed, so the single worker is the pipelined loop:
    /// for the paper's law and for a PI law (whose integral is one more state).
    #[test]
    fn below_one_frame_single_worker_is_the_pipelined_loop() {
        let paper = LoopModel::paper_reference();
        let pi = LoopModel {
            outer: crate::model::LinearLaw::Pi {
                kp: 1.0,
                ki_per_s: 0.5,
            },
            ..paper.clone()
        };
        for m in [paper, pi] {
            for tau in [0.0, 0.013, 0.039] {
                let a = single_worker_stability(&m, 0.04, tau, Timing::Ideal)
                    .unwrap()
                    .spectral_radius;
                let b = sampled_stability(&m, 0.04, tau).unwrap().spectral_radius;
                assert!((a - b).abs() < 1e-9, "{:?} tau {tau}: {a} vs {b}", m.outer);
            }
        }
    }

    /// A cycle of several intervals is judged on the product of their transition matrices
    /// (the latest on the left), its spectral radius taken per interval.
    #[test]
    fn a_cycle_of_intervals_is_judged_on_their_product() {
        let m = LoopModel::paper_reference();
        let (t, dt, tau) = (1.0 / 30.0, 0.001, 0.15);
        let cycle = single_worker_cycle(t, tau, Timing::Engine { dt }).unwrap();
        assert!(cycle.len() > 1, "{cycle:?}");
        let matrices = cycle
            .iter()
            .map(|&iv| single_worker_interval_matrix(&m, t, iv).unwrap());
        let product = matrices.reduce(|earlier, f| f * earlier).unwrap();
        let want = spectral_radius(&product)
            .unwrap()
            .powf(1.0 / cycle.len() as f64);
        let got = single_worker_stability(&m, t, tau, Timing::Engine { dt }).unwrap();
        assert!(
            (got.spectral_radius - want).abs() < 1e-12,
            "{got:?} vs {want}"
        );
        assert_eq!(got.stable, want < 1.0);
    }

    #[test]
    fn single_worker_limit_is_below_pipelined_and_engine_within_dt_of_ideal() {
        let m = LoopModel::paper_reference();
        let piped = crate::analysis::sampled::sampled_delay_margin(&m, 0.04)
            .unwrap()
            .unwrap();
        let ideal = single_worker_delay_margin(&m, 0.04, Timing::Ideal)
            .unwrap()
            .unwrap();
        let engine = single_worker_delay_margin(&m, 0.04, Timing::Engine { dt: 0.001 })
            .unwrap()
            .unwrap();
        assert!(ideal < piped - 0.1, "{ideal} vs {piped}");
        assert!((engine - ideal).abs() <= 0.001, "{engine} vs {ideal}");
        // at the engine limit stable, one step more unstable
        let at = |tau: f64| {
            single_worker_stability(&m, 0.04, tau, Timing::Engine { dt: 0.001 })
                .unwrap()
                .stable
        };
        assert!(at(engine) && !at(engine + 0.001));
        // the engine rule's limit is a whole step count: stable there, unstable one step more
        for (t, dt) in [
            (1.0 / 30.0, 0.001),
            (0.05, 0.002),
            (0.04, 0.0005),
            (0.025, 0.001),
        ] {
            let limit = single_worker_delay_margin(&m, t, Timing::Engine { dt })
                .unwrap()
                .unwrap();
            let at = |tau: f64| {
                single_worker_stability(&m, t, tau, Timing::Engine { dt })
                    .unwrap()
                    .stable
            };
            assert!(at(limit) && !at(limit + dt), "t {t} dt {dt}: {limit}");
        }
    }

    /// The bounds on a delay hold at their values: 1e12 frames (ideal timing) and
    /// [`MAX_DELAY_STEPS`] physics steps (the engine's rule), one more refused.
    #[test]
    fn delays_are_bounded_in_frames_and_in_steps_at_their_limits() {
        let frames = |tau: f64| single_worker_cycle(1.0, tau, Timing::Ideal);
        assert_eq!(frames(1e12).unwrap()[0].h, 1e12);
        assert!(matches!(
            frames(1e12 + 1.0),
            Err(AnalysisError::InvalidInput(Refusal::DelayFrames { .. }))
        ));
        let most = MAX_DELAY_STEPS as f64;
        for dt in [1.0, 0.5, 1e-3] {
            assert_eq!(
                delay_steps(most * dt, dt).unwrap(),
                MAX_DELAY_STEPS,
                "dt {dt}"
            );
            // one step more, and well past the limit
            for tau in [(most + 2.0) * dt, 4.0 * most * dt] {
                assert!(
                    matches!(
                        delay_steps(tau, dt),
                        Err(AnalysisError::InvalidInput(Refusal::DelaySteps { most: m, .. }))
                            if m == MAX_DELAY_STEPS
                    ),
                    "dt {dt}, tau {tau}"
                );
            }
        }
        // the longest delay's cycle: the first frame captured at or after the arrival, found
        // from the frame the arrival falls in (not by walking ~2.7e10 frames to it)
        let d = MAX_DELAY_STEPS;
        assert_eq!(
            engine_cycle_steps(0.04, 0.001, d).unwrap(),
            vec![d.div_ceil(40) * 40]
        );
        // and at 30 fps (captures at 0, 34, 67, 100, ... steps: a schedule of three frames),
        // with a delay of 2^50 steps: each interval is the delay up to the next capture
        let d = 1u64 << 50;
        let cycle = engine_cycle_steps(1.0 / 30.0, 0.001, d).unwrap();
        // (2^50 = 24 mod 100: from 0 the next capture is at +10, from 34 and 67 at +9)
        assert_eq!(cycle, vec![d + 10, d + 9, d + 9]);
        // ordinary delays count their steps, an exact multiple not rounded up
        assert_eq!(delay_steps(1.2, 1e-3).unwrap(), 1200);
        assert_eq!(delay_steps(0.1, 0.001).unwrap(), 100);
        assert_eq!(delay_steps(0.1005, 0.001).unwrap(), 101);
    }

    /// A physics step that is not a positive time is refused as such, by every entry that
    /// takes one (not by what a zero or negative step would make of the delay).
    #[test]
    fn a_physics_step_that_is_not_positive_is_named() {
        let named = |r: Result<()>| {
            matches!(
                r,
                Err(AnalysisError::InvalidInput(Refusal::NotPositive {
                    what: "physics step",
                    ..
                }))
            )
        };
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            if dt.is_finite() {
                assert!(named(delay_steps(0.1, dt).map(drop)), "{dt}");
                assert!(named(engine_cycle_steps(0.04, dt, 3).map(drop)), "{dt}");
                let cycle = single_worker_cycle(0.04, 0.1, Timing::Engine { dt });
                assert!(named(cycle.map(drop)), "{dt}");
            } else {
                assert!(delay_steps(0.1, dt).is_err(), "{dt}");
            }
        }
    }

    /// A single worker's stability reports the frames its cycle spans on average and the
    /// delay of its first interval; the modes dispatch to their own analyses by name.
    #[test]
    fn single_worker_stability_reports_its_cycle_and_modes_dispatch() {
        let m = LoopModel::paper_reference();
        let s = single_worker_stability(&m, 0.04, 0.1, Timing::Ideal).unwrap();
        assert_eq!((s.tau, s.frames, s.delta_s), (0.1, 3, 0.1));
        // 30 fps at 1 ms, 150 steps: a cycle of intervals of 5 frames each on average
        let e =
            single_worker_stability(&m, 1.0 / 30.0, 0.15, Timing::Engine { dt: 0.001 }).unwrap();
        assert_eq!((e.frames, e.delta_s), (5, 0.15));
        assert_eq!(
            processing_name(ProcessingKind::SingleWorker),
            "single_worker"
        );
        assert_eq!(processing_name(ProcessingKind::Pipelined), "pipelined");
        let (t, dt, tau) = (0.04, 0.001, 0.3);
        assert_eq!(
            mode_delay_margin(&m, ProcessingKind::Pipelined, t, dt).unwrap(),
            sampled_delay_margin(&m, t).unwrap()
        );
        assert_eq!(
            mode_delay_margin(&m, ProcessingKind::SingleWorker, t, dt).unwrap(),
            single_worker_delay_margin(&m, t, Timing::Engine { dt }).unwrap()
        );
        assert_eq!(
            mode_stability(&m, ProcessingKind::Pipelined, t, dt, tau).unwrap(),
            sampled_stability(&m, t, tau).unwrap()
        );
        assert_eq!(
            mode_stability(&m, ProcessingKind::SingleWorker, t, dt, tau).unwrap(),
            single_worker_stability(&m, t, tau, Timing::Engine { dt }).unwrap()
        );
        // the two modes differ here, so the dispatch is seen
        assert_ne!(
            mode_delay_margin(&m, ProcessingKind::Pipelined, t, dt).unwrap(),
            mode_delay_margin(&m, ProcessingKind::SingleWorker, t, dt).unwrap()
        );
    }

    /// The single worker scans the pipelined range ([`sampled_scan_limit`], whose test pins
    /// its ends): a loop that tolerates any constant delay is stable over all of it.
    #[test]
    fn the_single_worker_scan_ends_past_twice_the_continuous_limit() {
        let gentle = LoopModel::paper_reference().with_kp(1e-3);
        assert_eq!(
            single_worker_delay_margin(&gentle, 0.04, Timing::Ideal).unwrap(),
            None
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(single_worker_cycle(0.0, 0.1, Timing::Ideal).is_err());
        assert!(single_worker_cycle(0.04, -1.0, Timing::Ideal).is_err());
        assert!(single_worker_cycle(0.04, 1e20, Timing::Engine { dt: 0.001 }).is_err());
        assert!(single_worker_cycle(0.04, 1e300, Timing::Ideal).is_err());
        assert!(single_worker_cycle(0.04, 0.1, Timing::Engine { dt: 0.0 }).is_err());
    }
}
