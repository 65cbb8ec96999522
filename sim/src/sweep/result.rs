//! A sweep's result: its scenarios, its points in a fixed order, its lines with their
//! margins and boundary, and the latency budget.

use super::critical::Critical;
use super::margins::DelayMargins;
use super::vary::{self, Vary};
use crate::evaluate::PointOutcome;
use crate::SimError;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use toml_edit::Value;

/// One scenario file of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioInfo {
    pub path: PathBuf,
    pub name: String,
    /// Hash of the file with the `--set` overrides (not the varied values).
    pub hash: String,
}

/// One point's result.
#[derive(Debug, Clone)]
pub struct PointResult {
    pub point: usize,
    pub scenario: usize,
    pub line: usize,
    /// Values of the varied keys, in `--vary` order.
    pub values: Vec<Value>,
    /// The run, or the error it stopped with (a run-time failure such as a numerical
    /// breakdown; bad input ends the whole sweep before anything runs).
    pub outcome: Result<PointOutcome, PointFailure>,
}

/// A point whose run failed at run time (a numerical breakdown, an exhausted trace): the
/// error kept whole (its kind, its source); files show its message.
#[derive(Debug, Clone)]
pub struct PointFailure(pub Arc<SimError>);

impl std::fmt::Display for PointFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// One line (see the module docs).
#[derive(Debug, Clone, Serialize)]
pub struct Line {
    pub line: usize,
    pub scenario: usize,
    /// The varied keys other than `latency.tau_s`, with this line's values.
    #[serde(serialize_with = "serialize_fixed")]
    pub fixed: Vec<(String, Value)>,
    /// Delay margins of the line's loop.
    pub margins: DelayMargins,
    pub critical: Option<Critical>,
}

fn serialize_fixed<S: serde::Serializer>(
    fixed: &[(String, Value)],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(fixed.len()))?;
    for (k, v) in fixed {
        m.serialize_entry(k, &vary::to_json(v))?;
    }
    m.end()
}

impl Line {
    /// A short label: the fixed values, or the scenario name when there are none.
    pub fn label(&self, scenarios: &[ScenarioInfo]) -> String {
        let fixed: Vec<String> = self
            .fixed
            .iter()
            .map(|(k, v)| format!("{k}={}", vary::display(v)))
            .collect();
        let name = &scenarios[self.scenario].name;
        match (fixed.is_empty(), scenarios.len() > 1) {
            (true, _) => name.clone(),
            (false, false) => fixed.join(", "),
            (false, true) => format!("{name}: {}", fixed.join(", ")),
        }
    }
}

/// The latency budget of one scenario file: the pipeline's latency against the limit.
#[derive(Debug, Clone, Serialize)]
pub struct Budget {
    pub scenario: usize,
    /// Where the latencies come from (`scenario` run as given, or the summary file).
    pub latency_from: String,
    pub latency_p50_s: Option<f64>,
    pub latency_p99_s: Option<f64>,
    /// The limit: the simulated boundary when searched, else the sampled-data margin, else
    /// the continuous one.
    pub limit_s: Option<f64>,
    pub limit_from: Option<&'static str>,
    /// Processing mode of the limit when it comes from the sampled-data analysis.
    pub limit_processing: Option<&'static str>,
    /// `limit - p50`, `limit - p99`, s: negative means over budget.
    pub margin_left_p50_s: Option<f64>,
    pub margin_left_p99_s: Option<f64>,
    /// `p99 < limit`.
    pub within_budget: Option<bool>,
}

/// Everything a sweep produced.
#[derive(Debug, Clone)]
pub struct SweepResult {
    pub scenarios: Vec<ScenarioInfo>,
    pub vary: Vec<Vary>,
    /// Index into `vary` of the plotted key, if any key is varied.
    pub x: Option<usize>,
    pub points: Vec<PointResult>,
    pub lines: Vec<Line>,
    pub budgets: Vec<Budget>,
}

impl SweepResult {
    /// `critical_latency_s` of the sweep when it has exactly one line.
    pub fn critical_latency_s(&self) -> Option<f64> {
        match self.lines.as_slice() {
            [line] => line.critical.as_ref().and_then(|c| c.critical_latency_s),
            _ => None,
        }
    }
}
