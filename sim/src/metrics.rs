//! Run metrics written to `summary.json`.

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
    pub overshoot_pct: f64,
    pub peak: f64,
    pub peak_time_s: f64,
    /// Counted from `t[0]`; `None` when the response never settles.
    pub settling_time_s: Option<f64>,
    pub rise_time_s: Option<f64>,
}

/// Step metrics of `y(t)`; the final value is the last sample. `t` must be increasing.
pub fn step_metrics(t: &[f64], y: &[f64], threshold: f64) -> Option<StepMetrics> {
    let (&y0, &yf) = (y.first()?, y.last()?);
    let amp = yf - y0;
    if amp == 0.0 || !amp.is_finite() {
        return None;
    }
    let sign = amp.signum();
    let (peak_i, _) = y
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, v)| {
            let v = sign * (v - y0);
            if v > bv {
                (i, v)
            } else {
                (bi, bv)
            }
        });
    let overshoot_pct = (100.0 * (y[peak_i] - yf) / amp).max(0.0);
    let band = threshold * amp.abs();
    let settling_time_s = match y.iter().rposition(|v| (v - yf).abs() > band) {
        None => Some(0.0),
        Some(i) if i + 1 < t.len() => Some(t[i + 1] - t[0]),
        Some(_) => None,
    };
    let cross = |frac: f64| y.iter().position(|v| sign * (v - y0) >= frac * amp.abs());
    let rise_time_s = match (cross(0.1), cross(0.9)) {
        (Some(a), Some(b)) => Some(t[b] - t[a]),
        _ => None,
    };
    Some(StepMetrics {
        initial: y0,
        final_value: yf,
        overshoot_pct,
        peak: y[peak_i],
        peak_time_s: t[peak_i] - t[0],
        settling_time_s,
        rise_time_s,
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
}

pub fn summarize(scenario: &Scenario, outcome: &RunOutcome) -> Summary {
    let tr = &outcome.trace;
    let err_deg: Vec<f64> = tr.gaze_error_rad.iter().map(|e| e.to_degrees()).collect();
    let n = err_deg.len().max(1) as f64;
    let rms_error_deg = (err_deg.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    let max_error_deg = err_deg.iter().copied().fold(0.0, f64::max);
    let final_error_deg = err_deg.last().copied().unwrap_or(f64::NAN);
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
    let final_value_fraction = step.and_then(|s| {
        let r = target.last()? - y.first()?;
        (r != 0.0).then(|| (s.final_value - s.initial) / r)
    });
    let stability = judge(outcome, &scenario.stability);
    Summary {
        rms_error_deg,
        max_error_deg,
        final_error_deg,
        step_axis,
        overshoot_pct: step.map(|s| s.overshoot_pct),
        settling_time_s: step.and_then(|s| s.settling_time_s),
        final_value_fraction,
        step,
        frames: outcome.frames.frames,
        frames_dropped: outcome.frames.dropped,
        frames_lost: outcome.frames.lost,
        measurements_stale: outcome.frames.stale,
        first_measurement_s: outcome.frames.first_arrival_s,
        latency: LatencyStats::of(&outcome.frames.latencies_s),
        processing: LatencyStats::of(&outcome.frames.processing_s),
        stable: stability.stable,
        stability,
        diverged_at_s: outcome.diverged_at_s,
        simulated_s: tr.t_s.last().copied().unwrap_or(0.0),
    }
}
