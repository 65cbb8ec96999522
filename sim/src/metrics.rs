//! Run metrics written to `summary.json`.

use crate::analysis::step::step_info;
use crate::engine::history::Sample;
use crate::engine::RunOutcome;
use crate::scenario::Scenario;
use crate::stability::{judge, Verdict};
use serde::Serialize;

/// Step-response figures in the sense of MATLAB `stepinfo` / python-control `step_info`,
/// relative to the initial value: overshoot `(peak - final) / (final - initial)`, settling
/// time = last time outside `threshold * |final - initial|` around the final value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    pub initial: f64,
    pub final_value: f64,
    /// `None` when the response never settles: its last sample is no final value to
    /// measure an overshoot against (a growing oscillation would read 0 %).
    pub overshoot_pct: Option<f64>,
    pub peak: f64,
    pub peak_time_s: f64,
    /// Counted from `t[0]`; `None` when the response never settles (is outside the band
    /// within the last [`SETTLED_TAIL`] of the record).
    pub settling_time_s: Option<f64>,
    pub rise_time_s: Option<f64>,
}

/// Fraction of the record at its end a response must stay inside the settling band for to
/// count as settled; one that does not has no settling time, overshoot or final-value
/// fraction (`null`): its last sample is no final value.
pub const SETTLED_TAIL: f64 = 0.1;

/// Step metrics of `y(t)` relative to its first sample and the time of its first sample,
/// by python-control's `step_info` semantics ([`crate::analysis::step::step_info`], 2 %
/// band given as `threshold`); the final value is the last sample. `None` for a response
/// that does not move or has non-finite samples.
pub fn step_metrics(t: &[f64], y: &[f64], threshold: f64) -> Option<StepMetrics> {
    let (&t0, &y0, &yf) = (t.first()?, y.first()?, y.last()?);
    if yf == y0 {
        return None;
    }
    let ts: Vec<f64> = t.iter().map(|v| v - t0).collect();
    let ys: Vec<f64> = y.iter().map(|v| v - y0).collect();
    let info = step_info(&ts, &ys, None, threshold, (0.1, 0.9)).ok()?;
    // settled: inside the band over the last SETTLED_TAIL of the record at least (the last
    // samples are always "inside" a band around the last sample)
    let span = ts.last().copied().unwrap_or(0.0);
    let settling_time = info
        .settling_time
        .filter(|&t| t <= (1.0 - SETTLED_TAIL) * span);
    Some(StepMetrics {
        initial: y0,
        final_value: yf,
        overshoot_pct: settling_time.map(|_| info.overshoot),
        peak: y0 + info.peak.copysign(yf - y0),
        peak_time_s: info.peak_time,
        settling_time_s: settling_time,
        rise_time_s: info.rise_time.is_finite().then_some(info.rise_time),
    })
}

/// Quantiles of a latency sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LatencyStats {
    pub mean_s: f64,
    pub p50_s: f64,
    pub p99_s: f64,
    pub max_s: f64,
}

impl LatencyStats {
    /// Quantiles of every value.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Some(Self {
            mean_s: v.iter().sum::<f64>() / v.len() as f64,
            p50_s: q(0.5),
            p99_s: q(0.99),
            max_s: v[v.len() - 1],
        })
    }

    /// Quantiles of a run's sample: exact while every value is kept, else the quantiles of
    /// the evenly thinned values with the exact mean and maximum.
    pub fn of_sample(sample: &Sample) -> Option<Self> {
        let stats = Self::of(&sample.kept)?;
        Some(if sample.is_exact() {
            stats
        } else {
            Self {
                mean_s: sample.sum / sample.count as f64,
                max_s: sample.max,
                ..stats
            }
        })
    }
}

/// Everything `summary.json` reports about a run (the scenario is added by the writer).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub rms_error_deg: f64,
    pub max_error_deg: f64,
    pub final_error_deg: f64,
    /// Step metrics of the axis that moved most (pan or tilt), counted from the first arrival.
    pub step_axis: &'static str,
    pub overshoot_pct: Option<f64>,
    pub settling_time_s: Option<f64>,
    pub final_value_fraction: Option<f64>,
    pub step: Option<StepMetrics>,
    pub frames: u64,
    pub frames_dropped: u64,
    pub frames_lost: u64,
    pub measurements_stale: u64,
    pub first_measurement_s: Option<f64>,
    pub latency: Option<LatencyStats>,
    pub processing: Option<LatencyStats>,
    pub stable: bool,
    pub stability: Verdict,
    pub diverged_at_s: Option<f64>,
    pub simulated_s: f64,
    /// Each camera's errors and verdict, for a head whose cameras move apart (the figures
    /// above are then the left camera's, except `stable`: both cameras'). Absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cameras: Option<CamerasSummary>,
    /// Stereo depth against the truth, for a head whose cameras move apart (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_error: Option<DepthErrorSummary>,
    /// A vergence head's depth from its vergence angle at each processed frame's capture
    /// against the truth, with the stereo depth's bound (absent for the other heads).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vergence_depth_error: Option<DepthErrorSummary>,
}

/// `summary.json` `cameras`.
#[derive(Debug, Clone, Serialize)]
pub struct CamerasSummary {
    pub left: CameraSummary,
    pub right: CameraSummary,
}

/// One camera's tracking: its gaze error (degrees, over every step) and its loop's verdict.
#[derive(Debug, Clone, Serialize)]
pub struct CameraSummary {
    pub rms_error_deg: f64,
    pub max_error_deg: f64,
    pub final_error_deg: f64,
    pub stable: bool,
    pub stability: Verdict,
}

/// `summary.json` `depth_error`: measured minus true depth (left camera, m) over the frames
/// that measured one, and the largest error over its frame's disparity-quantisation bound
/// `Z^2 * 0.5 px / (f B)` (at most 1: within the bound).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DepthErrorSummary {
    pub frames: u64,
    pub mean_m: Option<f64>,
    pub rms_m: Option<f64>,
    pub max_abs_m: Option<f64>,
    pub max_over_bound: Option<f64>,
}

impl DepthErrorSummary {
    fn of(d: &crate::engine::DepthErrors) -> Self {
        let n = d.frames as f64;
        let some = |v: f64| (d.frames > 0).then_some(v);
        Self {
            frames: d.frames,
            mean_m: some(d.sum_m / n),
            rms_m: some((d.sum_sq_m2 / n).sqrt()),
            max_abs_m: some(d.max_abs_m),
            max_over_bound: some(d.max_over_bound),
        }
    }
}

/// Each camera's summary, judged on its own trace with the run's frames.
fn cameras_summary(scenario: &Scenario, outcome: &RunOutcome) -> Option<CamerasSummary> {
    let [left, right] = outcome.cameras.as_ref()?;
    let camera = |c: &crate::engine::CameraOutcome| {
        let own = RunOutcome {
            trace: c.trace.clone(),
            frames: outcome.frames.clone(),
            errors: c.errors,
            diverged_at_s: outcome.diverged_at_s,
            cameras: None,
        };
        let stability = judge(&own, &scenario.stability);
        CameraSummary {
            rms_error_deg: c.errors.rms_deg(),
            max_error_deg: c.errors.max_deg,
            final_error_deg: c.errors.last_deg.unwrap_or(f64::NAN),
            stable: stability.stable,
            stability,
        }
    };
    Some(CamerasSummary {
        left: camera(left),
        right: camera(right),
    })
}

pub fn summarize(scenario: &Scenario, outcome: &RunOutcome) -> Summary {
    let tr = &outcome.trace;
    let errors = &outcome.errors;
    let start = outcome.frames.first_arrival_s.unwrap_or(0.0);
    let a = tr.t_s.partition_point(|t| *t < start);
    let moved =
        |y: &[f64]| (y.last().copied().unwrap_or(0.0) - y.first().copied().unwrap_or(0.0)).abs();
    let (step_axis, y, target) = if moved(&tr.tilt_rad) > moved(&tr.pan_rad) {
        ("tilt", &tr.tilt_rad, &tr.target_tilt_rad)
    } else {
        ("pan", &tr.pan_rad, &tr.target_pan_rad)
    };
    let step = step_metrics(&tr.t_s[a..], &y[a..], 0.02);
    // relative to a final value: none for a response that never settles
    let final_value_fraction = step.filter(|s| s.settling_time_s.is_some()).and_then(|s| {
        let r = target.last()? - y.first()?;
        (r != 0.0).then(|| (s.final_value - s.initial) / r)
    });
    let stability = judge(outcome, &scenario.stability);
    let cameras = cameras_summary(scenario, outcome);
    let both_stable = cameras
        .as_ref()
        .is_none_or(|c| c.left.stable && c.right.stable);
    Summary {
        rms_error_deg: errors.rms_deg(),
        max_error_deg: errors.max_deg,
        final_error_deg: errors.last_deg.unwrap_or(f64::NAN),
        step_axis,
        overshoot_pct: step.and_then(|s| s.overshoot_pct),
        settling_time_s: step.and_then(|s| s.settling_time_s),
        final_value_fraction,
        step,
        frames: outcome.frames.frames,
        frames_dropped: outcome.frames.dropped,
        frames_lost: outcome.frames.lost,
        measurements_stale: outcome.frames.stale,
        first_measurement_s: outcome.frames.first_arrival_s,
        latency: LatencyStats::of_sample(&outcome.frames.latencies_s),
        processing: LatencyStats::of_sample(&outcome.frames.processing_s),
        stable: stability.stable && both_stable,
        stability,
        diverged_at_s: outcome.diverged_at_s,
        simulated_s: tr.t_s.last().copied().unwrap_or(0.0),
        depth_error: cameras
            .is_some()
            .then(|| DepthErrorSummary::of(&outcome.frames.depth_errors)),
        vergence_depth_error: matches!(scenario.layout, crate::model::HeadLayout::Vergence { .. })
            .then(|| DepthErrorSummary::of(&outcome.frames.vergence_depth_errors)),
        cameras,
    }
}
