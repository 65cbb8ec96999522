//! Renders one stereo pair of a scene and writes `left.png`, `right.png` to a folder, to look at.
//!
//! `cargo run --release -p sim --example render_sample -- [SCENE.toml] [OUT_DIR] [PAN_DEG] [TILT_DEG] [ZOOM]`

use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use vision::camera::{HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene: SceneConfig = match args.first().filter(|a| !a.is_empty() && *a != "-") {
        Some(p) => toml::from_str(&std::fs::read_to_string(p)?)?,
        None => SceneConfig::default(),
    };
    let out_dir = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("out/render_sample");
    let num = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let pose = HeadPose {
        pan: num(2, 8.0).to_radians(),
        tilt: num(3, -4.0).to_radians(),
        zoom: num(4, 1.0),
    };
    let rig = StereoRig {
        intrinsics: Intrinsics::from_hfov(640, 480, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    };
    let t0 = std::time::Instant::now();
    let mut r = Renderer::new(&scene, rig, 1)?;
    eprintln!("Renderer::new: {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    let mut frame = StereoFrame::new(640, 480);
    let sample = ExposureSample {
        object: Point3::new(0.4, 3.0, -0.2),
        pose: pose.into(),
    };
    let truth = r.render(&[sample], 0, &mut frame);
    std::fs::create_dir_all(out_dir)?;
    frame.left.save(format!("{out_dir}/left.png"))?;
    frame.right.save(format!("{out_dir}/right.png"))?;
    println!("{truth:#?}");
    Ok(())
}
