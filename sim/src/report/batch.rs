//! `report.html` of `avsim batch` (and `avsim merge`): the runs, the fractions with their
//! Wilson intervals, the metrics and drawn values with the mean's Student-t interval, the
//! histograms (mean and interval marked), the scenario and the commands.

use super::{commands_section, figure_blocks, Block, Cell, Invocation, Page, Section, Table};
use crate::batch::Manifest;
use crate::plot::Figure;
use crate::SimError;
use serde_json::Value as Json;
use std::path::{Path, PathBuf};

fn f(v: &Json, prec: usize) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.prec$}"),
        None => "-".into(),
    }
}

fn interval(v: &Json, prec: usize) -> String {
    match (v[0].as_f64(), v[1].as_f64()) {
        (Some(a), Some(b)) => format!("[{a:.prec$}, {b:.prec$}]"),
        _ => "-".into(),
    }
}

fn stats_table(caption: &str, stats: &Json) -> Table {
    let rows = stats
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(name, s)| {
                    vec![
                        Cell::text(name),
                        Cell::num(s["n"].as_u64().unwrap_or(0).to_string()),
                        Cell::num(f(&s["mean"], 4)),
                        Cell::num(interval(&s["mean_ci95"], 4)),
                        Cell::num(f(&s["std"], 4)),
                        Cell::num(f(&s["min"], 4)),
                        Cell::num(f(&s["p05"], 4)),
                        Cell::num(f(&s["p50"], 4)),
                        Cell::num(f(&s["p95"], 4)),
                        Cell::num(f(&s["max"], 4)),
                    ]
                })
                .collect()
        })
        .unwrap_or_default();
    Table {
        caption: Some(caption.into()),
        header: [
            "quantity",
            "n",
            "mean",
            "95 % CI of the mean",
            "std",
            "min",
            "p05",
            "p50",
            "p95",
            "max",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    }
}

/// The page of a batch directory from its manifest and `summary.json`; `resolved` is the
/// base scenario's resolved text (with the `--set` overrides, before the drawn values).
pub fn page(
    manifest: &Manifest,
    summary: &Json,
    resolved: Option<&str>,
    figure: Option<&Figure>,
    inv: &Invocation,
) -> Page {
    let runs = &summary["runs"];
    let sections = vec![
        summary_section(manifest, summary),
        plots_section(figure),
        scenario_section(manifest, resolved),
        Section {
            id: "files".into(),
            heading: "Files".into(),
            blocks: vec![Block::List(vec![
                "batch.json: the manifest".into(),
                "runs.jsonl: one line per run, in run order".into(),
                "summary.json: the figures above".into(),
                "histograms.png, histograms.svg: the plot above".into(),
            ])],
        },
        commands_section(inv, Vec::new()),
    ];
    Page {
        title: format!("avsim batch: {}", manifest.scenario_name),
        subtitle: format!(
            "{} runs, stable fraction {} {}",
            runs["valid"],
            f(&summary["fractions"]["stable"]["fraction"], 3),
            interval(&summary["fractions"]["stable"]["ci95"], 3)
        ),
        sections,
    }
}

/// The runs, the fractions and verdicts, the metrics and the drawn values.
fn summary_section(manifest: &Manifest, summary: &Json) -> Section {
    let runs = &summary["runs"];
    let mut blocks = vec![
        Block::Text(format!(
            "Runs {}..{} of {} (shard {}): {} finished, {} valid, {} invalid draws, {} failed; \
             seed {}.",
            manifest.first_run,
            manifest.end_run,
            manifest.runs,
            manifest.shard,
            runs["finished"],
            runs["valid"],
            runs["invalid"],
            runs["failed"],
            manifest.seed
        )),
        Block::Table(fractions_table(summary)),
        Block::Table(verdicts_table(summary)),
        Block::Table(stats_table(
            "Metrics of the valid runs (Student-t interval of the mean; quantiles by linear \
             interpolation)",
            &summary["metrics"],
        )),
    ];
    if summary["values"].as_object().is_some_and(|m| !m.is_empty()) {
        blocks.push(Block::Table(stats_table(
            "Drawn values ([monte_carlo])",
            &summary["values"],
        )));
    }
    Section {
        id: "summary".into(),
        heading: "Summary".into(),
        blocks,
    }
}

/// The fractions of the valid runs with their Wilson intervals.
fn fractions_table(summary: &Json) -> Table {
    Table {
        caption: Some("Fractions of the valid runs, Wilson 95 % interval".into()),
        header: ["event", "count", "of", "fraction", "95 % CI"]
            .map(String::from)
            .to_vec(),
        rows: summary["fractions"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| {
                        vec![
                            Cell::text(k),
                            Cell::num(v["count"].to_string()),
                            Cell::num(v["n"].to_string()),
                            Cell::num(f(&v["fraction"], 4)),
                            Cell::num(interval(&v["ci95"], 4)),
                        ]
                    })
                    .collect()
            })
            .unwrap_or_default(),
    }
}

/// The runs per verdict.
fn verdicts_table(summary: &Json) -> Table {
    Table {
        caption: Some("Verdicts".into()),
        header: vec!["verdict".into(), "runs".into()],
        rows: summary["verdicts"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| {
                        let good = matches!(k.as_str(), "settled" | "tracking");
                        vec![Cell::verdict(k, good), Cell::num(v.to_string())]
                    })
                    .collect()
            })
            .unwrap_or_default(),
    }
}

/// The histograms with their caption, or why there are none.
fn plots_section(figure: Option<&Figure>) -> Section {
    Section {
        id: "plots".into(),
        heading: "Plots".into(),
        blocks: match figure {
            Some(fig) => figure_blocks(&[(
                "Histograms of the key metrics and the drawn values; dashed: the mean, \
                 shaded: its Student-t 95 % confidence interval."
                    .to_string(),
                fig,
            )]),
            None => vec![Block::Text(
                "No histograms (plots not asked for, or no finished run).".into(),
            )],
        },
    }
}

/// The scenario, the shards merged and the resolved text.
fn scenario_section(manifest: &Manifest, resolved: Option<&str>) -> Section {
    let mut scen = vec![Block::Text(format!(
        "{} (hash {}) from {}{}.",
        manifest.scenario_name,
        manifest.scenario_hash,
        manifest.scenario_path.display(),
        if manifest.set.is_empty() {
            String::new()
        } else {
            format!(", with --set {}", manifest.set.join(" --set "))
        }
    ))];
    if !manifest.merged_from.is_empty() {
        scen.push(Block::Text(format!(
            "Merged from: {}.",
            manifest
                .merged_from
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    if let Some(text) = resolved {
        scen.push(Block::Details {
            summary: "resolved scenario (TOML), before the drawn values".into(),
            body: vec![Block::Code(text.to_string())],
        });
    }
    Section::new("scenario", "Scenario", scen)
}

/// Writes `dir/report.html` of a batch.
pub fn write(
    dir: &Path,
    manifest: &Manifest,
    summary: &Json,
    resolved: Option<&str>,
    figure: Option<&Figure>,
    inv: &Invocation,
) -> Result<PathBuf, SimError> {
    super::write(dir, &page(manifest, summary, resolved, figure, inv))
}
