//! The pipeline end to end on synthetic frames with a known answer.

mod common;

use common::{camera, pipeline, specs, H, W};
use vision::pipeline::Pipeline;
use vision::registry::Registry;
use vision::stage::LostReason;
use vision::synth::{Disk, SynthScene};

#[test]
fn finds_the_ball_with_subpixel_accuracy_and_triangulates_it() {
    let mut p = pipeline(false);
    let mut errs = Vec::new();
    for (i, (cx, cy, r, d)) in [
        (160.3, 120.7, 14.0, 12.4),
        (90.55, 60.1, 9.0, 20.25),
        (250.9, 190.45, 20.0, 7.8),
        (140.0, 100.0, 6.0, 30.6),
    ]
    .into_iter()
    .enumerate()
    {
        let mut scene = SynthScene::ball(W, H, [cx, cy], r, d);
        scene.seed = i as u64;
        let frame = scene.frame();
        let rep = p.process(&frame, None).unwrap();
        let m = rep.measurement.expect("found");
        errs.push((m.left_px.x - cx).powi(2) + (m.left_px.y - cy).powi(2));
        let disp = m.disparity_px.unwrap();
        assert!((disp - d).abs() < 0.25, "disparity {disp} vs {d}");
        let z = m.depth_m().unwrap();
        let k = &p.camera().intrinsics;
        let z_true = k.focal_px(1.0) * 0.12 / d;
        // Depth error bound from the disparity error: dZ = Z^2 / (f T) * dd with dd = 0.25 px.
        assert!((z - z_true).abs() <= z_true * z_true / (k.focal_px(1.0) * 0.12) * 0.25);
        assert!(
            (m.radius_px - r).abs() < 1.0,
            "radius {} vs {r}",
            m.radius_px
        );
        assert!(m.confidence > 0.5);
        let names: Vec<_> = rep.stage_times_s.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "segment",
                "morphology#1",
                "morphology#2",
                "components",
                "select",
                "stereo",
                "triangulate"
            ]
        );
        assert!(rep.stage_times_s.iter().all(|(_, t)| *t >= 0.0 && *t < 1.0));
    }
    let rms = (errs.iter().sum::<f64>() / errs.len() as f64).sqrt();
    assert!(rms < 0.3, "rms {rms}");
}

#[test]
fn roi_tracks_a_moving_ball_loses_it_off_screen_and_recovers() {
    let mut p = pipeline(true);
    let mut lost = 0;
    let mut windows = Vec::new();
    for k in 0..30 {
        // Moves right 12 px per frame, slides out of view at k = 10..=15 (x = 220 .. 340,
        // gone from x > 332), comes back elsewhere at k = 18.
        let x = match k {
            0..=15 => 100.0 + 12.0 * k as f64,
            16 | 17 => 400.0,
            _ => 60.0 + 4.0 * (k - 18) as f64,
        };
        let frame = SynthScene::ball(W, H, [x, 110.0], 12.0, 15.0).frame();
        let rep = p.process(&frame, None).unwrap();
        windows.push(p.state().left.window);
        match rep.measurement {
            Some(m) if x < W as f64 - 12.0 => {
                assert!(
                    (m.left_px.x - x).abs() < 0.6,
                    "frame {k}: {} vs {x}",
                    m.left_px.x
                );
            }
            Some(_) => {}
            None => {
                lost += 1;
                assert!(x > W as f64 - 13.0, "lost at frame {k}, x = {x}");
            }
        }
    }
    assert_eq!(lost, 2, "the ball was out of view in frames 16 and 17");
    // Tracking frames process a small window; the frame after a loss searches everything.
    assert!(windows[5].area() * 4 < u64::from(W * H), "{:?}", windows[5]);
    let full = windows.iter().filter(|w| w.is_full(W, H)).count();
    assert!((2..=4).contains(&full), "full-frame searches {full}");
    assert!(
        windows[29].area() * 4 < u64::from(W * H),
        "recovered and tracking again"
    );
}

#[test]
fn nearest_selection_with_roi_ignores_a_same_coloured_distractor() {
    let text = r#"
[[stages]]
kind = "roi"
[[stages]]
kind = "segment"
hsv = { h_min_deg = 340.0, h_max_deg = 20.0, s_min = 0.45, v_min = 0.12 }
[[stages]]
kind = "morphology"
op = "open"
[[stages]]
kind = "components"
min_area = 6
[[stages]]
kind = "select"
by = "nearest"
[[stages]]
kind = "stereo"
[[stages]]
kind = "triangulate"
"#;
    let mut p = Pipeline::build(&specs(text), &Registry::builtin(), camera(W, H)).unwrap();
    for k in 0..12 {
        let x = 80.0 + 3.0 * k as f64;
        let mut scene = SynthScene::ball(W, H, [x, 120.0], 10.0, 14.0);
        // A bigger ball of the same colour slides in from the right, passing near the target.
        scene.disks.push(Disk {
            centre: [260.0 - 10.0 * k as f64, 150.0],
            radius_px: 16.0,
            disparity_px: 25.0,
            colour: [210, 40, 30],
        });
        scene.seed = k;
        // The first frame has only the caller's hint to tell the target from the distractor.
        let hint = (k == 0).then(|| nalgebra::Point2::new(80.0, 120.0));
        let rep = p.process(&scene.frame(), hint).unwrap();
        let m = rep.measurement.expect("target kept");
        assert!(
            (m.left_px.x - x).abs() < 0.6 && (m.left_px.y - 120.0).abs() < 0.6,
            "frame {k}: {:?}",
            m.left_px
        );
        assert!((m.disparity_px.unwrap() - 14.0).abs() < 0.5);
    }
}

#[test]
fn empty_and_uniform_frames_are_lost_not_errors() {
    let mut p = pipeline(true);
    let mut scene = SynthScene::ball(W, H, [100.0, 100.0], 10.0, 10.0);
    scene.disks.clear();
    for _ in 0..3 {
        let rep = p.process(&scene.frame(), None).unwrap();
        assert_eq!(rep.measurement, None);
        assert_eq!(rep.lost, Some(LostReason::NoPixels));
    }
    // All target colour: one huge blob, not a ball; whatever is reported must not panic.
    let mut f = scene.frame();
    for px in f.left.pixels_mut().chain(f.right.pixels_mut()) {
        px.0 = [210, 40, 30];
    }
    let _ = p.process(&f, None).unwrap();
}

#[test]
fn wrong_frame_size_and_bad_zoom_are_errors() {
    let mut p = pipeline(false);
    let f = SynthScene::ball(100, 80, [50.0, 40.0], 5.0, 5.0).frame();
    assert!(p
        .process(&f, None)
        .unwrap_err()
        .to_string()
        .contains("100x80"));
    let mut f = SynthScene::ball(W, H, [50.0, 40.0], 5.0, 5.0).frame();
    f.pose.zoom = 0.0;
    assert!(p
        .process(&f, None)
        .unwrap_err()
        .to_string()
        .contains("zoom"));
}

mod random {
    use super::*;
    use proptest::prelude::*;
    use vision::frame::StereoFrame;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Random images of random sizes (including 1xN and Nx1) through the ROI pipeline:
        /// never a panic, never an error, and a measurement when there is one is finite.
        #[test]
        fn random_images_never_panic(
            w in 1u32..90, h in 1u32..70, seed in any::<u64>(), level in 0u8..4,
        ) {
            let mut p = Pipeline::build(
                &vision::pipeline::default_specs(true), &Registry::builtin(), camera(w, h),
            ).unwrap();
            let mut s = seed;
            let mut next = move || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (s >> 33) as u8 };
            for _ in 0..3 {
                let mut f = StereoFrame::new(w, h);
                f.pose.zoom = 1.0;
                for px in f.left.pixels_mut().chain(f.right.pixels_mut()) {
                    px.0 = match level {
                        0 => [0, 0, 0],
                        1 => [next(), next(), next()],
                        2 => if next() < 40 { [210, 40, 30] } else { [next() / 4, next(), next()] },
                        _ => [210, 40, 30],
                    };
                }
                let rep = p.process(&f, None).unwrap();
                if let Some(m) = rep.measurement {
                    prop_assert!(m.left_px.x.is_finite() && m.left_px.y.is_finite());
                    prop_assert!(m.err_x_px.is_finite() && m.radius_px.is_finite());
                    prop_assert!(m.confidence >= 0.0 && m.confidence <= 1.0);
                }
            }
        }
    }
}
