//! `avsim run SCENARIO --out DIR`

use super::ScenarioArgs;
use crate::Failure;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory (created; files in it are replaced).
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout instead of a short report.
    #[arg(long)]
    pub json: bool,
}

pub fn main(args: Args) -> Result<(), Failure> {
    let scenario = args.scenario.load()?;
    let mut source = sim::make_source(&scenario)?;
    let mut writer = sim::output::RunWriter::create(&args.out)?.with_command(super::invocation());
    let outcome = sim::engine::run(&scenario, source.as_mut(), &mut writer)?;
    let summary = sim::metrics::summarize(&scenario, &outcome);
    writer.finish(&scenario, &outcome, &summary)?;
    let report = if args.json {
        serde_json::to_string_pretty(&sim::output::summary_json(&scenario, &summary))? + "\n"
    } else {
        report(&scenario, source.name(), &summary, &args.out)
    };
    super::finish_output(std::io::stdout().lock().write_all(report.as_bytes()))
}

/// The short human-readable report of a run.
fn report(
    scenario: &sim::scenario::Scenario,
    source: &str,
    summary: &sim::metrics::Summary,
    out: &std::path::Path,
) -> String {
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3}{unit}"));
    let mut lines = vec![
        format!("scenario        {} ({source})", scenario.name),
        format!(
            "stable          {} ({:?}, envelope growth {:+.4}/s)",
            summary.stable, summary.stability.verdict, summary.stability.growth_rate_per_s
        ),
        format!("rms error       {:.4} deg", summary.rms_error_deg),
        format!("max error       {:.4} deg", summary.max_error_deg),
        format!("final error     {:.4} deg", summary.final_error_deg),
        format!(
            "overshoot       {} ({})",
            opt(summary.overshoot_pct, " %"),
            summary.step_axis
        ),
        format!("settling (2 %)  {}", opt(summary.settling_time_s, " s")),
        format!(
            "frames          {} ({} dropped, {} lost target)",
            summary.frames, summary.frames_dropped, summary.frames_lost
        ),
    ];
    if let Some(l) = &summary.latency {
        lines.push(format!(
            "latency         p50 {:.4} s, p99 {:.4} s",
            l.p50_s, l.p99_s
        ));
    }
    lines.push(format!("wrote           {}", out.display()));
    lines.join("\n") + "\n"
}
