//! Cost of one 640x480 stereo pair, against filling the same two buffers with a constant (the
//! floor set by memory bandwidth), in the same run.
//!
//! `cargo bench -p sim --bench render`

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use std::hint::black_box;
use vision::camera::{bearing, HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

fn rig() -> StereoRig {
    StereoRig {
        intrinsics: Intrinsics::from_hfov(640, 480, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    }
}

/// The target 3 m ahead and a little off-axis, the head looking roughly at it.
fn sample(zoom: f64) -> ExposureSample {
    let object = Point3::new(0.4, 3.0, -0.2);
    let (pan, tilt) = bearing(&Point3::origin(), &object);
    ExposureSample {
        object,
        pose: HeadPose {
            pan: pan - 0.02,
            tilt: tilt + 0.01,
            zoom,
        }
        .into(),
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("stereo_640x480");
    let mut frame = StereoFrame::new(640, 480);

    g.bench_function("baseline_fill_constant", |b| {
        let mut v = 0u8;
        b.iter(|| {
            v = v.wrapping_add(1);
            frame.left.fill(black_box(v));
            frame.right.fill(black_box(v));
            black_box(&frame);
        })
    });

    let scenes = [
        ("room_default", SceneConfig::default(), 1.0),
        ("room_default_zoom4", SceneConfig::default(), 4.0),
        (
            "room_cluttered",
            toml::from_str(include_str!(
                "../../assets/scenes/similar_colour_distractor.toml"
            ))
            .expect("shipped scene parses"),
            1.0,
        ),
    ];
    for (name, scene, zoom) in scenes {
        let mut r = Renderer::new(&scene, rig(), 1).expect("renderer");
        let s = [sample(zoom)];
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                black_box(r.render(&s, k, &mut frame));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
