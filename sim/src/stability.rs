//! The stability verdict of a run, from the envelope of the tracking error over time rather
//! than one threshold on the last sample.
//!
//! Rule (documented in the README): the judged window is the second half of the time after
//! the first measurement arrived, and the signals are the pan and tilt gaze errors
//! `e = target - head`. Their envelope growth rate `sigma` is the least-squares slope of
//! `ln(swing)` against time, a swing being the peak-to-peak change between successive turning
//! points ([`oscillation_growth_rate`]; a steady lag cancels in a swing); growth counts when
//! the fit's lower two-standard-error bound passes `growth_per_s`. With fewer than
//! [`MIN_SWINGS`] swings there is no established oscillation: then the window's
//! least-squares line is removed, the peak deviations `A1`, `A2` of its two halves give
//! `sigma = ln(A2 / A1) / (window / 2)`, and growth needs `A2 > 2 A1` as well. `A2` is the
//! final amplitude in either case. Then, in this order:
//! * `diverged`: a state left [`crate::engine::DIVERGENCE_LIMIT`] (the run stopped early);
//! * `lost_target`: more than `lost_fraction` of the frames processed in the window found no
//!   target;
//! * `growing_oscillation`: `sigma > growth_per_s` (see above) and `A2 > settle_tol`;
//! * `limit_cycle`: a sustained deviation `A2 > settle_tol` (not surely decaying: the swings'
//!   upper two-standard-error bound on the rate is above `-growth_per_s`) while some axis
//!   limit was active in more than `saturation_fraction` of the window, or while the target
//!   swung out of view in more than 5 % of its frames (the field of view is the limit then);
//! * `slow_growth`: the swings grow for sure but slower than the band: the fit's lower
//!   two-standard-error bound is above 0 (not above `growth_per_s`), and `A2 > settle_tol`.
//!   Near the stability limit a loop grows by well under 2 %/s; on a finite run that is still
//!   growth, and calling it stable would contradict the analysis' limit (issue #25);
//! * otherwise `settled` (`A2 <= settle_tol`) or `tracking` (bounded, e.g. a moving target).
//!
//! `stable` is true for `settled` and `tracking` only.
//!
//! The verdict's `growth_per_s` band is deliberately wide (a loop whose envelope changes by
//! less than 2 %/s is not called unstable on a finite run). Locating the stability *boundary*
//! (`avsim sweep --critical`) needs the sign of the swing growth rate itself; every swing
//! enters that fit, not just two peaks.

use crate::engine::{RunOutcome, Trace};
use crate::model::StabilityRules;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    Settled,
    Tracking,
    GrowingOscillation,
    LimitCycle,
    LostTarget,
    Diverged,
    /// Swings that grow for sure (lower two-standard-error bound above 0) but slower than
    /// `growth_per_s`: not stable.
    SlowGrowth,
}

#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub stable: bool,
    pub verdict: VerdictKind,
    /// Envelope growth rate of the worse axis, 1/s (positive: growing).
    pub growth_rate_per_s: f64,
    /// Peak deviation in the last quarter of the run, degrees.
    pub final_amplitude_deg: f64,
    /// Fraction of the judged window with an axis limit active.
    pub saturated_fraction: f64,
    /// Fraction of frames processed in the judged window that lost the target.
    pub lost_fraction: f64,
}

/// Peak deviations from the window's least-squares line in its two halves: the line takes
/// out a steady tracking lag and a slow drift (a target crossing the view), so what is left
/// is the oscillation whose envelope decides.
fn half_amplitudes(t: &[f64], x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (tm, xm) = (t.iter().sum::<f64>() / n, x.iter().sum::<f64>() / n);
    let (mut stt, mut stx) = (0.0, 0.0);
    for (ti, xi) in t.iter().zip(x) {
        stt += (ti - tm) * (ti - tm);
        stx += (ti - tm) * (xi - xm);
    }
    let slope = if stt > 0.0 { stx / stt } else { 0.0 };
    let dev = |i: usize| (x[i] - (xm + slope * (t[i] - tm))).abs();
    let mid = x.len() / 2;
    let peak = |r: std::ops::Range<usize>| r.map(dev).fold(0.0f64, f64::max);
    (peak(0..mid), peak(mid..x.len()))
}

/// Fraction of lost frames above which a sustained oscillation is taken to be bounded by the
/// field of view (the target swings out of the image and back), i.e. a limit cycle.
pub const INTERMITTENT_LOSS: f64 = 0.05;

pub fn judge(outcome: &RunOutcome, rules: &StabilityRules) -> Verdict {
    let tr = &outcome.trace;
    let window = JudgedWindow::of(outcome);
    // at least two samples, so a slope can be fitted
    let a = window.first.min(tr.t_s.len().saturating_sub(2));
    let half_span = 0.5 * (window.end_t - window.start_t).max(1e-12);
    let mut growth = f64::NEG_INFINITY;
    let mut final_amp: f64 = 0.0;
    for e in gaze_errors(tr, a) {
        if e.len() < 4 {
            continue;
        }
        let (a1, a2) = half_amplitudes(&tr.t_s[a..], &e);
        final_amp = final_amp.max(a2);
        if a1.max(a2) < 1e-12 {
            continue; // an axis that does not move says nothing about growth
        }
        // Tiny floors keep ln finite for exactly settled signals.
        let g = (a2.max(1e-300) / a1.max(1e-300)).ln() / half_span;
        growth = growth.max(g);
    }
    if !growth.is_finite() {
        growth = 0.0;
    }
    // An established oscillation (enough swings) has its growth measured swing by swing; the
    // peak-of-halves estimate is kept only where there is none, and there it must see the
    // envelope at least double before it calls growth: without swings, a half-window shorter
    // than a moving target's period sees the tracking lag change, not the loop grow.
    // Growth must be significant: the lower two-standard-error bound of the fitted rate has to
    // pass the threshold, so swings driven by an irregular target do not count.
    let fits: Vec<SwingFit> = oscillation_fits(outcome).collect();
    let lower_bound = fits
        .iter()
        .map(|f| (f.rate, f.rate - 2.0 * f.std_err))
        .reduce(|a, b| if b.1 > a.1 { b } else { a });
    // Decaying for sure: every axis' swings shrink faster than the band, beyond two standard
    // errors (a jittery latency makes the fit noisy; noise is not decay).
    let decaying = if fits.is_empty() {
        growth < -rules.growth_per_s
    } else {
        fits.iter()
            .all(|f| f.rate + 2.0 * f.std_err < -rules.growth_per_s)
    };
    let growing = match lower_bound {
        Some((rate, lower)) => {
            growth = rate;
            lower > rules.growth_per_s
        }
        None => growth > rules.growth_per_s.max(std::f64::consts::LN_2 / half_span),
    };
    // growth beyond doubt, if slower than the band
    let surely_growing = lower_bound.is_some_and(|(_, lower)| lower > 0.0);
    let saturated = &tr.saturated[a..];
    let saturated_fraction =
        saturated.iter().filter(|s| **s).count() as f64 / saturated.len().max(1) as f64;
    let (processed, lost) = outcome.frames.processed_since(window.start_t);
    let lost_fraction = if processed == 0 {
        1.0
    } else {
        lost as f64 / processed as f64
    };
    let tol = rules.settle_tol_rad;
    let verdict = if outcome.diverged_at_s.is_some() {
        VerdictKind::Diverged
    } else if outcome.frames.first_arrival_s.is_none() || lost_fraction > rules.lost_fraction {
        VerdictKind::LostTarget
    } else if growing && final_amp > tol {
        VerdictKind::GrowingOscillation
    } else if final_amp > tol
        && !decaying
        && (saturated_fraction > rules.saturation_fraction || lost_fraction > INTERMITTENT_LOSS)
    {
        VerdictKind::LimitCycle
    } else if surely_growing && final_amp > tol {
        VerdictKind::SlowGrowth
    } else if final_amp <= tol {
        VerdictKind::Settled
    } else {
        VerdictKind::Tracking
    };
    Verdict {
        stable: matches!(verdict, VerdictKind::Settled | VerdictKind::Tracking),
        verdict,
        growth_rate_per_s: growth,
        final_amplitude_deg: final_amp.to_degrees(),
        saturated_fraction,
        lost_fraction,
    }
}

/// Smallest reversal (as a fraction of the window's range of the error) that counts as a
/// turning point: it keeps ripple inside a frame (each held setpoint step) from being taken
/// for a swing of the oscillation.
pub const TURNING_HYSTERESIS: f64 = 0.05;

/// Fewest swings a growth-rate fit needs; with fewer the oscillation has decayed or never
/// formed, and the fit would be a line through two points.
pub const MIN_SWINGS: usize = 4;

/// Envelope growth rate, 1/s, of the oscillation of the pan and tilt errors in the judged
/// window (the worse axis): slope of `ln(swing)` against time, where a swing is the
/// peak-to-peak change between successive turning points (see the module docs). `None` when
/// no axis has [`MIN_SWINGS`] swings larger than `1e-12` rad (settled, or monotonic).
pub fn oscillation_growth_rate(outcome: &RunOutcome) -> Option<f64> {
    oscillation_fits(outcome).map(|f| f.rate).reduce(f64::max)
}

/// The growth-rate fit of one error signal: the slope of `ln(swing)` and its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingFit {
    pub rate: f64,
    pub std_err: f64,
}

/// Swing fits of the pan and tilt errors in the judged window (axes without an established
/// oscillation are left out).
fn oscillation_fits(outcome: &RunOutcome) -> impl Iterator<Item = SwingFit> + '_ {
    let tr = &outcome.trace;
    let a = JudgedWindow::of(outcome).first;
    gaze_errors(tr, a).filter_map(move |e| swing_fit(&tr.t_s[a..], &e))
}

/// The judged window of a run: the second half of the time after the first arrival.
struct JudgedWindow {
    /// Index of its first trace sample.
    first: usize,
    start_t: f64,
    end_t: f64,
}

impl JudgedWindow {
    fn of(outcome: &RunOutcome) -> Self {
        let t = &outcome.trace.t_s;
        let first_arrival = outcome.frames.first_arrival_s.unwrap_or(0.0);
        let end_t = t.last().copied().unwrap_or(0.0);
        let start_t = first_arrival + 0.5 * (end_t - first_arrival);
        Self {
            first: t.partition_point(|t| *t < start_t),
            start_t,
            end_t,
        }
    }
}

/// The pan and tilt gaze errors `target - head` from trace sample `a` on.
fn gaze_errors(tr: &Trace, a: usize) -> impl Iterator<Item = Vec<f64>> + '_ {
    [
        (&tr.pan_rad, &tr.target_pan_rad),
        (&tr.tilt_rad, &tr.target_tilt_rad),
    ]
    .into_iter()
    .map(move |(head, target)| {
        head[a..]
            .iter()
            .zip(&target[a..])
            .map(|(h, t)| t - h)
            .collect()
    })
}

/// Turning points of `x` with a reversal of at least `h`: indices of confirmed extrema. The
/// window's first sample and the last, still unconfirmed extremum are not turning points.
fn turning_points(x: &[f64], h: f64) -> Vec<usize> {
    let mut out = Vec::new();
    let Some(&first) = x.first() else {
        return out;
    };
    // direction: +1 looking for a maximum, -1 for a minimum, 0 not known yet
    let mut dir = 0i8;
    let (mut cand, mut cand_v) = (0usize, first);
    let (mut lo, mut hi) = ((0usize, first), (0usize, first));
    for (i, &v) in x.iter().enumerate().skip(1) {
        match dir {
            0 => {
                if v > hi.1 {
                    hi = (i, v);
                }
                if v < lo.1 {
                    lo = (i, v);
                }
                if hi.1 - lo.1 >= h {
                    // the earlier of the two is where the first swing started (not a turning
                    // point: the window may have cut it), the later is the candidate
                    if hi.0 > lo.0 {
                        dir = 1;
                        (cand, cand_v) = hi;
                    } else {
                        dir = -1;
                        (cand, cand_v) = lo;
                    }
                }
            }
            1 => {
                if v > cand_v {
                    (cand, cand_v) = (i, v);
                } else if cand_v - v >= h {
                    out.push(cand);
                    dir = -1;
                    (cand, cand_v) = (i, v);
                }
            }
            _ => {
                if v < cand_v {
                    (cand, cand_v) = (i, v);
                } else if v - cand_v >= h {
                    out.push(cand);
                    dir = 1;
                    (cand, cand_v) = (i, v);
                }
            }
        }
    }
    out
}

/// Growth rate of the swings of `x(t)`, or `None` with fewer than [`MIN_SWINGS`].
fn swing_fit(t: &[f64], x: &[f64]) -> Option<SwingFit> {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    let range = hi - lo;
    if range.is_nan() || range <= 1e-12 {
        return None;
    }
    let tp = turning_points(x, (TURNING_HYSTERESIS * range).max(1e-12));
    let pts: Vec<(f64, f64)> = tp
        .windows(2)
        .map(|w| (0.5 * (t[w[0]] + t[w[1]]), (x[w[1]] - x[w[0]]).abs()))
        .filter(|(_, s)| *s > 1e-12)
        .map(|(tm, s)| (tm, s.ln()))
        .collect();
    if pts.len() < MIN_SWINGS {
        return None;
    }
    let n = pts.len() as f64;
    let tm = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let ym = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut stt, mut sty) = (0.0, 0.0);
    for (x, y) in &pts {
        stt += (x - tm) * (x - tm);
        sty += (x - tm) * (y - ym);
    }
    if stt <= 0.0 {
        return None;
    }
    let rate = sty / stt;
    let residual: f64 = pts
        .iter()
        .map(|(x, y)| (y - ym - rate * (x - tm)).powi(2))
        .sum();
    let std_err = (residual / (n - 2.0).max(1.0) / stt).sqrt();
    Some(SwingFit { rate, std_err })
}

#[cfg(test)]
fn swing_growth(t: &[f64], x: &[f64]) -> Option<f64> {
    swing_fit(t, x).map(|f| f.rate)
}

#[cfg(test)]
mod oscillation_tests {
    use super::*;

    #[test]
    fn half_amplitudes_take_out_the_level_and_the_drift() {
        // A ramp from a level, with a 0.3 swing in the first half and 0.1 in the second: the
        // least-squares line removes level and slope, so the swings are what is left.
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.005).collect();
        let x: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let a = if i < 1000 { 0.3 } else { 0.1 };
                4.0 + 2.0 * t + a * (2.0 * std::f64::consts::PI * 2.0 * t).sin()
            })
            .collect();
        let (a1, a2) = half_amplitudes(&t, &x);
        // the fitted line is off the true one by the swings' own projection: a few 1e-3
        assert!((a1 - 0.3).abs() < 0.01, "first half {a1}");
        assert!((a2 - 0.1).abs() < 0.01, "second half {a2}");
    }

    fn damped(sigma: f64, offset: f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..20_000).map(|i| i as f64 * 1e-3).collect();
        // a frame-rate staircase ripple on top must not create turning points
        let x = t
            .iter()
            .map(|t| {
                offset
                    + 0.1 * (sigma * t).exp() * (2.0 * t + 0.3).sin()
                    + 1e-4 * ((t * 25.0).fract() - 0.5)
            })
            .collect();
        (t, x)
    }

    #[test]
    fn recovers_the_envelope_rate_with_its_sign_despite_an_offset() {
        for sigma in [-0.05, -0.001, 0.001, 0.05] {
            let (t, x) = damped(sigma, 3.0);
            let g = swing_growth(&t, &x).unwrap();
            assert!((g - sigma).abs() < 2e-4, "sigma {sigma}: got {g}");
            assert_eq!(g > 0.0, sigma > 0.0);
        }
    }

    #[test]
    fn too_few_swings_is_none() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        let ramp: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        assert_eq!(swing_growth(&t, &ramp), None);
        let flat = vec![1.0; t.len()];
        assert_eq!(swing_growth(&t, &flat), None);
        let one_swing: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
        assert_eq!(swing_growth(&t, &one_swing), None);
        // two periods: turning points at 0.25, 0.75, 1.25 and 1.75 s, three swings
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let three: Vec<f64> = t
            .iter()
            .map(|t| (std::f64::consts::TAU * t).sin())
            .collect();
        assert_eq!(turning_points(&three, 0.1).len(), 4);
        assert_eq!(swing_growth(&t, &three), None);
    }

    #[test]
    fn turning_points_ignore_small_reversals() {
        let x = [0.0, 1.0, 0.95, 1.2, 0.0, -1.0, -0.97, -1.1, 0.5];
        assert_eq!(turning_points(&x, 0.2), vec![3, 7]);
        // at any level, and also a small dip before the first swing
        let x = [5.0, 4.9, 5.0, 6.0, 5.0, 4.0, 5.0];
        assert_eq!(turning_points(&x, 0.5), vec![3, 5]);
    }

    #[test]
    fn a_flat_extremum_turns_where_it_was_first_reached() {
        let x = [0.0, 1.0, 1.0, 1.0, 0.0, -1.0, -1.0, 0.0];
        assert_eq!(turning_points(&x, 0.5), vec![1, 5]);
    }
}

/// `judge` on synthetic runs whose verdict follows from the rules in the module docs: 20 s
/// at 10 ms, first arrival at 0 (judged window 10-20 s), 25 frames/s, default thresholds
/// (growth 0.02/s, settle 0.05 deg, saturation 25 %, lost 50 %).
#[cfg(test)]
mod judge_tests {
    use super::*;
    use crate::engine::history::{ProcessedFrame, TraceSample};
    use crate::engine::{ErrorStats, FrameStats, Trace};

    /// A step at `t` with pan error `pan_e` and tilt error `tilt_e` (the target at pan 0.2).
    fn sample(t: f64, pan_e: f64, tilt_e: f64, saturated: bool) -> TraceSample {
        TraceSample {
            t_s: t,
            pan_rad: 0.2 - pan_e,
            tilt_rad: -tilt_e,
            target_pan_rad: 0.2,
            target_tilt_rad: 0.0,
            gaze_error_rad: pan_e.hypot(tilt_e),
            saturated,
        }
    }

    /// The steps of 0-20 s at 10 ms.
    fn every_10_ms(f: impl Fn(f64) -> TraceSample) -> impl Iterator<Item = TraceSample> {
        (0..=2000).map(move |i| f(i as f64 * 0.01))
    }

    /// Frames `k` in `frames` captured at `k * 0.04` s, lost where `lost(k)`; the first
    /// arrived at 0.
    fn frames_of(frames: std::ops::Range<u64>, lost: impl Fn(u64) -> bool) -> FrameStats {
        let mut stats = FrameStats::default();
        stats.first_arrival_s = Some(0.0);
        for k in frames {
            stats.push_processed(ProcessedFrame {
                t_capture_s: k as f64 * 0.04,
                lost: lost(k),
            });
        }
        stats
    }

    /// A run of these steps and frames.
    fn outcome(steps: impl IntoIterator<Item = TraceSample>, frames: FrameStats) -> RunOutcome {
        let mut trace = Trace::default();
        for s in steps {
            trace.push(s);
        }
        trace.finish();
        RunOutcome {
            trace,
            frames,
            errors: ErrorStats::default(),
            diverged_at_s: None,
            cameras: None,
        }
    }

    /// A run whose pan error is `e(t)` (tilt error 0), saturated where `sat(t)`, frame `k`
    /// (of 0..=500) lost where `lost(k)`.
    fn run(
        e: impl Fn(f64) -> f64,
        sat: impl Fn(f64) -> bool,
        lost: impl Fn(u64) -> bool,
    ) -> RunOutcome {
        outcome(
            every_10_ms(|t| sample(t, e(t), 0.0, sat(t))),
            frames_of(0..501, lost),
        )
    }

    fn judged(outcome: &RunOutcome) -> Verdict {
        judge(outcome, &StabilityRules::default())
    }

    const A: f64 = 0.01; // rad, 0.57 deg: above the settle tolerance

    #[test]
    fn a_decayed_oscillation_is_settled() {
        let v = judged(&run(
            |t| 0.1 * (-t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::Settled);
        assert!(v.stable);
        assert!(v.final_amplitude_deg < 0.05);
        // serialised names are the contract of summary.json
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "settled");
    }

    #[test]
    fn a_sustained_unsaturated_oscillation_is_tracking() {
        // Five whole periods of a cosine in the window 10-20 s: its least-squares line is 0
        // (mean 0, and (t - 15) cos is odd about the middle), so the peak deviation from the
        // line is the amplitude itself (sampled at its peaks every 2 s exactly).
        let v = judged(&run(
            |t| A * (std::f64::consts::PI * (t - 10.0)).cos(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::Tracking);
        assert!(v.stable);
        let want = A.to_degrees();
        assert!((v.final_amplitude_deg / want - 1.0).abs() < 1e-3, "{v:?}");
        assert!(v.growth_rate_per_s.abs() < 0.01, "{v:?}");
        assert_eq!(v.saturated_fraction, 0.0);
        assert_eq!(v.lost_fraction, 0.0);
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "tracking");
    }

    #[test]
    fn a_sustained_oscillation_at_a_limit_or_out_of_view_is_a_limit_cycle() {
        let v = judged(&run(|t| A * (2.0 * t).sin(), |t| t > 5.0, |_| false));
        assert_eq!(v.verdict, VerdictKind::LimitCycle);
        assert!(!v.stable);
        assert_eq!(v.saturated_fraction, 1.0);
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "limit_cycle");
        // saturated in 20 % of the window (< 25 %): not a limit cycle
        let v = judged(&run(|t| A * (2.0 * t).sin(), |t| t >= 18.0, |_| false));
        assert_eq!(v.verdict, VerdictKind::Tracking, "{v:?}");
        assert!((v.saturated_fraction - 0.2).abs() < 0.01, "{v:?}");
        // every 10th frame lost: 10 % > 5 % of the frames, bounded by the field of view
        let v = judged(&run(|t| A * (2.0 * t).sin(), |_| false, |k| k % 10 == 0));
        assert_eq!(v.verdict, VerdictKind::LimitCycle, "{v:?}");
        assert!((v.lost_fraction - 0.1).abs() < 0.01, "{v:?}");
        // a decaying one at a limit is not
        let v = judged(&run(
            |t| 0.5 * (-0.3 * t).exp() * (2.0 * t).sin(),
            |_| true,
            |_| false,
        ));
        assert_ne!(v.verdict, VerdictKind::LimitCycle, "{v:?}");
    }

    #[test]
    fn a_growing_oscillation_is_growing_at_its_envelope_rate() {
        let v = judged(&run(
            |t| 1e-3 * (0.2 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::GrowingOscillation);
        assert!(!v.stable);
        // swing fit of e^{0.2 t} sin 2t: the envelope rate 0.2/s
        assert!((v.growth_rate_per_s - 0.2).abs() < 0.01, "{v:?}");
        assert_eq!(
            serde_json::to_value(v.verdict).unwrap(),
            "growing_oscillation"
        );
        // the same growth below the settle tolerance is settled
        let v = judged(&run(
            |t| 1e-8 * (0.2 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::Settled, "{v:?}");
    }

    #[test]
    fn growth_without_swings_needs_the_envelope_to_double() {
        // A monotonic exponential: no turning points. Halves of the window (5 s each): the
        // peak deviation from the line grows by far more than 2x.
        let mut out = run(|t| 1e-4 * (0.5 * t).exp(), |_| false, |_| false);
        out.frames.first_arrival_s = Some(2.0);
        let v = judged(&out);
        assert_eq!(v.verdict, VerdictKind::GrowingOscillation, "{v:?}");
        // its rate is the peak-of-halves one: ln(a2 / a1) over half the judged window, the
        // second half of the run after the first arrival (11..20 s: 4.5 s)
        let tr = &out.trace;
        let from = tr.t_s.partition_point(|t| *t < 11.0);
        let e: Vec<f64> = (from..tr.t_s.len())
            .map(|i| tr.target_pan_rad[i] - tr.pan_rad[i])
            .collect();
        let (a1, a2) = half_amplitudes(&tr.t_s[from..], &e);
        let want = (a2 / a1).ln() / 4.5;
        assert!(
            (v.growth_rate_per_s - want).abs() < 1e-9 * want,
            "{} vs {want}",
            v.growth_rate_per_s
        );
        // a slow drift whose deviation from the line is only curvature, not doubling
        let v = judged(&run(|t| A * (0.05 * t).sin(), |_| false, |_| false));
        assert_ne!(v.verdict, VerdictKind::GrowingOscillation, "{v:?}");
    }

    #[test]
    fn mostly_lost_frames_or_no_arrival_is_a_lost_target() {
        let v = judged(&run(|_| 0.0, |_| false, |k| k % 10 < 6));
        assert_eq!(v.verdict, VerdictKind::LostTarget);
        assert!(!v.stable);
        assert!((v.lost_fraction - 0.6).abs() < 0.01, "{v:?}");
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "lost_target");
        // it outranks growth
        let v = judged(&run(
            |t| 1e-3 * (0.2 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| true,
        ));
        assert_eq!(v.verdict, VerdictKind::LostTarget);
        let mut never = run(|_| 0.0, |_| false, |_| false);
        never.frames.first_arrival_s = None;
        assert_eq!(judged(&never).verdict, VerdictKind::LostTarget);
    }

    #[test]
    fn a_moving_target_tracked_exactly_is_settled() {
        // The error is target - head: a head that follows a swinging target exactly has
        // none, whatever the target's own swing.
        let steps = every_10_ms(|t| {
            let target = 0.2 * (1.3 * t).sin();
            TraceSample {
                pan_rad: target,
                target_pan_rad: target,
                ..sample(t, 0.0, 0.0, false)
            }
        });
        let out = outcome(steps, frames_of(0..501, |_| false));
        let v = judged(&out);
        assert_eq!(v.verdict, VerdictKind::Settled, "{v:?}");
        assert_eq!(v.final_amplitude_deg, 0.0);
        assert_eq!(oscillation_growth_rate(&out), None);
    }

    #[test]
    fn a_saturated_monotonic_decay_is_not_a_limit_cycle() {
        // No swings: the peak-of-halves rate decides, and a motionless axis (tilt) must not
        // hide the pan axis' decay behind a rate of 0.
        let v = judged(&run(|t| 0.5 * (-0.2 * t).exp(), |_| true, |_| false));
        assert!(v.growth_rate_per_s < -0.05, "{v:?}");
        assert!(
            v.final_amplitude_deg > StabilityRules::default().settle_tol_rad.to_degrees(),
            "{v:?}"
        );
        assert_eq!(v.verdict, VerdictKind::Tracking, "{v:?}");
    }

    /// [`run`] with a pan error `pan(t)` and a tilt error `tilt(t)`.
    fn two_axes(pan: impl Fn(f64) -> f64, tilt: impl Fn(f64) -> f64) -> RunOutcome {
        outcome(
            every_10_ms(|t| sample(t, pan(t), tilt(t), false)),
            frames_of(0..501, |_| false),
        )
    }

    #[test]
    fn the_axis_that_grows_decides_over_one_that_decays() {
        let grows = |t: f64| 1e-3 * (0.3 * t).exp() * (2.0 * t).sin();
        let decays = |t: f64| 0.05 * (-0.3 * t).exp() * (2.5 * t).sin();
        // whichever axis it is
        for out in [two_axes(grows, decays), two_axes(decays, grows)] {
            let v = judged(&out);
            assert_eq!(v.verdict, VerdictKind::GrowingOscillation, "{v:?}");
            assert!((v.growth_rate_per_s - 0.3).abs() < 0.03, "{v:?}");
            let rate = oscillation_growth_rate(&out).unwrap();
            assert!((rate - 0.3).abs() < 0.03, "{rate}");
        }
    }

    #[test]
    fn the_oscillation_growth_rate_is_the_swing_rate_of_the_worse_axis() {
        // e^{-0.1 t} sin 2t on pan, e^{-0.2 t} sin 2.5t on tilt: the slower decay
        let out = two_axes(
            |t| 0.05 * (-0.1 * t).exp() * (2.0 * t).sin(),
            |t| 0.05 * (-0.2 * t).exp() * (2.5 * t).sin(),
        );
        let rate = oscillation_growth_rate(&out).unwrap();
        assert!((rate + 0.1).abs() < 2e-3, "{rate}");
        // the window is the second half after the first arrival: a decay that stops before
        // it (here at 10 s, then a steady swing) is not in it
        let mut out = two_axes(
            |t| 0.05 * (-0.3 * t.min(10.0)).exp() * (2.0 * t).sin(),
            |_| 0.0,
        );
        let rate = oscillation_growth_rate(&out).unwrap();
        assert!(rate.abs() < 2e-3, "{rate}");
        // ... but it is when the first measurement arrived early enough (window 0-20 s)
        out.frames.first_arrival_s = Some(-20.0);
        let rate = oscillation_growth_rate(&out).unwrap();
        assert!(rate < -0.05, "{rate}");
        // no swings: none
        assert_eq!(
            oscillation_growth_rate(&two_axes(|t| 1e-3 * t, |_| 0.0)),
            None
        );
    }

    /// Swings of irregular size but no trend: peaks of alternating sign at every whole second,
    /// their sizes in the judged window (11-19 s) a palindrome about 15 s, so the fitted rate
    /// is 0 and its standard error ~0.03/s (more than the 0.02/s band).
    fn irregular(t: f64) -> f64 {
        const SIZES: [f64; 9] = [1.0, 2.0, 0.5, 1.5, 0.4, 1.5, 0.5, 2.0, 1.0];
        let peak = |k: i64| {
            let size = if (11..=19).contains(&k) {
                SIZES[(k - 11) as usize]
            } else {
                1.0
            };
            if k % 2 == 0 {
                size
            } else {
                -size
            }
        };
        let k = t.floor() as i64;
        let (p, q) = (peak(k), peak(k + 1));
        A * (0.5 * (p + q) + 0.5 * (p - q) * (std::f64::consts::PI * (t - k as f64)).cos())
    }

    #[test]
    fn irregular_swings_are_neither_growth_nor_decay() {
        let out = run(irregular, |_| false, |_| false);
        let fit = oscillation_fits(&out).next().unwrap();
        assert!(fit.rate.abs() < 1e-9, "{fit:?}");
        // the slope's standard error sqrt(SSR / (n - 2) / Sxx) from the swings as built: the
        // sums of successive peak sizes, at 11.5, ..., 18.5 s (Sxx = 42 s^2)
        let ln_swings: Vec<f64> = [3.0f64, 2.5, 2.0, 1.9, 1.9, 2.0, 2.5, 3.0]
            .iter()
            .map(|s| (A * s).ln())
            .collect();
        let mean = ln_swings.iter().sum::<f64>() / 8.0;
        let ssr: f64 = ln_swings.iter().map(|y| (y - mean).powi(2)).sum();
        let want = (ssr / 6.0 / 42.0).sqrt();
        assert!(
            (fit.std_err - want).abs() < 1e-9,
            "{} vs {want}",
            fit.std_err
        );
        assert!(fit.std_err > 0.025, "{fit:?}");
        // exactly MIN_SWINGS swings are enough: the window's last five turning points
        let t = &out.trace.t_s[1400..];
        let e: Vec<f64> = t.iter().map(|t| irregular(*t)).collect();
        assert_eq!(turning_points(&e, 0.05 * 2.0 * A).len(), 5);
        assert!(swing_fit(t, &e).is_some());
        // growth needs the lower bound past the band, so it is bounded tracking ...
        assert_eq!(judged(&out).verdict, VerdictKind::Tracking);
        // ... and decay needs the upper bound below it, so at a limit it is a limit cycle
        let v = judged(&run(irregular, |_| true, |_| false));
        assert_eq!(v.verdict, VerdictKind::LimitCycle, "{v:?}");
    }

    #[test]
    fn a_saturated_deviation_that_does_not_decay_is_a_limit_cycle() {
        // One excursion and back (a V in the window): no swings, halves of equal peak
        // deviation, a rate of 0: not decaying, so at a limit it is a limit cycle.
        let v = judged(&run(|t| A * (t - 15.0).abs() / 5.0, |_| true, |_| false));
        assert!(v.growth_rate_per_s.abs() < 1e-3, "{v:?}");
        assert_eq!(v.verdict, VerdictKind::LimitCycle, "{v:?}");
    }

    #[test]
    fn a_divergence_outranks_everything() {
        let mut out = run(|_| 0.0, |_| false, |_| true);
        out.diverged_at_s = Some(12.0);
        let v = judged(&out);
        assert_eq!(v.verdict, VerdictKind::Diverged);
        assert!(!v.stable);
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "diverged");
    }

    /// `out` with the frames of [`frames_of`]`(frames, lost)` instead of its own.
    fn with_frames(
        mut out: RunOutcome,
        frames: std::ops::Range<u64>,
        lost: impl Fn(u64) -> bool,
    ) -> RunOutcome {
        out.frames = frames_of(frames, lost);
        out
    }

    #[test]
    fn fractions_equal_to_their_thresholds_do_not_count() {
        // The rules say "more than": exactly half the judged frames lost is not a lost target
        // (frames 250..500 are the 250 captured from 10 s on)
        let out = with_frames(run(|_| 0.0, |_| false, |_| false), 0..500, |k| k % 2 == 0);
        let v = judged(&out);
        assert_eq!(v.lost_fraction, StabilityRules::default().lost_fraction);
        assert_eq!(v.verdict, VerdictKind::Settled, "{v:?}");
        // exactly 5 % lost (13 of 260) while swinging is not the field of view's limit cycle
        let swinging = run(|t| A * (2.0 * t).sin(), |_| false, |_| false);
        let out = with_frames(swinging, 0..510, |k| k >= 250 && (k - 250) % 20 == 0);
        let v = judged(&out);
        assert_eq!(v.lost_fraction, INTERMITTENT_LOSS);
        assert_eq!(v.verdict, VerdictKind::Tracking, "{v:?}");
        // saturated in exactly the threshold's fraction of the window: not a limit cycle
        let out = run(|t| A * (2.0 * t).sin(), |t| t >= 18.0, |_| false);
        let at = judged(&out).saturated_fraction;
        let rules = |saturation_fraction| StabilityRules {
            saturation_fraction,
            ..StabilityRules::default()
        };
        assert_eq!(judge(&out, &rules(at)).verdict, VerdictKind::Tracking);
        assert_eq!(
            judge(&out, &rules(0.9 * at)).verdict,
            VerdictKind::LimitCycle
        );
    }

    #[test]
    fn growth_and_decay_bounds_equal_to_the_band_do_not_count() {
        let band = |growth_per_s| StabilityRules {
            growth_per_s,
            ..StabilityRules::default()
        };
        // growing swings whose lower bound is exactly the band: not a growing oscillation,
        // but growth beyond doubt (lower bound above 0), so slow growth, not stable
        let out = run(
            |t| 1e-3 * (0.2 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        );
        let fit = oscillation_fits(&out).next().unwrap();
        let lower = fit.rate - 2.0 * fit.std_err;
        assert!(lower > 0.1, "{fit:?}");
        assert_eq!(judge(&out, &band(lower)).verdict, VerdictKind::SlowGrowth);
        assert_eq!(
            judge(&out, &band(0.99 * lower)).verdict,
            VerdictKind::GrowingOscillation
        );
        // decaying swings at a limit whose upper bound is exactly minus the band: not surely
        // decaying, so a limit cycle
        let out = run(
            |t| 0.5 * (-0.3 * t).exp() * (2.0 * t).sin(),
            |_| true,
            |_| false,
        );
        let fit = oscillation_fits(&out).next().unwrap();
        let upper = fit.rate + 2.0 * fit.std_err;
        assert!(upper < -0.1, "{fit:?}");
        assert_eq!(judge(&out, &band(-upper)).verdict, VerdictKind::LimitCycle);
        assert_ne!(
            judge(&out, &band(-0.99 * upper)).verdict,
            VerdictKind::LimitCycle
        );
    }

    #[test]
    fn growth_slower_than_the_band_but_beyond_doubt_is_slow_growth_not_stable() {
        // 0.5 %/s, a quarter of the default 2 %/s band: the paper loop just past its limit
        let out = run(
            |t| A * (0.005 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        );
        let fit = oscillation_fits(&out).next().unwrap();
        assert!(fit.rate - 2.0 * fit.std_err > 0.0, "{fit:?}");
        assert!(fit.rate < StabilityRules::default().growth_per_s, "{fit:?}");
        let v = judged(&out);
        assert_eq!(v.verdict, VerdictKind::SlowGrowth, "{v:?}");
        assert!(!v.stable);
        assert_eq!(serde_json::to_value(v.verdict).unwrap(), "slow_growth");
        // the same rate of decay is tracking (bounded), and constant swings too
        let v = judged(&run(
            |t| A * (-0.005 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::Tracking, "{v:?}");
        assert!(v.stable);
        // below the settle tolerance it is settled, growth or not
        let v = judged(&run(
            |t| 1e-4 * A * (0.005 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        ));
        assert_eq!(v.verdict, VerdictKind::Settled, "{v:?}");
    }

    #[test]
    fn swings_all_of_one_size_are_not_growth() {
        // A triangle wave whose peaks (every second, +-0.5 rad) are sampled exactly: every
        // swing is the same 1 rad, so the fitted rate and its standard error are exactly 0 and
        // the lower bound of the growth is 0. Growth "beyond doubt" needs it above 0: a
        // sustained oscillation of constant size is bounded tracking, not slow growth.
        let triangle = |t: f64| {
            let k = t.floor();
            let sign = if k as i64 % 2 == 0 { 1.0 } else { -1.0 };
            0.5 * sign * (1.0 - 2.0 * (t - k))
        };
        let out = run(triangle, |_| false, |_| false);
        let fit = oscillation_fits(&out).next().unwrap();
        assert_eq!((fit.rate, fit.std_err), (0.0, 0.0), "{fit:?}");
        let v = judged(&out);
        assert_eq!(v.verdict, VerdictKind::Tracking, "{v:?}");
        assert!(v.stable);
    }

    #[test]
    fn a_window_of_four_samples_is_judged() {
        // Eight steps of 10 ms: the judged window (from 35 ms) holds the last four, which
        // swing by 0.1 rad; one frame arrived in it.
        let steps = [0.0, 0.0, 0.0, 0.0, 0.1, -0.1, 0.1, -0.1]
            .into_iter()
            .enumerate()
            .map(|(i, e)| sample(i as f64 * 0.01, e, 0.0, false));
        let out = outcome(steps, frames_of(1..2, |_| false));
        let v = judged(&out);
        assert!(v.final_amplitude_deg > 1.0, "{v:?}");
        assert_ne!(v.verdict, VerdictKind::Settled, "{v:?}");
    }

    /// A settle tolerance, deg, that is exactly the run's final amplitude in radians (a few
    /// ulps around it in degrees are tried: the conversion rounds).
    fn tolerance_at_the_final_amplitude(out: &RunOutcome) -> f64 {
        let tr = &out.trace;
        let a = JudgedWindow::of(out).first.min(tr.t_s.len() - 2);
        let pan = gaze_errors(tr, a).next().unwrap();
        let (_, a2) = half_amplitudes(&tr.t_s[a..], &pan);
        let mut d = a2.to_degrees();
        for _ in 0..8 {
            d = d.next_down();
        }
        (0..16)
            .map(|_| {
                d = d.next_up();
                d
            })
            .find(|d| d.to_radians() == a2)
            .expect("a tolerance at the amplitude")
    }

    #[test]
    fn an_amplitude_equal_to_the_settle_tolerance_is_settled() {
        let at = |out: &RunOutcome| StabilityRules {
            settle_tol_rad: tolerance_at_the_final_amplitude(out).to_radians(),
            ..StabilityRules::default()
        };
        // growing swings, and sustained swings at a limit: settled when A2 = the tolerance
        let growing = run(
            |t| 1e-3 * (0.2 * t).exp() * (2.0 * t).sin(),
            |_| false,
            |_| false,
        );
        let at_limit = run(|t| A * (2.0 * t).sin(), |_| true, |_| false);
        for (out, above) in [
            (growing, VerdictKind::GrowingOscillation),
            (at_limit, VerdictKind::LimitCycle),
        ] {
            let rules = at(&out);
            assert_eq!(judge(&out, &rules).verdict, VerdictKind::Settled);
            let below = StabilityRules {
                settle_tol_rad: 0.99 * rules.settle_tol_rad,
                ..rules
            };
            assert_eq!(judge(&out, &below).verdict, above);
        }
    }

    #[test]
    fn a_peak_of_halves_rate_equal_to_the_band_is_neither_growth_nor_decay() {
        let band = |growth_per_s| StabilityRules {
            growth_per_s,
            ..StabilityRules::default()
        };
        // no swings, growing: the band at exactly the rate is not growth
        let mut out = run(|t| 1e-4 * (0.5 * t).exp(), |_| false, |_| false);
        out.frames.first_arrival_s = Some(2.0);
        let rate = judged(&out).growth_rate_per_s;
        // above the doubling rate over the 4.5 s half-window, so the band decides
        assert!(rate > 1.01 * std::f64::consts::LN_2 / 4.5, "{rate}");
        assert_ne!(
            judge(&out, &band(rate)).verdict,
            VerdictKind::GrowingOscillation
        );
        assert_eq!(
            judge(&out, &band(0.99 * rate)).verdict,
            VerdictKind::GrowingOscillation
        );
        // no swings, decaying at a limit: the band at exactly minus the rate is not decay
        let out = run(|t| 0.5 * (-0.2 * t).exp(), |_| true, |_| false);
        let rate = judged(&out).growth_rate_per_s;
        assert!(rate < -0.05, "{rate}");
        assert_eq!(judge(&out, &band(-rate)).verdict, VerdictKind::LimitCycle);
        assert_eq!(
            judge(&out, &band(-0.99 * rate)).verdict,
            VerdictKind::Tracking
        );
    }
}
