//! Hash of a few rendered stereo pairs (default room, zoom 1 and 4, cluttered): a quick check
//! that an optimisation left the pixels unchanged.
//!
//! `cargo run --release -p sim --example render_hash`

use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use std::hash::{DefaultHasher, Hasher};
use vision::camera::{bearing, HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rig = StereoRig {
        intrinsics: Intrinsics::from_hfov(640, 480, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    };
    let cluttered: SceneConfig = toml::from_str(include_str!(
        "../../assets/scenes/similar_colour_distractor.toml"
    ))?;
    let mut frame = StereoFrame::new(640, 480);
    for (name, scene) in [
        ("default", SceneConfig::default()),
        ("cluttered", cluttered),
    ] {
        let mut r = Renderer::new(&scene, rig, 1)?;
        for (k, (dpan, dtilt, zoom)) in [(0.0, 0.0, 1.0), (0.3, -0.2, 1.0), (-0.6, 0.3, 4.0)]
            .into_iter()
            .enumerate()
        {
            let object = Point3::new(0.4, 3.0, -0.2);
            let (pan, tilt) = bearing(&Point3::origin(), &object);
            let s = [ExposureSample {
                object,
                pose: HeadPose {
                    pan: pan + dpan,
                    tilt: tilt + dtilt,
                    zoom,
                }
                .into(),
            }];
            r.render(&s, k as u64, &mut frame);
            let mut h = DefaultHasher::new();
            h.write(&frame.left);
            h.write(&frame.right);
            println!("{name} view {k}: {:016x}", h.finish());
        }
    }
    Ok(())
}
