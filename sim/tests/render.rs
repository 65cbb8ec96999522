//! Renderer against its ground truth: centroids, disparity, signs, occlusion, blur, determinism
//! and robustness. Run in release: `cargo test --release -p sim --test render`.

use image::RgbImage;
use nalgebra::{Point2, Point3};
use sim::render::{
    BackgroundConfig, BoxDistractor, Distractor, ExposureSample, GroundTruth, ImageBackdropConfig,
    LightConfig, PlainConfig, RenderError, Renderer, SceneConfig, SensorConfig, SphereDistractor,
    TargetConfig,
};
use vision::camera::{bearing, HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

fn rig(width: u32, height: u32) -> StereoRig {
    StereoRig {
        intrinsics: Intrinsics::from_hfov(width, height, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    }
}

/// White, flat-lit target on black, no noise: pixel value = 255 x coverage.
fn flat_scene() -> SceneConfig {
    SceneConfig {
        target: TargetConfig {
            radius_m: Some(0.1),
            colour: [255, 255, 255],
        },
        light: LightConfig {
            ambient: 1.0,
            intensity: 0.0,
            ..LightConfig::default()
        },
        background: BackgroundConfig::Plain(PlainConfig { colour: [0, 0, 0] }),
        sensor: SensorConfig {
            noise_sigma: 0.0,
            ..SensorConfig::default()
        },
        ..SceneConfig::default()
    }
}

fn pose(pan: f64, tilt: f64, zoom: f64) -> HeadPose {
    HeadPose { pan, tilt, zoom }
}

/// Coverage-weighted centroid and coverage sum of the red channel (0..=255 -> 0..=1).
fn weighted_centroid(img: &RgbImage) -> Option<(Point2<f64>, f64)> {
    let (mut s, mut su, mut sv) = (0.0, 0.0, 0.0);
    for (i, j, p) in img.enumerate_pixels() {
        let w = p.0[0] as f64 / 255.0;
        s += w;
        su += w * (i as f64 + 0.5);
        sv += w * (j as f64 + 0.5);
    }
    (s > 0.0).then(|| (Point2::new(su / s, sv / s), s))
}

fn render_one(r: &mut Renderer, object: Point3<f64>, p: HeadPose) -> (StereoFrame, GroundTruth) {
    let w = r.intrinsics().width;
    let h = r.intrinsics().height;
    let mut frame = StereoFrame::new(w, h);
    let truth = r.render(
        &[ExposureSample {
            object,
            pose: p.into(),
        }],
        0,
        &mut frame,
    );
    (frame, truth)
}

#[test]
fn rendered_centroid_matches_the_analytic_disk_centroid_within_a_tenth_of_a_pixel() {
    let mut r = Renderer::new(&flat_scene(), rig(640, 480), 1).unwrap();
    let cases = [
        // (object, pan, tilt, zoom): on axis, far off axis, looked at, zoomed, tilted.
        (Point3::new(0.0, 3.0, 0.0), 0.0, 0.0, 1.0),
        (Point3::new(1.1, 2.5, 0.7), 0.0, 0.0, 1.0),
        (Point3::new(-0.6, 2.0, -0.5), 0.1, -0.05, 1.0),
        (Point3::new(0.3, 4.0, 0.2), 0.05, 0.03, 3.0),
        (Point3::new(0.5, 6.0, -0.4), 0.1, -0.1, 8.0),
        (Point3::new(0.2, 1.2, 0.1), -0.2, 0.2, 1.0),
        (Point3::new(0.0, 25.0, 0.0), 0.0, 0.0, 1.0),
    ];
    let mut max_bias: f64 = 0.0;
    for (object, pan, tilt, zoom) in cases {
        let (frame, truth) = render_one(&mut r, object, pose(pan, tilt, zoom));
        for (img, eye) in [(&frame.left, &truth.left), (&frame.right, &truth.right)] {
            assert!(eye.fully_in_view, "{object:?}: test case must be in view");
            let (c, area) = weighted_centroid(img).expect("target visible");
            let want = eye.centroid_px.unwrap();
            let err = (c - want).norm();
            eprintln!(
                "{object:?} zoom {zoom}: centroid error {err:.4} px, centroid - centre image {:.3} px",
                (want - eye.centre_px.unwrap()).norm()
            );
            assert!(
                err < 0.1,
                "{object:?} z{zoom}: centroid {c} vs truth {want}: {err:.3} px"
            );
            let radius = (area / std::f64::consts::PI).sqrt();
            let rt = eye.radius_px.unwrap();
            assert!(
                (radius - rt).abs() < 0.02 * rt + 0.05,
                "radius {radius} vs {rt}"
            );
            max_bias = max_bias.max((want - eye.centre_px.unwrap()).norm());
        }
    }
    // The cases include ones where the disk centroid is well away from the centre's image, so
    // the comparison above could tell the two apart.
    assert!(
        max_bias > 1.0,
        "largest centroid-vs-centre offset only {max_bias:.3} px"
    );
}

#[test]
fn coverage_blends_over_a_textured_room_as_well() {
    // Same geometry, target white then black: the difference is 255 x coverage, whatever the
    // room behind it.
    let mut scene = flat_scene();
    scene.background = BackgroundConfig::default();
    let object = Point3::new(0.6, 2.5, -0.3);
    let p = pose(0.1, -0.05, 2.0);
    let mut white = Renderer::new(&scene, rig(320, 240), 1).unwrap();
    scene.target.colour = [0, 0, 0];
    let mut black = Renderer::new(&scene, rig(320, 240), 1).unwrap();
    let (fw, truth) = render_one(&mut white, object, p);
    let (fb, _) = render_one(&mut black, object, p);
    let diff = RgbImage::from_fn(320, 240, |i, j| {
        let a = fw.left.get_pixel(i, j).0;
        let b = fb.left.get_pixel(i, j).0;
        image::Rgb([a[0] - b[0], 0, 0])
    });
    let (c, _) = weighted_centroid(&diff).unwrap();
    let err = (c - truth.left.centroid_px.unwrap()).norm();
    assert!(err < 0.1, "centroid over the room off by {err:.3} px");
}

#[test]
fn disparity_is_f_t_over_z_and_the_images_agree() {
    let mut r = Renderer::new(&flat_scene(), rig(640, 480), 1).unwrap();
    for (object, zoom) in [
        (Point3::new(0.2, 2.0, 0.1), 1.0),
        (Point3::new(-0.3, 5.0, 0.0), 2.5),
        (Point3::new(0.1, 9.0, -0.2), 6.0),
    ] {
        let (pan, tilt) = bearing(&Point3::origin(), &object);
        let p = pose(pan, tilt, zoom);
        let (frame, truth) = render_one(&mut r, object, p);
        let z = truth.depth_m.unwrap();
        let want = r.head().rig().unwrap().disparity_at_depth(zoom, z);
        assert!((truth.disparity_px.unwrap() - want).abs() < 1e-9);
        let z_left = r
            .head()
            .rig()
            .unwrap()
            .world_to_camera(&p, vision::camera::Eye::Left, &object)
            .z;
        assert!((z - z_left).abs() < 1e-12);
        // Measured from the images (centroids) against the truth's centroids.
        let (cl, _) = weighted_centroid(&frame.left).unwrap();
        let (cr, _) = weighted_centroid(&frame.right).unwrap();
        let d_img = cl.x - cr.x;
        let d_truth = truth.left.centroid_px.unwrap().x - truth.right.centroid_px.unwrap().x;
        assert!((d_img - d_truth).abs() < 0.15, "{d_img} vs {d_truth}");
        assert!((cl.y - cr.y).abs() < 0.1, "rectified: same row");
        assert!(d_img > 0.0, "left image sees the target further right");
    }
}

#[test]
fn pan_and_tilt_move_the_image_the_right_way() {
    let mut r = Renderer::new(&flat_scene(), rig(640, 480), 1).unwrap();
    let object = Point3::new(0.3, 3.0, 0.2);
    let (pan, tilt) = bearing(&Point3::origin(), &object);
    let centroid = |r: &mut Renderer, p| {
        weighted_centroid(&render_one(r, object, p).0.left)
            .unwrap()
            .0
    };
    let centred = centroid(&mut r, pose(pan, tilt, 1.0));
    let cx = r.intrinsics().cx;
    let cy = r.intrinsics().cy;
    // Looking at it: near the principal point (left eye sits left, so slightly right of it).
    assert!((centred.y - cy).abs() < 0.5 && centred.x > cx && centred.x < cx + 20.0);
    // Panning right moves the target left in the image; panning left, right.
    assert!(centroid(&mut r, pose(pan + 0.05, tilt, 1.0)).x < centred.x - 10.0);
    assert!(centroid(&mut r, pose(pan - 0.05, tilt, 1.0)).x > centred.x + 10.0);
    // Tilting up moves it down (v grows); tilting down, up.
    assert!(centroid(&mut r, pose(pan, tilt + 0.05, 1.0)).y > centred.y + 10.0);
    assert!(centroid(&mut r, pose(pan, tilt - 0.05, 1.0)).y < centred.y - 10.0);
    // Zooming in about the principal point pushes an off-centre image outward.
    let off = pose(pan - 0.03, tilt, 1.0);
    let off2 = pose(pan - 0.03, tilt, 2.0);
    let (a, b) = (centroid(&mut r, off), centroid(&mut r, off2));
    assert!((b.x - cx) > 1.9 * (a.x - cx));
}

fn busy_scene() -> SceneConfig {
    let mut scene: SceneConfig = toml::from_str(include_str!(
        "../../assets/scenes/similar_colour_distractor.toml"
    ))
    .unwrap();
    scene.sensor.noise_sigma = 3.0;
    scene.sensor.exposure_s = 0.02;
    scene.sensor.blur_samples = 3;
    scene
}

fn moving_samples() -> Vec<ExposureSample> {
    (0..3)
        .map(|k| ExposureSample {
            object: Point3::new(0.3 + 0.02 * k as f64, 3.0, -0.1),
            pose: pose(0.1 + 0.004 * k as f64, -0.02, 1.5).into(),
        })
        .collect()
}

#[test]
fn frames_are_bit_identical_across_runs_and_thread_counts() {
    let samples = moving_samples();
    let render_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut r = Renderer::new(&busy_scene(), rig(640, 480), 42).unwrap();
            let mut f = StereoFrame::new(640, 480);
            let t = r.render(&samples, 17, &mut f);
            let mut again = StereoFrame::new(640, 480);
            let t2 = r.render(&samples, 17, &mut again);
            assert_eq!(f, again, "same renderer, same frame index");
            assert_eq!(t, t2);
            (f, t)
        })
    };
    let (one, t1) = render_with(1);
    let (two, t2) = render_with(2);
    assert!(
        one.left == two.left && one.right == two.right,
        "1 vs 2 threads"
    );
    assert_eq!(t1, t2);
    // The seed and the frame index do change the noise.
    let mut r = Renderer::new(&busy_scene(), rig(640, 480), 43).unwrap();
    let mut other = StereoFrame::new(640, 480);
    r.render(&samples, 17, &mut other);
    assert_ne!(other.left, one.left);
    let mut r = Renderer::new(&busy_scene(), rig(640, 480), 42).unwrap();
    r.render(&samples, 18, &mut other);
    assert_ne!(other.left, one.left);
}

#[test]
fn odd_sizes_and_awkward_positions_do_not_panic_and_report_sensibly() {
    for (w, h) in [(1, 1), (7, 3), (3, 7), (2, 1000)] {
        for scene in [SceneConfig::default(), busy_scene(), flat_scene()] {
            let mut r = Renderer::new(&scene, rig(w, h), 3).unwrap();
            let mut frame = StereoFrame::new(1, 1);
            for object in [
                Point3::new(0.0, 3.0, 0.0),
                Point3::new(0.0, -3.0, 0.0),
                Point3::new(0.0, 0.05, 0.0),
                Point3::new(0.05, 0.0, 0.0),
                Point3::new(50.0, 1.0, 0.0),
                Point3::new(f64::NAN, 1.0, 0.0),
            ] {
                for p in [
                    pose(0.0, 0.0, 1.0),
                    pose(3.0, 1.4, 20.0),
                    pose(0.0, 0.0, 0.0),
                    pose(f64::INFINITY, 0.0, 1.0),
                ] {
                    let t = r.render(
                        &[ExposureSample {
                            object,
                            pose: p.into(),
                        }],
                        1,
                        &mut frame,
                    );
                    assert_eq!(frame.left.dimensions(), (w, h), "frame resized to the rig");
                    assert!(t.left.occluded_fraction.is_finite());
                }
            }
            assert_eq!(r.render(&[], 0, &mut frame), GroundTruth::default());
        }
    }

    let mut r = Renderer::new(&flat_scene(), rig(64, 48), 1).unwrap();
    let mut frame = StereoFrame::new(64, 48);
    let behind = r.render(
        &[ExposureSample {
            object: Point3::new(0.0, -3.0, 0.0),
            pose: pose(0.0, 0.0, 1.0).into(),
        }],
        0,
        &mut frame,
    );
    assert!(behind.left.centre_px.is_none() && behind.left.centroid_px.is_none());
    assert!(!behind.left.in_view && !behind.left.fully_in_view);
    assert!(behind.disparity_px.is_none());
    assert!(
        frame.left.pixels().all(|p| p.0 == [0, 0, 0]),
        "nothing drawn"
    );

    let aside = r.render(
        &[ExposureSample {
            object: Point3::new(3.0, 3.0, 0.0),
            pose: pose(0.0, 0.0, 1.0).into(),
        }],
        0,
        &mut frame,
    );
    assert!(!aside.left.in_view && !aside.left.fully_in_view);
    let c = aside.left.centroid_px.unwrap();
    assert!(c.x > 64.0, "centroid beyond the right border: {c}");
    assert!(frame.left.pixels().all(|p| p.0 == [0, 0, 0]));

    let edge = r.render(
        &[ExposureSample {
            object: Point3::new(1.7, 3.0, 0.0),
            pose: pose(0.0, 0.0, 1.0).into(),
        }],
        0,
        &mut frame,
    );
    assert!(
        edge.left.in_view && !edge.left.fully_in_view,
        "cut by the border: {edge:?}"
    );
}

#[test]
fn distractors_in_front_occlude_and_those_behind_do_not() {
    let mut scene = flat_scene();
    let object = Point3::new(0.0, 3.0, 0.0);
    // A box in front covering the right half of the target (seen from the head).
    scene.distractors = vec![Distractor::Box(BoxDistractor {
        position_m: [0.25, 2.0, 0.0],
        size_m: [0.5, 0.1, 1.0],
        yaw_deg: 0.0,
        colour: [0, 0, 255],
    })];
    let mut r = Renderer::new(&scene, rig(640, 480), 1).unwrap();
    let (frame, t) = render_one(&mut r, object, pose(0.0, 0.0, 1.0));
    assert!(t.left.occluded && t.right.occluded);
    let f = t.left.occluded_fraction;
    assert!((0.3..0.7).contains(&f), "about half hidden, got {f}");
    // The visible part is all on the left of the box edge.
    let (c, _) = weighted_centroid(&frame.left).unwrap();
    assert!(c.x < t.left.centroid_px.unwrap().x - 3.0);

    // The same box behind the target hides nothing; a sphere far away neither.
    scene.distractors = vec![
        Distractor::Box(BoxDistractor {
            position_m: [0.25, 4.0, 0.0],
            size_m: [0.5, 0.1, 1.0],
            yaw_deg: 0.0,
            colour: [0, 0, 255],
        }),
        Distractor::Sphere(SphereDistractor {
            position_m: [0.0, 6.0, 0.0],
            radius_m: 0.5,
            colour: [0, 255, 0],
        }),
    ];
    let mut r = Renderer::new(&scene, rig(640, 480), 1).unwrap();
    let (frame, t) = render_one(&mut r, object, pose(0.0, 0.0, 1.0));
    assert!(!t.left.occluded && t.left.occluded_fraction == 0.0);
    let (c, _) = weighted_centroid(&frame.left).unwrap();
    assert!(
        (c - t.left.centroid_px.unwrap()).norm() < 0.1,
        "target drawn over them"
    );
}

#[test]
fn motion_blur_smears_the_target_and_its_centroid_stays_true() {
    let mut scene = flat_scene();
    scene.sensor.blur_samples = 8;
    let mut r = Renderer::new(&scene, rig(640, 480), 1).unwrap();
    let samples: Vec<ExposureSample> = (0..8)
        .map(|k| ExposureSample {
            object: Point3::new(-0.2 + 0.05 * k as f64, 3.0, 0.1),
            pose: pose(0.0, 0.0, 1.0).into(),
        })
        .collect();
    let mut frame = StereoFrame::new(640, 480);
    let t = r.render(&samples, 0, &mut frame);
    let (c, _) = weighted_centroid(&frame.left).unwrap();
    assert!((c - t.left.centroid_px.unwrap()).norm() < 0.1);
    // Horizontal extent: wider than the disk by the motion (0.35 m at 3 m ~ 64 px).
    let row = (t.left.centroid_px.unwrap().y) as u32;
    let lit: Vec<u32> = (0..640)
        .filter(|&i| frame.left.get_pixel(i, row).0[0] > 0)
        .collect();
    let extent = (lit.last().unwrap() - lit.first().unwrap()) as f64;
    assert!(
        extent > 2.0 * t.left.radius_px.unwrap() + 50.0,
        "extent {extent}"
    );
    // Partial intensities: a blurred edge, not a hard one.
    assert!(lit.iter().any(|&i| frame.left.get_pixel(i, row).0[0] < 200));
}

#[test]
fn image_backdrop_is_at_infinity_so_both_eyes_see_it_alike() {
    let dir = std::env::temp_dir().join(format!("avsim_backdrop_{}", std::process::id()));
    std::fs::create_dir_all(dir.join("assets")).unwrap();
    let img = RgbImage::from_fn(200, 100, |i, j| image::Rgb([i as u8, j as u8 * 2, 90]));
    img.save(dir.join("assets/test_backdrop.png")).unwrap();
    let mut scene = flat_scene();
    scene.background = BackgroundConfig::Image(ImageBackdropConfig {
        path: "assets/test_backdrop.png".into(),
        hfov_deg: 120.0,
    });
    let mut r = Renderer::with_asset_root(&scene, rig(160, 120), 1, &dir).unwrap();
    let (frame, _) = render_one(&mut r, Point3::new(0.0, -5.0, 0.0), pose(0.2, 0.1, 1.0));
    assert_eq!(frame.left, frame.right, "zero disparity everywhere");
    let p = frame.left.get_pixel(80, 60).0;
    assert!(p[2] == 90 && p[0] > 100, "looking right of centre: {p:?}");

    let missing = ImageBackdropConfig {
        path: "assets/none.png".into(),
        hfov_deg: 120.0,
    };
    scene.background = BackgroundConfig::Image(missing);
    let err = Renderer::with_asset_root(&scene, rig(16, 12), 1, &dir).unwrap_err();
    assert!(matches!(err, RenderError::BackdropImage { .. }));
    assert!(err.to_string().contains("none.png"), "{err}");

    // Wider than the sampler's fixed point allows: an error, not a panic.
    RgbImage::new(16_385, 1)
        .save(dir.join("assets/wide.png"))
        .unwrap();
    scene.background = BackgroundConfig::Image(ImageBackdropConfig {
        path: "assets/wide.png".into(),
        hfov_deg: 120.0,
    });
    let err = Renderer::with_asset_root(&scene, rig(16, 12), 1, &dir).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.starts_with("scene.background.path") && msg.contains("16385 x 1"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn construction_errors_name_what_is_wrong() {
    let mut outside = rig(64, 48);
    outside.head_position = Point3::new(0.0, -5.0, 0.0);
    let err = Renderer::new(&SceneConfig::default(), outside, 1).unwrap_err();
    assert!(
        err.to_string().starts_with("scene.background.centre_m"),
        "{err}"
    );

    let mut distorted = rig(64, 48);
    distorted.intrinsics.k1 = -0.1;
    let err = Renderer::new(&SceneConfig::default(), distorted, 1).unwrap_err();
    assert!(
        matches!(
            err,
            RenderError::Scene(sim::scenario::SceneError::UnsupportedCamera(_))
        ),
        "{err}"
    );
    assert!(Renderer::new(&SceneConfig::default(), rig(0, 48), 1).is_err());

    let mut bad = SceneConfig::default();
    bad.target.radius_m = Some(-1.0);
    let err = Renderer::new(&bad, rig(64, 48), 1).unwrap_err();
    assert_eq!(err.to_string(), "scene.target.radius_m must be > 0, got -1");
}

#[test]
fn the_shipped_cluttered_scene_has_a_distractor_of_the_targets_colour() {
    let scene = busy_scene();
    scene.validate().unwrap();
    let t = scene.target.colour.map(|c| c as f64);
    let close = scene.distractors.iter().any(|d| {
        let c = match d {
            Distractor::Sphere(s) => s.colour,
            Distractor::Box(b) => b.colour,
        };
        let d2: f64 = (0..3).map(|k| (c[k] as f64 - t[k]).powi(2)).sum();
        d2.sqrt() < 30.0
    });
    assert!(close);
}

#[test]
fn the_shipped_backdrop_renders_with_the_default_image_settings() {
    let mut scene = flat_scene();
    scene.background = BackgroundConfig::Image(ImageBackdropConfig::default());
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut r = Renderer::with_asset_root(&scene, rig(64, 48), 1, &root).unwrap();
    let (frame, _) = render_one(&mut r, Point3::new(0.0, -5.0, 0.0), pose(0.0, 0.0, 1.0));
    // Sky above the horizon (blue dominates), field below (green dominates).
    let top = frame.left.get_pixel(32, 2).0;
    let bottom = frame.left.get_pixel(32, 45).0;
    assert!(top[2] > top[0] && top[2] > top[1], "sky {top:?}");
    assert!(
        bottom[1] > bottom[0] && bottom[1] > bottom[2],
        "field {bottom:?}"
    );
}
