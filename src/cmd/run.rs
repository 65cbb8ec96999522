//! `avsim run SCENARIO --out DIR`

use super::ScenarioArgs;
use crate::failure::Failure;
use sim::engine::Loop;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory (created; replaced only when the run is complete, earlier results
    /// stay untouched if it fails).
    #[arg(long, value_parser = super::out_dir_arg, default_value = "out/run")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout instead of a short report.
    #[arg(long)]
    pub json: bool,
    /// Also write `animation.gif` (both eyes with overlays); the same as
    /// `--set log.animation=true`.
    #[arg(long)]
    pub animate: bool,
}

pub fn main(mut args: Args) -> Result<(), Failure> {
    if args.animate {
        args.scenario.set.push("log.animation=true".into());
    }
    let scenario = args.scenario.load()?;
    let source = sim::make_source(&scenario)?;
    let source_name = source.name().to_string();
    let writer =
        sim::output::RunWriter::create(&args.out, &scenario)?.with_command(super::invocation());
    let animation = if scenario.log.animation {
        let path = writer.staging_dir().join(sim::animation::FILE_NAME);
        match sim::animation::Animation::create(&path, &scenario) {
            Ok(a) => Some(a),
            Err(e) => return Err(super::abandoned(writer.abandon(), e)),
        }
    } else {
        None
    };
    let mut lp = Loop::with_observer(scenario.clone(), source, (writer, animation))?;
    let slow =
        scenario.log.animation || scenario.camera.model != sim::model::CameraModelKind::Ideal;
    let mut progress = super::Progress::for_run(lp.total_steps(), slow);
    let ran = loop {
        match lp.step() {
            Ok(true) => progress.at(lp.step_index()),
            Ok(false) => break Ok(()),
            Err(e) => break Err(e),
        }
    };
    progress.done();
    let (outcome, (writer, animation)) = lp.into_outcome();
    let ran = ran.and_then(|()| match animation {
        Some(a) => {
            let notes = a.notes();
            a.finish().map(|_| Some(notes))
        }
        None => Ok(None),
    });
    let animated = match ran {
        Ok(notes) => notes,
        Err(e) => return Err(super::abandoned(writer.abandon(), e)),
    };
    let summary = sim::metrics::summarize(&scenario, &outcome);
    writer
        .with_animation(animated)
        .finish(&scenario, &outcome, &summary)
        .map_err(|u| super::abandoned(u.kept, u.error))?;
    if args.json {
        let mut json = sim::output::summary_json(&scenario, &summary);
        sim::output::add_animation_notes(&mut json, animated.as_ref());
        super::print_json(&json)
    } else {
        let mut text = report(&scenario, &source_name, &summary, &args.out);
        if let Some(notes) = animated {
            text.push_str(&animation_line(&notes, &args.out));
        }
        super::print_report(&text)
    }
}

/// The report's line on the animation: its frames, and which camera frames they are.
fn animation_line(n: &sim::animation::Notes, out: &std::path::Path) -> String {
    let decimated = if n.every_nth > n.every_n_frames_asked {
        format!(", decimated to the budget of {} frames", n.max_frames)
    } else {
        String::new()
    };
    format!(
        "animation       {} frames in {} (camera frames 0, {}, {}, ... of {}{decimated})\n",
        n.frames_kept,
        out.join(sim::animation::FILE_NAME).display(),
        n.every_nth,
        2 * u64::from(n.every_nth),
        n.frames_total,
    )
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
