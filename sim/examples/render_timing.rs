//! Minimum and median wall time of one 640x480 stereo render, on 1 thread and on the global pool.
//!
//! `cargo run --release -p sim --example render_timing -- [SCENE.toml|-] [FRAMES] [ZOOM]`

use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use std::time::Instant;
use vision::camera::{bearing, HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene: SceneConfig = match args.first().filter(|a| *a != "-") {
        Some(p) => toml::from_str(&std::fs::read_to_string(p)?)?,
        None => SceneConfig::default(),
    };
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let zoom: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let rig = StereoRig {
        intrinsics: Intrinsics::from_hfov(640, 480, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    };
    let mut r = Renderer::new(&scene, rig, 1)?;
    let object = Point3::new(0.4, 3.0, -0.2);
    let (pan, tilt) = bearing(&Point3::origin(), &object);
    let s = [ExposureSample {
        object,
        pose: HeadPose { pan, tilt, zoom }.into(),
    }];
    let mut frame = StereoFrame::new(640, 480);
    let mut time = |r: &mut Renderer| {
        let mut t: Vec<f64> = (0..frames)
            .map(|k| {
                let t0 = Instant::now();
                r.render(&s, k as u64, &mut frame);
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        if std::env::var_os("DECILES").is_some() {
            let d: Vec<String> = (0..=10)
                .map(|k| format!("{:.3}", t[(k * (t.len() - 1)) / 10]))
                .collect();
            eprintln!("deciles: {}", d.join(" "));
        }
        (t[0], t[t.len() / 2])
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (min1, med1) = pool.install(|| time(&mut r));
    let (min, med) = time(&mut r);
    let pool2 = rayon::ThreadPoolBuilder::new().num_threads(2).build()?;
    let (min2, med2) = pool2.install(|| time(&mut r));
    println!("inside a 2-thread pool: min {min2:.3} ms, median {med2:.3} ms");
    println!(
        "1 thread: min {min1:.3} ms, median {med1:.3} ms; {} threads: min {min:.3} ms, median {med:.3} ms",
        rayon::current_num_threads()
    );
    Ok(())
}
