//! `avsim render SCENARIO --at T --out DIR`

use super::ScenarioArgs;
use crate::failure::Failure;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run the closed loop to this time, seconds, and render the frame there.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub at: f64,
    /// Output directory (created; files in it are replaced).
    #[arg(long, value_parser = super::out_dir_arg, default_value = "out/render")]
    pub out: PathBuf,
    /// Leave the ground truth off the images.
    #[arg(long)]
    pub no_marks: bool,
}

pub fn main(args: Args) -> Result<(), Failure> {
    let scenario = args.scenario.load()?;
    let snap = sim::snapshot::run_and_render(&scenario, args.at).map_err(|e| {
        anyhow::Error::from(e).context(format!("--at {}", sim::fmt::short(args.at)))
    })?;
    let written = snap.write(&args.out, !args.no_marks)?;
    let t = &snap.truth;
    let px = |p: Option<[f64; 2]>| p.map_or("-".to_string(), |[x, y]| format!("({x:.2}, {y:.2})"));
    let pose = snap.frame.pose;
    let mut lines = vec![
        format!("scenario        {}", scenario.name),
        format!(
            "t               {:.3} s (frame {})",
            snap.t_s, snap.frame_index
        ),
        format!(
            "head            pan {:.3} deg, tilt {:.3} deg, zoom {:.3}",
            pose.pan.to_degrees(),
            pose.tilt.to_degrees(),
            pose.zoom
        ),
    ];
    for (name, e) in [("left", &t.left), ("right", &t.right)] {
        lines.push(format!(
            "{name:<6}          centre {} centroid {} radius {} px{}{}",
            px(e.centre_px.map(|p| [p.x, p.y])),
            px(e.centroid_px.map(|p| [p.x, p.y])),
            e.radius_px.map_or("-".into(), |r| format!("{r:.2}")),
            if e.in_view { "" } else { ", out of view" },
            if e.occluded {
                format!(", {:.0} % occluded", 100.0 * e.occluded_fraction)
            } else {
                String::new()
            },
        ));
    }
    lines.push(format!(
        "disparity       {} px at depth {} m",
        t.disparity_px.map_or("-".into(), |d| format!("{d:.3}")),
        t.depth_m.map_or("-".into(), |z| format!("{z:.3}"))
    ));
    for p in &written {
        lines.push(format!("wrote           {}", p.display()));
    }
    let report = lines.join("\n") + "\n";
    super::finish_output(std::io::stdout().lock().write_all(report.as_bytes()))
}
