//! Parameter sweeps: one or more scenario files, a grid of `--vary` values over any scenario
//! key, every point run in parallel, results in a fixed order; optionally the stability
//! boundary in latency ([`critical`]), the analysis' delay margins ([`margins`]) and the
//! latency budget.
//!
//! Order: files in the order given, then the grid with the first `--vary` outermost. Points
//! run on a rayon pool and are collected by index, so the order and the numbers do not depend
//! on the thread count.
//!
//! *Lines*: points of the same file that differ only in `latency.tau_s` form a line: one
//! boundary search, one set of margins (the latency does not change the loop the analysis
//! sees). Without a varied latency every point is its own line. The plot draws the metrics
//! against the latency when it is varied, else against the first `--vary`, with one curve per
//! combination of the other keys; in that case a panel also shows the margins and the
//! boundary against that key.

pub mod critical;
pub mod error;
pub mod margins;
pub mod report;
pub mod result;
pub mod vary;

use crate::evaluate::{evaluate, PointOutcome};
use crate::param::{Param, ParamError};
use crate::scenario::{AxisName, LatencySource, Override, Scenario, ScenarioSource};
use critical::{Critical, CriticalSpec};
pub use error::SweepError;
use rayon::prelude::*;
pub use result::{Budget, Line, PointFailure, PointResult, ScenarioInfo, SweepResult};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml_edit::Value;
pub use vary::Vary;

/// The key the boundary search and the margin markers are about.
pub const LATENCY_KEY: &str = "latency.tau_s";

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// Scenario files, each parsed once.
    pub sources: Vec<ScenarioSource>,
    /// `--set` overrides applied to every point before the varied values.
    pub set: Vec<Override>,
    pub vary: Vec<Vary>,
    /// Search the stability boundary in `latency.tau_s`.
    pub critical: Option<CriticalSpec>,
    /// Axis whose loop the delay margins are computed for.
    pub axis: AxisName,
    /// Worker threads (`None`: rayon's default, one per core).
    pub threads: Option<usize>,
    /// Latency quantiles of the real pipeline: a `summary.json` written by `avsim run`.
    /// Without it, each file's scenario is run once as given and its latencies are used.
    pub budget_from: Option<PathBuf>,
}

/// Every combination of the varied values, first key outermost.
fn grid(vary: &[Vary]) -> Vec<Vec<Value>> {
    let mut out = vec![Vec::new()];
    for v in vary {
        let mut next = Vec::with_capacity(out.len() * v.values.len());
        for prefix in &out {
            for value in &v.values {
                let mut p = prefix.clone();
                p.push(value.clone());
                next.push(p);
            }
        }
        out = next;
    }
    out
}

fn describe(vary: &[Vary], values: &[Value]) -> String {
    if vary.is_empty() {
        return "no varied keys".into();
    }
    vary.iter()
        .zip(values)
        .map(|(v, x)| format!("{}={}", v.key, vary::display(x)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn overrides(set: &[Override], vary: &[Vary], values: &[Value]) -> Vec<Override> {
    let mut o = set.to_vec();
    o.extend(
        vary.iter()
            .zip(values)
            .map(|(v, x)| Override::new(&v.key, x.clone())),
    );
    o
}

/// Runs one scenario; run-time failures become the point's error, bad input ends the sweep.
fn run_one(scenario: &Scenario) -> Result<Result<PointOutcome, PointFailure>, SweepError> {
    match evaluate(scenario) {
        Ok(o) => Ok(Ok(o)),
        Err(e) if e.is_input_error() => Err(e.into()),
        Err(e) => Ok(Err(PointFailure(Arc::new(e)))),
    }
}

/// The boundary test of a point; a run that failed (numerically) counts as unstable.
fn unstable_point(
    o: &Result<PointOutcome, PointFailure>,
    spec: &CriticalSpec,
    s: &Scenario,
) -> bool {
    match o {
        Ok(o) => critical::unstable(o, spec.growth_threshold_per_s, s.stability.settle_tol_rad),
        Err(_) => true,
    }
}

/// A sweep checked and built, ready to run: every point's scenario and every line's base
/// scenario are built (so bad input fails before any run), the pool is made and the budget
/// file read. Nothing has been run or written yet.
pub struct SweepPlan<'a> {
    spec: &'a SweepSpec,
    pool: rayon::ThreadPool,
    /// Index into `spec.vary` of `latency.tau_s`, if it is varied.
    latency: Option<usize>,
    /// Index into `spec.vary` of the plotted key.
    x: Option<usize>,
    scenarios: Vec<ScenarioInfo>,
    /// Each file's scenario with the `--set` overrides only (for its budget).
    bases: Vec<Scenario>,
    points: Vec<PlannedPoint>,
    lines: Vec<PlannedLine>,
    budget_file: Option<(Option<f64>, Option<f64>)>,
}

/// One point of the grid, built.
struct PlannedPoint {
    point: usize,
    scenario: usize,
    line: usize,
    values: Vec<Value>,
    built: Scenario,
}

/// One line: its file, the values of its fixed keys, and its base scenario with the
/// overrides that made it (the boundary search builds its probes from them).
struct PlannedLine {
    scenario: usize,
    others: Vec<Value>,
    overrides: Vec<Override>,
    base: Scenario,
}

impl<'a> SweepPlan<'a> {
    /// Checks the request and builds every scenario of the sweep, running and writing
    /// nothing.
    pub fn new(spec: &'a SweepSpec) -> Result<Self, SweepError> {
        check_spec(spec)?;
        let pool = crate::workers::pool(spec.threads)?;
        let latency = spec.vary.iter().position(|v| v.key == LATENCY_KEY);
        let x = latency.or((!spec.vary.is_empty()).then_some(0));

        // Validate everything before running anything: base scenarios, then every point.
        let mut scenarios = Vec::new();
        let mut bases = Vec::new();
        for source in &spec.sources {
            let base = source.build(&spec.set)?;
            scenarios.push(ScenarioInfo {
                path: source.path().to_path_buf(),
                name: base.name.clone(),
                hash: base.hash.clone(),
            });
            bases.push(base);
        }
        let (line_values, points) = plan_points(spec, latency)?;
        vary::check_steps(points.iter().map(|p| p.built.steps()))?;
        let lines = plan_lines(spec, latency, line_values)?;
        let budget_file = spec
            .budget_from
            .as_deref()
            .map(read_budget_file)
            .transpose()?;
        Ok(SweepPlan {
            spec,
            pool,
            latency,
            x,
            scenarios,
            bases,
            points,
            lines,
            budget_file,
        })
    }

    /// Runs the points, then each line's margins and boundary search, then the budgets.
    pub fn run(self) -> Result<SweepResult, SweepError> {
        let points = self.run_points()?;
        let line_results: Vec<Result<Line, SweepError>> = self.pool.install(|| {
            (0..self.lines.len())
                .into_par_iter()
                .map(|li| self.run_line(li, &points))
                .collect()
        });
        let lines = line_results.into_iter().collect::<Result<Vec<_>, _>>()?;
        let budgets = self.pool.install(|| {
            self.bases
                .par_iter()
                .enumerate()
                .map(|(si, base)| budget(si, base, &lines, self.budget_file.as_ref(), self.spec))
                .collect::<Result<Vec<_>, _>>()
        })?;
        Ok(SweepResult {
            scenarios: self.scenarios,
            vary: self.spec.vary.clone(),
            x: self.x,
            points,
            lines,
            budgets,
        })
    }

    /// Runs every point on the pool, collected in point order.
    fn run_points(&self) -> Result<Vec<PointResult>, SweepError> {
        let outcomes: Vec<Result<Result<PointOutcome, PointFailure>, SweepError>> = self
            .pool
            .install(|| self.points.par_iter().map(|p| run_one(&p.built)).collect());
        let mut points = Vec::with_capacity(self.points.len());
        for (p, outcome) in self.points.iter().zip(outcomes) {
            points.push(PointResult {
                point: p.point,
                scenario: p.scenario,
                line: p.line,
                values: p.values.clone(),
                outcome: outcome?,
            });
        }
        Ok(points)
    }

    /// One line's margins and, when asked, its boundary search (the line's own points are
    /// the scan when the latency is varied).
    fn run_line(&self, li: usize, points: &[PointResult]) -> Result<Line, SweepError> {
        let spec = self.spec;
        let line = &self.lines[li];
        let margins = margins::delay_margins(&line.base, spec.axis);
        let critical = match &spec.critical {
            None => None,
            Some(c) => Some(search_line(
                &spec.sources[line.scenario],
                &line.overrides,
                &line.base,
                c,
                self.latency.map(|xi| {
                    points
                        .iter()
                        .zip(&self.points)
                        .filter(|(p, _)| p.line == li)
                        .filter_map(|(p, planned)| {
                            vary::as_f64(&p.values[xi])
                                .map(|tau| (tau, unstable_point(&p.outcome, c, &planned.built)))
                        })
                        .collect()
                }),
            )?),
        };
        Ok(Line {
            line: li,
            scenario: line.scenario,
            fixed: other_keys(spec, self.latency)
                .iter()
                .zip(&line.others)
                .map(|(v, x)| (v.key.clone(), x.clone()))
                .collect(),
            margins,
            critical,
        })
    }
}

/// Runs a sweep: checks and builds it all first ([`SweepPlan::new`]), then runs it.
pub fn run(spec: &SweepSpec) -> Result<SweepResult, SweepError> {
    SweepPlan::new(spec)?.run()
}

/// The request's own checks, before any scenario is built: files given, the grid's size,
/// no key varied twice, and the boundary search's numbers.
fn check_spec(spec: &SweepSpec) -> Result<(), SweepError> {
    if spec.sources.is_empty() {
        return Err(SweepError::NoScenario);
    }
    vary::check_grid(&spec.vary, spec.sources.len())?;
    for (i, v) in spec.vary.iter().enumerate() {
        if spec.vary[..i].iter().any(|w| w.key == v.key) {
            return Err(ParamError::new(
                Param::Vary,
                format!("{}: given twice; give all its values at once", v.key),
            )
            .into());
        }
    }
    if let Some(c) = &spec.critical {
        check_critical(c)?;
    }
    Ok(crate::workers::check_threads(spec.threads)?)
}

/// The boundary search's tolerance, upper end and growth threshold.
fn check_critical(c: &CriticalSpec) -> Result<(), SweepError> {
    if let Some(t) = c.tol_s {
        if !(t > 0.0 && t.is_finite()) {
            return Err(ParamError::new(
                Param::CriticalTolerance,
                format!("must be a positive number of seconds, got {t}"),
            )
            .into());
        }
    }
    if !(c.max_s > 0.0 && c.max_s <= critical::MAX_CRITICAL_LATENCY_S) {
        return Err(ParamError::new(
            Param::CriticalMax,
            format!(
                "must be a positive number of seconds up to {:e}, got {:e}",
                critical::MAX_CRITICAL_LATENCY_S,
                c.max_s
            ),
        )
        .into());
    }
    if !c.growth_threshold_per_s.is_finite() {
        return Err(ParamError::new(Param::GrowthThreshold, "must be finite").into());
    }
    Ok(())
}

/// Builds every point (files in order, then the grid), grouping them into lines; returns the
/// lines as (scenario, values but the latency) and the points.
#[allow(clippy::type_complexity)]
fn plan_points(
    spec: &SweepSpec,
    latency: Option<usize>,
) -> Result<(Vec<(usize, Vec<Value>)>, Vec<PlannedPoint>), SweepError> {
    let combos = grid(&spec.vary);
    let mut lines: Vec<(usize, Vec<Value>)> = Vec::new(); // (scenario, values but the latency)
    let mut planned = Vec::new();
    for (si, source) in spec.sources.iter().enumerate() {
        for values in &combos {
            let others: Vec<Value> = values
                .iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != latency)
                .map(|(_, v)| v.clone())
                .collect();
            let line = match lines
                .iter()
                .position(|(s, o)| *s == si && same_values(o, &others))
            {
                Some(l) => l,
                None => {
                    lines.push((si, others));
                    lines.len() - 1
                }
            };
            let point = planned.len();
            let built = source
                .build(&overrides(&spec.set, &spec.vary, values))
                .map_err(|error| SweepError::Point {
                    point,
                    values: describe(&spec.vary, values),
                    error,
                })?;
            planned.push(PlannedPoint {
                point,
                scenario: si,
                line,
                values: values.clone(),
                built,
            });
        }
    }
    Ok((lines, planned))
}

/// The varied keys other than the latency: the keys that tell lines apart.
fn other_keys(spec: &SweepSpec, latency: Option<usize>) -> Vec<&Vary> {
    spec.vary
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != latency)
        .map(|(_, v)| v)
        .collect()
}

/// Builds each line's base scenario (its fixed keys over the `--set` overrides), for the
/// margins and the boundary search, which needs a fixed latency.
fn plan_lines(
    spec: &SweepSpec,
    latency: Option<usize>,
    lines: Vec<(usize, Vec<Value>)>,
) -> Result<Vec<PlannedLine>, SweepError> {
    let other_keys = other_keys(spec, latency);
    let mut planned = Vec::new();
    for (si, others) in lines {
        let mut o = spec.set.clone();
        o.extend(
            other_keys
                .iter()
                .zip(&others)
                .map(|(v, x)| Override::new(&v.key, x.clone())),
        );
        let base = spec.sources[si].build(&o)?;
        if spec.critical.is_some() && !matches!(base.latency.source, LatencySource::Fixed { .. }) {
            return Err(ParamError::new(
                Param::Critical,
                format!(
                    "searches the boundary in fixed latency (latency.tau_s), but {} has another \
                     latency.kind; use a scenario with latency.kind = \"fixed\"",
                    spec.sources[si].path().display()
                ),
            )
            .into());
        }
        planned.push(PlannedLine {
            scenario: si,
            others,
            overrides: o,
            base,
        });
    }
    Ok(planned)
}

fn same_values(a: &[Value], b: &[Value]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| vary::display(x) == vary::display(y))
}

/// The boundary search of one line: the scan is the line's own sweep points when the sweep
/// varies the latency, else `0..=max_s` in 24 steps.
fn search_line(
    source: &ScenarioSource,
    base_overrides: &[Override],
    base: &Scenario,
    spec: &CriticalSpec,
    known: Option<Vec<(f64, bool)>>,
) -> Result<Critical, SweepError> {
    let probe = |tau: f64| -> Result<bool, SweepError> {
        let mut o = base_overrides.to_vec();
        o.push(Override::new(LATENCY_KEY, Value::from(tau)));
        let s = source.build(&o)?;
        Ok(unstable_point(&run_one(&s)?, spec, &s))
    };
    let known_was_given = known.is_some();
    let mut scan = match known {
        Some(k) => k,
        None => {
            let taus: Vec<f64> = (0..=24)
                .map(|i| (spec.max_s * i as f64 / 24.0 * 1e12).round() / 1e12)
                .collect();
            taus.par_iter()
                .map(|t| probe(*t).map(|u| (*t, u)))
                .collect::<Result<Vec<_>, _>>()?
        }
    };
    scan.sort_by(|a, b| a.0.total_cmp(&b.0));
    scan.dedup_by(|a, b| a.0 == b.0);
    let extra_scan = if known_was_given { 0 } else { scan.len() };
    let mut c = critical::search(&scan, base.dt_s, spec, probe)?;
    c.extra_runs += extra_scan;
    Ok(c)
}

/// Latency quantiles from an `avsim run` summary.json (`latency.p50_s`, `latency.p99_s`).
fn read_budget_file(path: &Path) -> Result<(Option<f64>, Option<f64>), SweepError> {
    let bad = |message: String| SweepError::Budget {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let lat = v.get("latency").filter(|l| l.is_object()).ok_or_else(|| {
        bad("has no `latency` object with p50_s and p99_s (write it with `avsim run`)".into())
    })?;
    let q = |k: &str| lat.get(k).and_then(serde_json::Value::as_f64);
    match (q("p50_s"), q("p99_s")) {
        (Some(a), Some(b)) => Ok((Some(a), Some(b))),
        _ => Err(bad("`latency` lacks p50_s or p99_s".into())),
    }
}

fn budget(
    si: usize,
    base: &Scenario,
    lines: &[Line],
    file: Option<&(Option<f64>, Option<f64>)>,
    spec: &SweepSpec,
) -> Result<Budget, SweepError> {
    let (latency_from, p50, p99) = match (file, &spec.budget_from) {
        (Some((a, b)), Some(path)) => (path.display().to_string(), *a, *b),
        _ => {
            let o = run_one(base)?;
            let (a, b) = o
                .as_ref()
                .map(|o| (o.metrics.latency_p50_s, o.metrics.latency_p99_s))
                .unwrap_or((None, None));
            ("scenario".to_string(), a, b)
        }
    };
    // The limit of the scenario as given: its first line's boundary when that line is the
    // file with nothing else varied, else the analysis of the file as given.
    let line = lines
        .iter()
        .find(|l| l.scenario == si)
        .filter(|l| l.fixed.is_empty());
    let critical = line
        .and_then(|l| l.critical.as_ref())
        .and_then(|c| c.critical_latency_s);
    let margins = match line {
        Some(l) => l.margins.clone(),
        None => margins::delay_margins(base, spec.axis),
    };
    let (limit_s, limit_from) = match (
        critical,
        margins.sampled_delay_margin_s,
        margins.continuous_delay_margin_s,
    ) {
        (Some(c), _, _) => (Some(c), Some("critical_latency_s")),
        (None, Some(s), _) => (Some(s), Some("sampled_delay_margin_s")),
        (None, None, Some(c)) => (Some(c), Some("continuous_delay_margin_s")),
        _ => (None, None),
    };
    let limit_processing =
        (limit_from == Some("sampled_delay_margin_s")).then_some(margins.processing);
    let left = |p: Option<f64>| limit_s.zip(p).map(|(l, p)| l - p);
    Ok(Budget {
        scenario: si,
        latency_from,
        latency_p50_s: p50,
        latency_p99_s: p99,
        limit_s,
        limit_from,
        limit_processing,
        margin_left_p50_s: left(p50),
        margin_left_p99_s: left(p99),
        within_budget: limit_s.zip(p99).map(|(l, p)| p < l),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_order_is_first_key_outermost() {
        let a: Vary = "a=1,2".parse().unwrap();
        let b: Vary = "b=x,y,z".parse().unwrap();
        let g = grid(&[a, b]);
        let shown: Vec<String> = g
            .iter()
            .map(|p| p.iter().map(vary::display).collect::<Vec<_>>().join(""))
            .collect();
        assert_eq!(shown, ["1x", "1y", "1z", "2x", "2y", "2z"]);
        let empty = grid(&[]);
        assert_eq!(empty.len(), 1);
        assert!(empty[0].is_empty());
    }
}
