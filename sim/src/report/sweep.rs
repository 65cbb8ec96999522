//! `report.html` of `avsim sweep`: per line the analysis' delay margins and the simulated
//! boundary, the latency budget, the plot (metrics against the swept key, the limits marked,
//! unstable regions shaded), the points, the scenarios and the commands.

use super::{
    commands_section, figure_blocks, fmt_opt, Block, Cell, Invocation, Page, Section, Table,
};
use crate::plot::Figure;
use crate::sweep::critical::CriticalStatus;
use crate::sweep::{vary, SweepResult};
use crate::SimError;
use std::path::{Path, PathBuf};

/// Most rows of the points table (all points are in sweep.csv).
pub const MAX_POINT_ROWS: usize = 500;

/// The page; `resolved` is each scenario file's resolved text (with the `--set` overrides,
/// not the varied values), in the order of `result.scenarios`.
pub fn page(
    result: &SweepResult,
    resolved: &[String],
    figure: Option<&Figure>,
    inv: &Invocation,
) -> Page {
    let stable = stable_points(result);
    let sections = vec![
        summary_section(result),
        plots_section(figure),
        Section {
            id: "points".into(),
            heading: "Points".into(),
            blocks: vec![points_table(result)],
        },
        scenario_section(result, resolved),
        files_section(),
        commands_section(inv, Vec::new()),
    ];
    Page {
        title: format!(
            "avsim sweep: {}",
            result
                .scenarios
                .iter()
                .map(|s| s.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        subtitle: format!("{} points, {stable} stable", result.points.len()),
        sections,
    }
}

fn stable_points(result: &SweepResult) -> usize {
    result
        .points
        .iter()
        .filter(|p| p.outcome.as_ref().is_ok_and(|o| o.stable))
        .count()
}

fn seconds(v: Option<f64>) -> String {
    fmt_opt(v, 4, "s")
}

/// The counts, the delay limits per line, the latency budget and the margins' notes.
fn summary_section(result: &SweepResult) -> Section {
    let stable = stable_points(result);
    let errors = result.points.iter().filter(|p| p.outcome.is_err()).count();
    let mut summary = vec![
        Block::Text(format!(
            "{} points, {stable} stable{}; varied: {}.",
            result.points.len(),
            if errors > 0 {
                format!(", {errors} stopped with an error")
            } else {
                String::new()
            },
            if result.vary.is_empty() {
                "nothing".to_string()
            } else {
                result
                    .vary
                    .iter()
                    .map(|v| format!("{} ({} values)", v.key, v.values.len()))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        )),
        Block::Table(lines_table(result)),
    ];
    if !result.budgets.is_empty() {
        summary.push(Block::Table(budgets_table(result)));
    }
    let notes: Vec<String> = result
        .lines
        .iter()
        .filter_map(|l| {
            l.margins
                .note
                .as_ref()
                .map(|n| format!("{}: {n}", l.label(&result.scenarios)))
        })
        .collect();
    if !notes.is_empty() {
        summary.push(Block::List(notes));
    }
    Section {
        id: "summary".into(),
        heading: "Summary".into(),
        blocks: summary,
    }
}

/// Per line: the analysis' delay margins and the simulated boundary.
fn lines_table(result: &SweepResult) -> Table {
    let s = seconds;
    Table {
        caption: Some("Delay limits per line (points that differ only in latency)".into()),
        header: vec![
            "line".into(),
            "axis".into(),
            "continuous delay margin".into(),
            "sampled-data delay margin".into(),
            "simulated boundary".into(),
            "bracket".into(),
        ],
        rows: result
            .lines
            .iter()
            .map(|l| {
                let (boundary, bracket) = match &l.critical {
                    None => ("not searched".to_string(), String::new()),
                    Some(c) => (
                        match c.status {
                            CriticalStatus::Found => s(c.critical_latency_s),
                            CriticalStatus::UnstableAtZero => "unstable without latency".into(),
                            CriticalStatus::StableThroughout => {
                                format!("stable up to {} s", c.scanned_to_s)
                            }
                        },
                        c.bracket_s.map_or(String::new(), |[a, b]| {
                            format!("[{a}, {b}] s (tolerance {} s)", c.tolerance_s)
                        }),
                    ),
                };
                vec![
                    Cell::text(l.label(&result.scenarios)),
                    Cell::text(l.margins.axis),
                    Cell::num(s(l.margins.continuous_delay_margin_s)),
                    Cell::num(s(l.margins.sampled_delay_margin_s)),
                    Cell::num(boundary),
                    Cell::text(bracket),
                ]
            })
            .collect(),
    }
}

/// Per scenario file: the pipeline's latency against the limit.
fn budgets_table(result: &SweepResult) -> Table {
    let s = seconds;
    Table {
        caption: Some("Latency budget: the pipeline's latency against the limit".into()),
        header: vec![
            "scenario".into(),
            "latency from".into(),
            "p50".into(),
            "p99".into(),
            "limit".into(),
            "margin left at p99".into(),
            "within budget".into(),
        ],
        rows: result
            .budgets
            .iter()
            .map(|b| {
                vec![
                    Cell::text(&result.scenarios[b.scenario].name),
                    Cell::text(&b.latency_from),
                    Cell::num(s(b.latency_p50_s)),
                    Cell::num(s(b.latency_p99_s)),
                    Cell::num(format!(
                        "{} ({})",
                        s(b.limit_s),
                        b.limit_from.unwrap_or("none")
                    )),
                    Cell::num(s(b.margin_left_p99_s)),
                    match b.within_budget {
                        Some(w) => Cell::yes_no(w),
                        None => Cell::text("-"),
                    },
                ]
            })
            .collect(),
    }
}

/// The sweep's figure with its caption, or why there is none.
fn plots_section(figure: Option<&Figure>) -> Section {
    Section {
        id: "plots".into(),
        heading: "Plots".into(),
        blocks: match figure {
            Some(f) => figure_blocks(&[(
                "Metrics against the swept key, one curve per combination of the other keys. \
                 Dashed: the analysis' continuous and sampled-data delay margins, the \
                 simulated boundary and the pipeline's latency quantiles; shaded: points the \
                 simulation judged unstable (each point owns the interval halfway to its \
                 neighbours)."
                    .to_string(),
                f,
            )]),
            None => vec![Block::Text(
                "No plot: no key was varied, or the plotted key is not numeric.".into(),
            )],
        },
    }
}

/// Each scenario file as resolved, folded.
fn scenario_section(result: &SweepResult, resolved: &[String]) -> Section {
    let mut scen = Vec::new();
    for (i, info) in result.scenarios.iter().enumerate() {
        scen.push(Block::Details {
            summary: format!(
                "{} ({}, hash {}): resolved with the --set overrides, before the varied values",
                info.name,
                info.path.display(),
                info.hash
            ),
            body: vec![Block::Code(resolved.get(i).cloned().unwrap_or_default())],
        });
    }
    Section::new("scenario", "Scenario", scen)
}

fn files_section() -> Section {
    Section {
        id: "files".into(),
        heading: "Files".into(),
        blocks: vec![Block::List(vec![
            "sweep.csv: one row per point".into(),
            "sweep.json: everything, with the boundary, the margins and the budget".into(),
            "sweep.png, sweep.svg: the plot above".into(),
        ])],
    }
}

fn points_table(result: &SweepResult) -> Block {
    let mut header = vec!["point".to_string(), "scenario".into()];
    header.extend(result.vary.iter().map(|v| v.key.clone()));
    header.extend([
        "stable".into(),
        "verdict".into(),
        "RMS error [deg]".into(),
        "overshoot [%]".into(),
        "growth [1/s]".into(),
    ]);
    let rows = result
        .points
        .iter()
        .take(MAX_POINT_ROWS)
        .map(|p| {
            let mut row = vec![
                Cell::num(p.point.to_string()),
                Cell::text(&result.scenarios[p.scenario].name),
            ];
            row.extend(p.values.iter().map(|v| Cell::num(vary::display(v))));
            match &p.outcome {
                Ok(o) => row.extend([
                    Cell::yes_no(o.stable),
                    Cell::verdict(o.verdict_name(), o.stable),
                    Cell::num(format!("{:.4}", o.metrics.rms_error_deg)),
                    Cell::num(fmt_opt(o.metrics.overshoot_pct, 2, "")),
                    Cell::num(fmt_opt(o.metrics.oscillation_growth_per_s, 4, "")),
                ]),
                Err(e) => row.extend([
                    Cell::yes_no(false),
                    Cell::verdict(format!("error: {e}"), false),
                    Cell::text(""),
                    Cell::text(""),
                    Cell::text(""),
                ]),
            }
            row
        })
        .collect();
    let caption = if result.points.len() > MAX_POINT_ROWS {
        format!(
            "The first {MAX_POINT_ROWS} of {} points (all are in sweep.csv)",
            result.points.len()
        )
    } else {
        "Every point".to_string()
    };
    Block::Table(Table {
        caption: Some(caption),
        header,
        rows,
    })
}

/// Writes `dir/report.html` of a sweep.
pub fn write(
    dir: &Path,
    result: &SweepResult,
    resolved: &[String],
    figure: Option<&Figure>,
    inv: &Invocation,
) -> Result<PathBuf, SimError> {
    super::write(dir, &page(result, resolved, figure, inv))
}
