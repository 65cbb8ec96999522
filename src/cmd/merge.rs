//! `avsim merge DIR... --out DIR`

use super::finish_output;
use crate::failure::Failure;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Batch directories (shards) of one batch.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Directory for the merged batch.
    #[arg(long, value_parser = super::out_dir_arg)]
    pub out: PathBuf,
    /// Do not draw histograms.png.
    #[arg(long)]
    pub no_plots: bool,
    /// Print summary.json on stdout instead of a short report.
    #[arg(long)]
    pub json: bool,
}

/// The report lines of a batch summary (shared with `avsim batch`).
pub fn summary_lines(s: &serde_json::Value) -> Vec<String> {
    let f = |name: &str| {
        let v = &s["fractions"][name];
        match (
            v["fraction"].as_f64(),
            v["ci95"][0].as_f64(),
            v["ci95"][1].as_f64(),
        ) {
            (Some(p), Some(lo), Some(hi)) => {
                format!("{:.3} [{lo:.3}, {hi:.3}] ({} of {})", p, v["count"], v["n"])
            }
            _ => "-".into(),
        }
    };
    let m = |name: &str| {
        let v = &s["metrics"][name];
        match (
            v["mean"].as_f64(),
            v["mean_ci95"][0].as_f64(),
            v["mean_ci95"][1].as_f64(),
        ) {
            (Some(mean), Some(lo), Some(hi)) => format!(
                "mean {mean:.4} [{lo:.4}, {hi:.4}], p95 {:.4}",
                v["p95"].as_f64().unwrap_or(f64::NAN)
            ),
            (Some(mean), _, _) => format!("mean {mean:.4}"),
            _ => "-".into(),
        }
    };
    vec![
        format!(
            "valid runs      {} (invalid draws {}, failed {})",
            s["runs"]["valid"], s["runs"]["invalid"], s["runs"]["failed"]
        ),
        format!("stable          {} (Wilson 95 %)", f("stable")),
        format!("lost target     {}", f("lost_target")),
        format!("rms error deg   {} (Student-t 95 %)", m("rms_error_deg")),
        format!("overshoot %     {}", m("overshoot_pct")),
    ]
}

pub fn main(args: Args) -> Result<(), Failure> {
    let r = sim::batch::merge::merge(&args.dirs, &args.out, !args.no_plots)?;
    // the scenario as the shards ran it, if its file is still there
    let resolved = sim::scenario::ScenarioSource::read(&r.manifest.scenario_path)
        .ok()
        .and_then(|src| {
            let set = r
                .manifest
                .set
                .iter()
                .map(|s| s.parse())
                .collect::<Result<Vec<sim::scenario::Override>, _>>()
                .ok()?;
            src.build(&set).ok()
        })
        .map(|s| sim::report::scenario_text(&s.resolved));
    sim::report::batch::write(
        &args.out,
        &r.manifest,
        &r.summary,
        resolved.as_deref(),
        r.figures.first(),
        &super::invocation(),
    )?;
    if args.json {
        return super::print_json(&r.summary);
    }
    let mut out = std::io::stdout().lock();
    let mut lines = vec![format!(
        "merged          {} shards of {} (hash {}): runs 0..{}",
        r.inputs, r.manifest.scenario_name, r.manifest.scenario_hash, r.manifest.runs
    )];
    lines.extend(summary_lines(&r.summary));
    lines.push(format!("wrote           {}", args.out.display()));
    finish_output(writeln!(out, "{}", lines.join("\n")))
}
