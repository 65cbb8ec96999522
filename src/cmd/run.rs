//! `avsim run SCENARIO --out DIR`

use super::ScenarioArgs;
use crate::Failure;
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
    let mut writer = sim::output::RunWriter::create(&args.out)?;
    let outcome = sim::engine::run(&scenario, source.as_mut(), &mut writer)?;
    let summary = sim::metrics::summarize(&scenario, &outcome);
    writer.finish(&scenario, &outcome, &summary)?;
    if args.json {
        let v = sim::output::summary_json(&scenario, &summary);
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3}{unit}"));
    println!("scenario        {} ({})", scenario.name, source.name());
    println!(
        "stable          {} ({:?}, envelope growth {:+.4}/s)",
        summary.stable, summary.stability.verdict, summary.stability.growth_rate_per_s
    );
    println!("rms error       {:.4} deg", summary.rms_error_deg);
    println!("max error       {:.4} deg", summary.max_error_deg);
    println!("final error     {:.4} deg", summary.final_error_deg);
    println!(
        "overshoot       {} ({})",
        opt(summary.overshoot_pct, " %"),
        summary.step_axis
    );
    println!("settling (2 %)  {}", opt(summary.settling_time_s, " s"));
    println!(
        "frames          {} ({} dropped, {} lost target)",
        summary.frames, summary.frames_dropped, summary.frames_lost
    );
    if let Some(l) = &summary.latency {
        println!("latency         p50 {:.4} s, p99 {:.4} s", l.p50_s, l.p99_s);
    }
    println!("wrote           {}", args.out.display());
    Ok(())
}
