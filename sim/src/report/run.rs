//! `report.html` of `avsim run`: the summary figures, the angle and tracking-error plots, the
//! animation when there is one, the resolved scenario and the commands.

use super::{
    animation_block, commands_section, figure_blocks, fmt_opt, key_values,
    resolved_scenario_section, shell_quote, Block, Cell, Invocation, Page, Section,
};
use crate::metrics::Summary;
use crate::plot::Figure;
use crate::scenario::{LatencySource, Scenario};
use crate::SimError;
use std::path::{Path, PathBuf};

fn name_of<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Which camera frames the animation kept, from `animation` in the run's `summary.json`.
fn animation_frames_note(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    let a = json.get("animation")?;
    let n = |k: &str| a.get(k).and_then(serde_json::Value::as_u64);
    let (kept, total, every) = (n("frames_kept")?, n("frames_total")?, n("every_nth")?);
    let decimated = match (n("every_n_frames_asked"), n("max_frames")) {
        (Some(asked), Some(max)) if every > asked => {
            format!(", decimated to the budget of {max} frames (log.animation_max_frames)")
        }
        _ => String::new(),
    };
    Some(format!(
        "{kept} animation frames: camera frames 0, {every}, {}, ... of the run's {total}{decimated}.",
        2 * every
    ))
}

/// The page of a run in `dir`; `figures` are the plots the run drew (none when
/// `log.plots = false`).
pub fn page(
    dir: &Path,
    scenario: &Scenario,
    summary: &Summary,
    figures: &[Figure],
    inv: &Invocation,
) -> Page {
    let s = summary;
    let mut sections = vec![
        Section {
            id: "summary".into(),
            heading: "Summary".into(),
            blocks: vec![
                Block::Table(key_values(None, summary_rows(scenario, s))),
                Block::Text(
                    "Errors are the true angle between the gaze and the object over the whole \
                     run; the verdict is judged on the second half of the time after the first \
                     measurement arrived (README, Stability verdict)."
                        .into(),
                ),
            ],
        },
        plots_section(figures),
    ];
    if let Some(b) = animation_block(dir) {
        let mut blocks = vec![b];
        blocks.extend(animation_frames_note(dir).map(Block::Text));
        sections.push(Section {
            id: "animation".into(),
            heading: "Animation".into(),
            blocks,
        });
    }
    sections.push(resolved_scenario_section(scenario));
    sections.push(Section {
        id: "files".into(),
        heading: "Files".into(),
        blocks: vec![Block::List(files(dir, scenario, figures))],
    });
    sections.push(commands_section(inv, replay_command(dir, scenario, inv)));
    Page {
        title: format!("avsim run: {}", scenario.name),
        subtitle: format!(
            "{} s simulated, {} frames, {}",
            s.simulated_s,
            s.frames,
            if s.stable { "stable" } else { "not stable" }
        ),
        sections,
    }
}

/// The run's figures: verdict, errors, step metrics, frames, latency.
fn summary_rows(scenario: &Scenario, s: &Summary) -> Vec<(&'static str, Cell)> {
    let verdict = name_of(&s.stability.verdict);
    let mut rows = vec![
        ("scenario", Cell::text(&scenario.name)),
        ("camera model", Cell::text(name_of(&scenario.camera.model))),
        (
            "stable (verdict)",
            Cell::verdict(
                format!("{} ({verdict})", if s.stable { "yes" } else { "no" }),
                s.stable,
            ),
        ),
        (
            "envelope growth rate",
            Cell::num(format!("{:+.4} 1/s", s.stability.growth_rate_per_s)),
        ),
        (
            "RMS tracking error",
            Cell::num(format!("{:.4} deg", s.rms_error_deg)),
        ),
        (
            "max tracking error",
            Cell::num(format!("{:.4} deg", s.max_error_deg)),
        ),
        (
            "final tracking error",
            Cell::num(format!("{:.4} deg", s.final_error_deg)),
        ),
        (
            "overshoot",
            Cell::num(format!(
                "{} ({} axis)",
                fmt_opt(s.overshoot_pct, 2, "%"),
                s.step_axis
            )),
        ),
        (
            "settling time (2 %)",
            Cell::num(fmt_opt(s.settling_time_s, 3, "s")),
        ),
        ("frames", Cell::num(s.frames.to_string())),
        (
            "frames dropped (worker busy)",
            Cell::num(s.frames_dropped.to_string()),
        ),
        (
            "frames without the target",
            Cell::num(s.frames_lost.to_string()),
        ),
        (
            "first measurement arrives",
            Cell::num(fmt_opt(s.first_measurement_s, 3, "s")),
        ),
        (
            "simulated time",
            Cell::num(format!("{:.3} s", s.simulated_s)),
        ),
    ];
    if let Some(l) = &s.latency {
        rows.push((
            "latency p50 / p99 / max",
            Cell::num(format!(
                "{:.4} / {:.4} / {:.4} s",
                l.p50_s, l.p99_s, l.max_s
            )),
        ));
    }
    if let Some(l) = &s.processing {
        rows.push((
            "pipeline time p50 / p99",
            Cell::num(format!("{:.4} / {:.4} s", l.p50_s, l.p99_s)),
        ));
    }
    if let Some(t) = s.diverged_at_s {
        rows.push(("diverged at", Cell::verdict(format!("{t:.3} s"), false)));
    }
    rows.push(("scenario hash", Cell::text(&scenario.hash)));
    rows
}

/// The run's plots with their captions, or why there are none.
fn plots_section(figures: &[Figure]) -> Section {
    let captions: Vec<(String, &Figure)> = figures.iter().map(|f| (caption(f), f)).collect();
    Section {
        id: "plots".into(),
        heading: "Plots".into(),
        blocks: if figures.is_empty() {
            vec![Block::Text(
                "No plots: the scenario sets [log] plots = false.".into(),
            )]
        } else {
            figure_blocks(&captions)
        },
    }
}

/// With a measured latency: the command that replays this run from its `frames.csv`.
fn replay_command(dir: &Path, scenario: &Scenario, inv: &Invocation) -> Vec<(String, String)> {
    let mut extra = Vec::new();
    if matches!(scenario.latency.source, LatencySource::Measured) {
        if let Some(cmd) = inv.shell_in_dir() {
            let frames = dir.join("frames.csv");
            extra.push((
                "The latency was measured, so a rerun differs; this replays this run bit for \
                 bit from its frames.csv:"
                    .to_string(),
                format!(
                    "{cmd} --set latency.kind=trace --set {}",
                    shell_quote(&format!("latency.path={}", frames.display()))
                ),
            ));
        }
    }
    extra
}

fn caption(f: &Figure) -> String {
    if f.svg_path.ends_with("angles.svg") {
        "Head angles against the target's true bearings, pan and tilt.".into()
    } else if f.svg_path.ends_with("tracking_error.svg") {
        "Tracking error: the true angle between the gaze and the target.".into()
    } else {
        f.title.clone()
    }
}

fn files(dir: &Path, scenario: &Scenario, figures: &[Figure]) -> Vec<String> {
    let mut v = vec![
        "timeseries.csv: one row per logged physics step".to_string(),
        "frames.csv: one row per camera frame (the latency record a trace replays)".into(),
        "summary.json: the summary figures and the resolved scenario".into(),
    ];
    if dir.join("stages.csv").exists()
        && scenario.camera.model != crate::scenario::CameraModelKind::Ideal
    {
        v.push(
            "stages.csv: time of each pipeline stage per frame, and the frame's rendering time \
             (row render: not part of the pipeline time)"
                .into(),
        );
    }
    for f in figures {
        let name = |p: &Path| {
            p.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        };
        v.push(format!(
            "{}, {}: {}",
            name(&f.png),
            name(&f.svg_path),
            caption(f)
        ));
    }
    v
}

/// Writes `dir/report.html` of a run; `command` is what [`Invocation::into_args`] stored.
pub fn write(
    dir: &Path,
    scenario: &Scenario,
    summary: &Summary,
    figures: &[Figure],
    command: &[String],
) -> Result<PathBuf, SimError> {
    let inv = Invocation::from_stored(command);
    super::write(dir, &page(dir, scenario, summary, figures, &inv))
}
