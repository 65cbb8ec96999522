//! Files of a sweep: `sweep.csv` (one row per point), `sweep.json` (everything, including
//! the boundary, the margins and the latency budget) and `sweep.png`.
//!
//! `sweep.csv` columns (a contract: add at the end, never rename): `point,scenario`, one
//! column per `--vary` key named by the key, then `stable,verdict`, then the metrics of
//! [`crate::evaluate::METRIC_NAMES`], then `error`, then for a head whose cameras move apart
//! those of [`crate::evaluate::PAIR_METRIC_NAMES`]. Missing values are empty cells; numbers are
//! Rust's shortest round-trip form.

use super::error::SweepError;
use super::result::{Line, PointResult, SweepResult};
use super::{vary, LATENCY_KEY};
use crate::atomic;
use crate::evaluate::{METRIC_NAMES, PAIR_METRIC_NAMES};
use crate::plot::{self, family, Band, Figure, Marker, Panel, Quantity, Series};
use plotters::style::RGBColor;
use serde_json::{json, Value as Json};
use std::fmt::Write as _;
use std::path::Path;

impl From<atomic::WriteError> for SweepError {
    fn from(e: atomic::WriteError) -> Self {
        SweepError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

/// A CSV cell: quoted when it holds a comma, a quote or a line break.
fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The CSV text.
pub fn csv(result: &SweepResult) -> String {
    let mut out = String::from("point,scenario");
    for v in &result.vary {
        out.push(',');
        out.push_str(&cell(&v.key));
    }
    out.push_str(",stable,verdict");
    for m in METRIC_NAMES {
        out.push(',');
        out.push_str(m);
    }
    out.push_str(",error");
    // A head whose cameras move apart: its depth and per-camera figures after `error`.
    let pair = result.points.iter().any(|p| {
        p.outcome
            .as_ref()
            .is_ok_and(|o| o.metrics.pair_values().iter().any(Option::is_some))
    });
    if pair {
        for m in PAIR_METRIC_NAMES {
            out.push(',');
            out.push_str(m);
        }
    }
    out.push('\n');
    for p in &result.points {
        let _ = write!(
            out,
            "{},{}",
            p.point,
            cell(&result.scenarios[p.scenario].name)
        );
        for v in &p.values {
            out.push(',');
            out.push_str(&cell(&vary::display(v)));
        }
        match &p.outcome {
            Ok(o) => {
                let _ = write!(out, ",{},{}", o.stable, o.verdict_name());
                let numbers = |out: &mut String, values: &[Option<f64>]| {
                    for v in values {
                        out.push(',');
                        if let Some(v) = v.filter(|v| !v.is_nan()) {
                            let _ = write!(out, "{v}");
                        }
                    }
                };
                numbers(&mut out, &o.metrics.values());
                out.push(',');
                if pair {
                    numbers(&mut out, &o.metrics.pair_values());
                }
                out.push('\n');
            }
            Err(e) => {
                out.push_str(",false,error");
                out.push_str(&",".repeat(METRIC_NAMES.len()));
                let _ = write!(out, ",{}", cell(&e.to_string()));
                if pair {
                    out.push_str(&",".repeat(PAIR_METRIC_NAMES.len()));
                }
                out.push('\n');
            }
        }
    }
    out
}

/// The JSON document (`sweep.json`, and stdout with `--json`).
pub fn json(result: &SweepResult) -> Json {
    let points: Vec<Json> = result
        .points
        .iter()
        .map(|p| {
            let values: serde_json::Map<String, Json> = result
                .vary
                .iter()
                .zip(&p.values)
                .map(|(v, x)| (v.key.clone(), vary::to_json(x)))
                .collect();
            let mut o = json!({
                "point": p.point,
                "scenario": result.scenarios[p.scenario].name,
                "line": p.line,
                "values": values,
            });
            match &p.outcome {
                Ok(r) => {
                    o["stable"] = r.stable.into();
                    o["verdict"] = r.verdict_name().into();
                    o["metrics"] = serde_json::to_value(&r.metrics).unwrap_or_default();
                }
                Err(e) => {
                    o["stable"] = false.into();
                    o["verdict"] = "error".into();
                    o["error"] = e.to_string().into();
                }
            }
            o
        })
        .collect();
    let lines: Vec<Json> = result
        .lines
        .iter()
        .map(|l| {
            let mut v = serde_json::to_value(l).unwrap_or_default();
            v["label"] = l.label(&result.scenarios).into();
            v
        })
        .collect();
    let vary: Vec<Json> = result
        .vary
        .iter()
        .map(|v| json!({"key": v.key, "values": v.values.iter().map(vary::to_json).collect::<Vec<_>>()}))
        .collect();
    let mut doc = json!({
        "scenarios": result.scenarios,
        "vary": vary,
        "x": result.x.map(|i| result.vary[i].key.clone()),
        "points": points,
        "lines": lines,
        "latency_budget": result.budgets,
    });
    // The single-line case, flat: what scripts (and the acceptance test) read.
    if let [line] = result.lines.as_slice() {
        let m = &line.margins;
        doc["margins"] = serde_json::to_value(m).unwrap_or_default();
        doc["continuous_delay_margin_s"] = m.continuous_delay_margin_s.into();
        doc["sampled_delay_margin_s"] = m.sampled_delay_margin_s.into();
        doc["jitter_limit_s"] = m.jitter_limit_s.into();
        if let Some(c) = &line.critical {
            doc["critical"] = serde_json::to_value(c).unwrap_or_default();
            doc["critical_latency_s"] = c.critical_latency_s.into();
        }
    }
    doc
}

/// Writes `sweep.csv`, `sweep.json` and (when the plotted key is numeric) `sweep.png` and
/// `sweep.svg` into `dir`, each replaced whole (written to a temporary name, then renamed);
/// returns the figure if one was drawn.
pub fn write(dir: &Path, result: &SweepResult) -> Result<Option<Figure>, SweepError> {
    atomic::create_dir_all(dir)?;
    atomic::write(&dir.join("sweep.csv"), csv(result))?;
    atomic::write_json(&dir.join("sweep.json"), &json(result))?;
    plot(&dir.join("sweep.png"), result)
}

/// One figure of a line (a margin or the boundary).
type LineFigure<'a> = &'a dyn Fn(&Line) -> Option<f64>;

/// Metrics against the plotted key (the latency, else the first `--vary`), one curve per
/// combination of the other varied keys. Against the latency, the margins, the boundary and
/// the latency budget are vertical markers; against another key, a fourth panel shows the
/// margins and the boundary as curves over that key. Where the simulation judged the loop
/// unstable, the panels are shaded.
pub fn plot(path: &Path, result: &SweepResult) -> Result<Option<Figure>, SweepError> {
    let Some(xi) = result.x else {
        return Ok(None);
    };
    let xv = &result.vary[xi];
    if !xv.numeric() {
        return Ok(None);
    }
    let is_latency = xv.key == LATENCY_KEY;
    let curves = Curves::of(result, xi);
    let marker_labels = if is_latency {
        latency_markers(result)
    } else {
        Vec::new()
    };
    let x_label = if is_latency {
        "latency tau [s]".to_string()
    } else {
        plot::key_axis_label(&xv.key)
    };
    // Shading where the simulation judged the loop unstable (at every curve's point, or at
    // some curves' points when there are several).
    let verdicts: Vec<(f64, bool)> = result
        .points
        .iter()
        .filter_map(|p| Some((x_of(p, xi)?, p.outcome.as_ref().is_ok_and(|o| o.stable))))
        .collect();
    let spans = unstable_spans(&verdicts);
    let frame = Frame {
        x_label: &x_label,
        markers: &marker_labels,
        spans: &spans,
    };
    let title_budget = title_budget(result, is_latency);
    let mut panels = metric_panels(result, &curves, &frame, &title_budget);
    // Against another key: the delay limits as curves over it.
    if !is_latency {
        panels.extend(limits_panel(result, &curves, &frame));
    }
    Ok(Some(plot::draw(path, &panels, 1100, 380)?))
}

/// The curves of the figure: points of one file with the same values of every key but x.
struct Curves {
    /// Index into `vary` of the plotted key.
    xi: usize,
    /// Each point's curve.
    curve_of: Vec<usize>,
    /// Each curve's legend: its other keys' values, or its file's name.
    labels: Vec<String>,
}

impl Curves {
    /// Groups the points into curves, in the order they first appear.
    fn of(result: &SweepResult, xi: usize) -> Curves {
        let mut curves: Vec<(usize, Vec<String>)> = Vec::new();
        let mut curve_of = Vec::with_capacity(result.points.len());
        for p in &result.points {
            let others: Vec<String> = p
                .values
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != xi)
                .map(|(_, v)| vary::display(v))
                .collect();
            let c = match curves
                .iter()
                .position(|(s, o)| *s == p.scenario && *o == others)
            {
                Some(c) => c,
                None => {
                    curves.push((p.scenario, others));
                    curves.len() - 1
                }
            };
            curve_of.push(c);
        }
        let labels = curve_labels(result, xi, &curves);
        Curves {
            xi,
            curve_of,
            labels,
        }
    }

    /// One series per curve of `metric` against x, sorted by x.
    fn series(
        &self,
        result: &SweepResult,
        metric: &dyn Fn(&PointResult) -> Option<f64>,
    ) -> Vec<Series<'_>> {
        (0..self.labels.len())
            .map(|c| {
                let mut points: Vec<(f64, f64)> = result
                    .points
                    .iter()
                    .zip(&self.curve_of)
                    .filter(|(_, pc)| **pc == c)
                    .filter_map(|(p, _)| Some((x_of(p, self.xi)?, metric(p)?)))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series {
                    label: &self.labels[c],
                    points,
                    color: family(c),
                }
            })
            .collect()
    }
}

/// The legend of each curve: the other keys' values, with the file's name when there are
/// several files (or alone when nothing else is varied).
fn curve_labels(result: &SweepResult, xi: usize, curves: &[(usize, Vec<String>)]) -> Vec<String> {
    let other_keys: Vec<&str> = result
        .vary
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != xi)
        .map(|(_, v)| v.key.as_str())
        .collect();
    curves
        .iter()
        .map(|(si, others)| {
            let fixed: Vec<String> = other_keys
                .iter()
                .zip(others)
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            let name = &result.scenarios[*si].name;
            match (fixed.is_empty(), result.scenarios.len() > 1) {
                (true, _) => name.clone(),
                (false, false) => fixed.join(", "),
                (false, true) => format!("{name}: {}", fixed.join(", ")),
            }
        })
        .collect()
}

/// The plotted key's value of a point, when it is a number.
fn x_of(p: &PointResult, xi: usize) -> Option<f64> {
    vary::as_f64(&p.values[xi])
}

/// A run metric of a point, `None` when the run failed.
fn metric(
    f: fn(&crate::evaluate::RunMetrics) -> Option<f64>,
) -> impl Fn(&PointResult) -> Option<f64> {
    move |p: &PointResult| p.outcome.as_ref().ok().and_then(|o| f(&o.metrics))
}

/// What every panel of the figure shares: the x label, the vertical markers and the
/// unstable shading.
struct Frame<'a> {
    x_label: &'a str,
    markers: &'a [(String, f64, RGBColor)],
    spans: &'a [(f64, f64, bool)],
}

impl<'a> Frame<'a> {
    fn markers(&self) -> Vec<Marker<'a>> {
        self.markers
            .iter()
            .map(|(label, x, c)| Marker {
                label,
                x: *x,
                color: *c,
            })
            .collect()
    }

    fn bands(&self) -> Vec<Band<'a>> {
        self.spans
            .iter()
            .map(|(x0, x1, all)| Band {
                label: if *all { UNSTABLE_ALL } else { UNSTABLE_SOME },
                x0: *x0,
                x1: *x1,
                color: Quantity::Unstable.color(),
                opacity: if *all { 0.18 } else { 0.08 },
            })
            .collect()
    }
}

/// The vertical markers against the latency: each line's margins, jitter limit and boundary
/// (for at most three lines, or the figure becomes unreadable), then the first file's
/// pipeline latency quantiles.
fn latency_markers(result: &SweepResult) -> Vec<(String, f64, RGBColor)> {
    let mut marker_labels: Vec<(String, f64, RGBColor)> = Vec::new();
    let line_labels: Vec<String> = result
        .lines
        .iter()
        .map(|l| l.label(&result.scenarios))
        .collect();
    for (li, l) in result.lines.iter().enumerate().take(3) {
        let who = if result.lines.len() > 1 {
            format!("{}: ", line_labels[li])
        } else {
            String::new()
        };
        if let Some(c) = l.margins.continuous_delay_margin_s {
            marker_labels.push((
                format!("{who}continuous margin {c:.3} s"),
                c,
                Quantity::ContinuousMargin.color(),
            ));
        }
        if let Some(s) = l.margins.sampled_delay_margin_s {
            marker_labels.push((
                format!("{who}sampled margin ({}) {s:.3} s", l.margins.processing),
                s,
                Quantity::SampledMargin.color(),
            ));
        }
        if let Some(j) = l.margins.jitter_limit_s {
            marker_labels.push((
                format!("{who}jitter limit (lognormal 1-99 %) {j:.3} s"),
                j,
                Quantity::JitterBound.color(),
            ));
        }
        if let Some(c) = l.critical.as_ref().and_then(|c| c.critical_latency_s) {
            marker_labels.push((
                format!("{who}simulated boundary {c:.3} s"),
                c,
                Quantity::SimulatedBoundary.color(),
            ));
        }
    }
    if let Some(b) = result.budgets.first() {
        if let Some(p) = b.latency_p50_s {
            marker_labels.push((
                format!("pipeline latency p50 {p:.3} s"),
                p,
                Quantity::LatencyP50.color(),
            ));
        }
        if let Some(p) = b.latency_p99_s {
            marker_labels.push((
                format!("pipeline latency p99 {p:.3} s"),
                p,
                Quantity::LatencyP99.color(),
            ));
        }
    }
    marker_labels
}

/// The first panel's title, with the budget left against the latency.
fn title_budget(result: &SweepResult, is_latency: bool) -> String {
    match result.budgets.first() {
        Some(b) if is_latency && b.margin_left_p99_s.is_some() => format!(
            "RMS tracking error (latency budget: p99 leaves {:.3} s to the limit)",
            b.margin_left_p99_s.unwrap_or_default()
        ),
        _ => "RMS tracking error".to_string(),
    }
}

/// The metric panels: RMS error, overshoot and the oscillation's growth (dropped when a
/// loop that settles leaves no swings to fit).
fn metric_panels<'a>(
    result: &SweepResult,
    curves: &'a Curves,
    frame: &Frame<'a>,
    title: &'a str,
) -> Vec<Panel<'a>> {
    let mut panels = vec![
        Panel {
            title,
            x_label: frame.x_label,
            y_label: "rms error [deg]",
            log_x: false,
            series: curves.series(result, &metric(|m| Some(m.rms_error_deg))),
            markers: frame.markers(),
            bands: frame.bands(),
        },
        Panel {
            title: "Overshoot of the step",
            x_label: frame.x_label,
            y_label: "overshoot [%]",
            log_x: false,
            series: curves.series(result, &metric(|m| m.overshoot_pct)),
            markers: frame.markers(),
            bands: frame.bands(),
        },
        Panel {
            title: "Envelope growth rate of the oscillation (> 0: unstable)",
            x_label: frame.x_label,
            y_label: "growth [1/s]",
            log_x: false,
            series: curves.series(result, &metric(|m| m.oscillation_growth_per_s)),
            markers: frame.markers(),
            bands: frame.bands(),
        },
    ];
    // A loop that settles leaves no swings to fit: drop the growth panel when it is empty.
    if panels[2].series.iter().all(|s| s.points.is_empty()) {
        panels.pop();
    }
    panels
}

/// Against another key than the latency: the delay limits as curves over it (for the first
/// curve's file and other keys, so the panel stays readable); `None` when no limit is known.
fn limits_panel<'a>(result: &SweepResult, curves: &Curves, frame: &Frame<'a>) -> Option<Panel<'a>> {
    let limit_labels = [
        "continuous delay margin",
        "sampled-data delay margin",
        "simulated boundary",
    ];
    let line_of = |p: &PointResult| &result.lines[p.line];
    let pick: [LineFigure; 3] = [
        &|l| l.margins.continuous_delay_margin_s,
        &|l| l.margins.sampled_delay_margin_s,
        &|l| l.critical.as_ref().and_then(|c| c.critical_latency_s),
    ];
    let mut limit_series = Vec::new();
    for (k, f) in pick.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = result
            .points
            .iter()
            .zip(&curves.curve_of)
            .filter(|(_, c)| **c == 0)
            .filter_map(|(p, _)| Some((x_of(p, curves.xi)?, f(line_of(p))?)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            limit_series.push(Series {
                label: limit_labels[k],
                points: pts,
                color: [
                    Quantity::ContinuousMargin,
                    Quantity::SampledMargin,
                    Quantity::SimulatedBoundary,
                ][k]
                    .color(),
            });
        }
    }
    (!limit_series.is_empty()).then(|| Panel {
        title: "Delay limits (analysis and simulation)",
        x_label: frame.x_label,
        y_label: "latency [s]",
        log_x: false,
        series: limit_series,
        markers: vec![],
        bands: frame.bands(),
    })
}

/// Legend of the shading where every curve is unstable.
const UNSTABLE_ALL: &str = "unstable (simulated verdict)";
/// Legend of the shading where some curves are unstable.
const UNSTABLE_SOME: &str = "unstable for some curves";

/// The x-intervals to shade from `(x, stable)` per point (several points may share an x):
/// each x value owns the interval between the midpoints to its neighbours (the outermost
/// ones end at the outermost x); consecutive intervals of the same kind are merged. The flag
/// says whether every point at those x values is unstable (else only some are).
pub fn unstable_spans(points: &[(f64, bool)]) -> Vec<(f64, f64, bool)> {
    let mut pts: Vec<(f64, bool)> = points.iter().copied().filter(|p| p.0.is_finite()).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // per distinct x: (x, unstable count, count)
    let mut xs: Vec<(f64, usize, usize)> = Vec::new();
    for (x, stable) in pts {
        match xs.last_mut() {
            Some(last) if last.0 == x => {
                last.1 += usize::from(!stable);
                last.2 += 1;
            }
            _ => xs.push((x, usize::from(!stable), 1)),
        }
    }
    let mut spans: Vec<(f64, f64, bool)> = Vec::new();
    for i in 0..xs.len() {
        let (x, unstable, n) = xs[i];
        if unstable == 0 {
            continue;
        }
        let all = unstable == n;
        let lo = if i == 0 { x } else { 0.5 * (xs[i - 1].0 + x) };
        let hi = if i + 1 == xs.len() {
            x
        } else {
            0.5 * (x + xs[i + 1].0)
        };
        match spans.last_mut() {
            Some(last) if last.2 == all && last.1 == lo => last.1 = hi,
            _ => spans.push((lo, hi, all)),
        }
    }
    spans.retain(|s| s.1 > s.0);
    spans
}

#[cfg(test)]
mod tests {
    use super::unstable_spans;

    #[test]
    fn unstable_spans_reach_halfway_to_the_stable_neighbours() {
        let pts = [
            (0.0, true),
            (0.1, true),
            (0.2, false),
            (0.3, false),
            (0.4, false),
        ];
        assert_eq!(unstable_spans(&pts), vec![(0.15000000000000002, 0.4, true)]);
        // two curves: one turns unstable earlier
        let two = [
            (0.0, true),
            (0.0, true),
            (1.0, true),
            (1.0, false),
            (2.0, false),
            (2.0, false),
        ];
        assert_eq!(
            unstable_spans(&two),
            vec![(0.5, 1.5, false), (1.5, 2.0, true)]
        );
        assert!(unstable_spans(&[(0.0, true), (1.0, true)]).is_empty());
        // an unstable island in the middle
        assert_eq!(
            unstable_spans(&[(0.0, true), (1.0, false), (2.0, true)]),
            vec![(0.5, 1.5, true)]
        );
    }
}
