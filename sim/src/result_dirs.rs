//! The output directories of `analyze --out`, `sweep` and `batch`, written the same way by
//! every front end: the CLI (`src/cmd/`) and the Python package (`python/`) call these, so the
//! two write the same files.

use crate::analyze::study::AnalysisReport;
use crate::batch::BatchReport;
use crate::report::Invocation;
use crate::scenario::{Override, Scenario, ScenarioSource};
use crate::sweep::{SweepError, SweepResult};
use crate::SimError;
use std::path::{Path, PathBuf};

/// `analyze --out DIR`: Bode and step plots with their CSV data, the zoom x kp table, and
/// `report.html`. Returns the files written, `report.html` last.
pub fn write_analysis_dir(
    dir: &Path,
    report: &AnalysisReport,
    scenario: &Scenario,
    inv: &Invocation,
) -> Result<Vec<PathBuf>, SimError> {
    let (mut files, figures) = crate::analyze::files::write_outputs(report, dir)?;
    files.push(crate::report::analyze::write(
        dir, report, scenario, &figures, inv,
    )?);
    Ok(files)
}

/// A sweep's directory: `sweep.csv`, `sweep.json`, `sweep.png` (and SVG) and `report.html`
/// with each scenario as resolved with `set`.
pub fn write_sweep_dir(
    dir: &Path,
    sources: &[ScenarioSource],
    set: &[Override],
    result: &SweepResult,
    inv: &Invocation,
) -> Result<(), SweepError> {
    let figure = crate::sweep::report::write(dir, result)?;
    let resolved: Vec<String> = sources
        .iter()
        .map(|s| match s.build(set) {
            Ok(sc) => crate::report::scenario_text(&sc.resolved),
            Err(e) => format!("(not resolved: {e})"),
        })
        .collect();
    crate::report::sweep::write(dir, result, &resolved, figure.as_ref(), inv)?;
    Ok(())
}

/// A finished batch's `report.html` (the batch itself wrote `runs.jsonl`, `summary.json` and
/// the histograms).
pub fn write_batch_report(
    dir: &Path,
    source: &ScenarioSource,
    set: &[Override],
    report: &BatchReport,
    inv: &Invocation,
) -> Result<PathBuf, SimError> {
    let resolved = source
        .build(set)
        .ok()
        .map(|s| crate::report::scenario_text(&s.resolved));
    crate::report::batch::write(
        dir,
        &report.manifest,
        &report.summary,
        resolved.as_deref(),
        report.figures.first(),
        inv,
    )
}
