//! One simulated point of a sweep or one run of a Monte Carlo batch: build the measurement
//! source, run the loop with no recorder, and keep only flat metrics and the verdict.
//!
//! Sweeps and batches write thousands of these, so the record is flat (one CSV row, one JSON
//! line) and holds nothing that depends on the wall clock: the same scenario gives the same
//! record bit for bit on any thread, which is what makes batch results independent of the
//! thread count and of sharding.

use crate::engine::{self, RunOutcome};
use crate::metrics::{summarize, Summary};
use crate::scenario::Scenario;
use crate::stability::{oscillation_growth_rate, VerdictKind};
use crate::SimError;
use serde::{Deserialize, Serialize};

/// The metrics of one run, flattened. `None` (JSON `null`, an empty CSV cell) where a
/// metric does not exist for the run (no step response, no measurement, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    pub rms_error_deg: f64,
    pub max_error_deg: f64,
    pub final_error_deg: Option<f64>,
    pub overshoot_pct: Option<f64>,
    pub settling_time_s: Option<f64>,
    pub frames: u64,
    pub frames_dropped: u64,
    pub frames_lost: u64,
    pub latency_p50_s: Option<f64>,
    pub latency_p99_s: Option<f64>,
    pub first_measurement_s: Option<f64>,
    pub diverged_at_s: Option<f64>,
    /// The verdict's envelope growth rate (peak of halves), 1/s.
    pub growth_rate_per_s: f64,
    /// Growth rate of the oscillation's swings (the boundary search's estimate), 1/s.
    pub oscillation_growth_per_s: Option<f64>,
    pub final_amplitude_deg: f64,
    pub saturated_fraction: f64,
    pub lost_fraction: f64,
    /// Stereo depth minus the truth (`summary.json` `depth_error`), for a head whose cameras
    /// move apart; absent otherwise (not in [`METRIC_NAMES`]: see [`PAIR_METRIC_NAMES`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_error_mean_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_error_rms_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_error_max_abs_m: Option<f64>,
    /// Each camera's gaze error (`summary.json` `cameras`), for a head whose cameras move
    /// apart; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_rms_error_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_rms_error_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_max_error_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_max_error_deg: Option<f64>,
}

/// The metrics of a head whose cameras move apart, in [`RunMetrics::pair_values`] order: in
/// `runs.jsonl`, a batch's statistics (and the depth RMS's histogram) and a sweep's files when
/// some run has them (`sweep.csv` then ends with these columns).
pub const PAIR_METRIC_NAMES: [&str; 7] = [
    "depth_error_mean_m",
    "depth_error_rms_m",
    "depth_error_max_abs_m",
    "left_rms_error_deg",
    "right_rms_error_deg",
    "left_max_error_deg",
    "right_max_error_deg",
];

/// Names of the metrics in [`RunMetrics`] order (CSV columns and batch statistics).
pub const METRIC_NAMES: [&str; 17] = [
    "rms_error_deg",
    "max_error_deg",
    "final_error_deg",
    "overshoot_pct",
    "settling_time_s",
    "frames",
    "frames_dropped",
    "frames_lost",
    "latency_p50_s",
    "latency_p99_s",
    "first_measurement_s",
    "diverged_at_s",
    "growth_rate_per_s",
    "oscillation_growth_per_s",
    "final_amplitude_deg",
    "saturated_fraction",
    "lost_fraction",
];

impl RunMetrics {
    /// The metrics of a finished run.
    pub fn new(summary: &Summary, outcome: &RunOutcome) -> Self {
        let finite = |v: f64| v.is_finite().then_some(v);
        Self {
            rms_error_deg: summary.rms_error_deg,
            max_error_deg: summary.max_error_deg,
            final_error_deg: finite(summary.final_error_deg),
            overshoot_pct: summary.overshoot_pct,
            settling_time_s: summary.settling_time_s,
            frames: summary.frames,
            frames_dropped: summary.frames_dropped,
            frames_lost: summary.frames_lost,
            latency_p50_s: summary.latency.map(|l| l.p50_s),
            latency_p99_s: summary.latency.map(|l| l.p99_s),
            first_measurement_s: summary.first_measurement_s,
            diverged_at_s: summary.diverged_at_s,
            growth_rate_per_s: summary.stability.growth_rate_per_s,
            oscillation_growth_per_s: oscillation_growth_rate(outcome),
            final_amplitude_deg: summary.stability.final_amplitude_deg,
            saturated_fraction: summary.stability.saturated_fraction,
            lost_fraction: summary.stability.lost_fraction,
            depth_error_mean_m: summary.depth_error.and_then(|d| d.mean_m),
            depth_error_rms_m: summary.depth_error.and_then(|d| d.rms_m),
            depth_error_max_abs_m: summary.depth_error.and_then(|d| d.max_abs_m),
            left_rms_error_deg: summary.cameras.as_ref().map(|c| c.left.rms_error_deg),
            right_rms_error_deg: summary.cameras.as_ref().map(|c| c.right.rms_error_deg),
            left_max_error_deg: summary.cameras.as_ref().map(|c| c.left.max_error_deg),
            right_max_error_deg: summary.cameras.as_ref().map(|c| c.right.max_error_deg),
        }
    }

    /// The metrics of a head whose cameras move apart, in [`PAIR_METRIC_NAMES`] order.
    pub fn pair_values(&self) -> [Option<f64>; 7] {
        [
            self.depth_error_mean_m,
            self.depth_error_rms_m,
            self.depth_error_max_abs_m,
            self.left_rms_error_deg,
            self.right_rms_error_deg,
            self.left_max_error_deg,
            self.right_max_error_deg,
        ]
    }

    /// The metrics as numbers in [`METRIC_NAMES`] order (`None` where absent).
    pub fn values(&self) -> [Option<f64>; 17] {
        [
            Some(self.rms_error_deg),
            Some(self.max_error_deg),
            self.final_error_deg,
            self.overshoot_pct,
            self.settling_time_s,
            Some(self.frames as f64),
            Some(self.frames_dropped as f64),
            Some(self.frames_lost as f64),
            self.latency_p50_s,
            self.latency_p99_s,
            self.first_measurement_s,
            self.diverged_at_s,
            Some(self.growth_rate_per_s),
            self.oscillation_growth_per_s,
            Some(self.final_amplitude_deg),
            Some(self.saturated_fraction),
            Some(self.lost_fraction),
        ]
    }
}

/// What one point hands back.
#[derive(Debug, Clone, PartialEq)]
pub struct PointOutcome {
    pub metrics: RunMetrics,
    pub stable: bool,
    pub verdict: VerdictKind,
}

impl PointOutcome {
    /// The verdict as written in files (`"settled"`, `"growing_oscillation"`, ...).
    pub fn verdict_name(&self) -> &'static str {
        verdict_name(self.verdict)
    }
}

/// The snake_case name of a verdict, as serde writes it.
pub fn verdict_name(v: VerdictKind) -> &'static str {
    match v {
        VerdictKind::Settled => "settled",
        VerdictKind::Tracking => "tracking",
        VerdictKind::GrowingOscillation => "growing_oscillation",
        VerdictKind::LimitCycle => "limit_cycle",
        VerdictKind::LostTarget => "lost_target",
        VerdictKind::Diverged => "diverged",
        VerdictKind::SlowGrowth => "slow_growth",
    }
}

/// Runs a scenario to its end and summarizes it.
pub fn evaluate(scenario: &Scenario) -> Result<PointOutcome, SimError> {
    let (outcome, ()) = engine::run(scenario, crate::make_source(scenario)?, ())?;
    let summary = summarize(scenario, &outcome);
    Ok(PointOutcome {
        metrics: RunMetrics::new(&summary, &outcome),
        stable: summary.stable,
        verdict: summary.stability.verdict,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdict_names_match_serde() {
        for v in [
            VerdictKind::Settled,
            VerdictKind::Tracking,
            VerdictKind::GrowingOscillation,
            VerdictKind::LimitCycle,
            VerdictKind::LostTarget,
            VerdictKind::Diverged,
            VerdictKind::SlowGrowth,
        ] {
            assert_eq!(
                serde_json::to_value(v).unwrap(),
                serde_json::Value::from(verdict_name(v))
            );
        }
    }

    #[test]
    fn metric_names_match_the_serialized_fields() {
        let m = RunMetrics {
            rms_error_deg: 1.0,
            max_error_deg: 2.0,
            final_error_deg: None,
            overshoot_pct: None,
            settling_time_s: None,
            frames: 3,
            frames_dropped: 0,
            frames_lost: 0,
            latency_p50_s: None,
            latency_p99_s: None,
            first_measurement_s: None,
            diverged_at_s: None,
            growth_rate_per_s: 0.0,
            oscillation_growth_per_s: None,
            final_amplitude_deg: 0.0,
            saturated_fraction: 0.0,
            lost_fraction: 0.0,
            depth_error_mean_m: None,
            depth_error_rms_m: None,
            depth_error_max_abs_m: None,
            left_rms_error_deg: None,
            right_rms_error_deg: None,
            left_max_error_deg: None,
            right_max_error_deg: None,
        };
        let v = serde_json::to_value(&m).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        let mut names = METRIC_NAMES.to_vec();
        names.sort_unstable();
        let mut keys = keys;
        keys.sort_unstable();
        assert_eq!(keys, names);
    }
}
