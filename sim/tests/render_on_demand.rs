//! Frames drawn on demand (`Renderer::prepare` + `materialise`) against the whole render: the
//! same bits in every region drawn, the same ground truth, whatever the regions and their
//! order. Run in release: `cargo test --release -p sim --test render_on_demand`.

use nalgebra::Point3;
use sim::render::{
    BackgroundConfig, ExposureSample, ImageBackdropConfig, PlainConfig, Renderer, SceneConfig,
};
use vision::camera::{HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;
use vision::mask::Rect;

fn rig(width: u32, height: u32) -> StereoRig {
    StereoRig {
        intrinsics: Intrinsics::from_hfov(width, height, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    }
}

fn scenes() -> Vec<(&'static str, SceneConfig)> {
    let mut busy: SceneConfig = toml::from_str(include_str!(
        "../../assets/scenes/similar_colour_distractor.toml"
    ))
    .unwrap();
    busy.sensor.noise_sigma = 3.0;
    busy.sensor.exposure_s = 0.02;
    busy.sensor.blur_samples = 3;
    let mut room = SceneConfig::default();
    room.sensor.noise_sigma = 2.0;
    let backdrop = SceneConfig {
        background: BackgroundConfig::Image(ImageBackdropConfig::default()),
        ..SceneConfig::default()
    };
    let plain = SceneConfig {
        background: BackgroundConfig::Plain(PlainConfig {
            colour: [20, 90, 40],
        }),
        ..SceneConfig::default()
    };
    vec![
        ("cluttered, blur 3", busy),
        ("room", room),
        ("backdrop", backdrop),
        ("plain", plain),
    ]
}

/// Exposure samples of a target at `object`, the head at `pan`, `tilt`, `zoom` and moving.
fn samples(n: usize, object: Point3<f64>, pan: f64, tilt: f64, zoom: f64) -> Vec<ExposureSample> {
    (0..n)
        .map(|k| ExposureSample {
            object: object + nalgebra::Vector3::new(0.02 * k as f64, 0.0, 0.01 * k as f64),
            pose: HeadPose {
                pan: pan + 0.004 * k as f64,
                tilt,
                zoom,
            }
            .into(),
        })
        .collect()
}

/// Pixels of `left` in the left images of `a` and `b` agree, and of `right` in the right ones.
fn same_in(a: &StereoFrame, b: &StereoFrame, left: Rect, right: Rect, what: &str) {
    for (eye, rect, ia, ib) in [
        ("L", left, &a.left, &b.left),
        ("R", right, &a.right, &b.right),
    ] {
        for y in rect.y..rect.bottom().min(a.height()) {
            for x in rect.x..rect.right().min(a.width()) {
                let (pa, pb) = (ia.get_pixel(x, y), ib.get_pixel(x, y));
                assert_eq!(pa, pb, "{what} {eye} {x},{y}");
            }
        }
    }
}

#[test]
fn regions_drawn_on_demand_have_the_whole_render_s_bits_and_truth() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let views = [
        (Point3::new(0.3, 3.0, -0.1), 0.1, -0.02, 1.5),
        (Point3::new(-0.4, 2.2, 0.3), -0.15, 0.1, 1.0),
        (Point3::new(0.0, 5.0, 0.0), 0.0, 0.0, 6.0),
        // Partly behind a box and behind a sphere of the cluttered scene.
        (Point3::new(-0.3, 6.3, -0.45), -0.05, -0.08, 2.0),
        (Point3::new(0.92, 5.6, -0.8), 0.16, -0.14, 2.0),
        // Target out of view, then behind the head.
        (Point3::new(3.0, 0.5, 0.0), 0.0, 0.0, 1.0),
        (Point3::new(0.0, -3.0, 0.0), 0.0, 0.0, 1.0),
    ];
    let rects = [
        Rect::new(250, 180, 134, 134),
        Rect::new(200, 180, 154, 134),
        Rect::new(0, 0, 7, 3),
        Rect::new(630, 470, 40, 40),
        Rect::new(301, 17, 1, 200),
        Rect::new(100, 400, 0, 10),
    ];
    let mut occluded = 0;
    for (name, scene) in scenes() {
        for (w, h) in [(640, 480), (333, 250)] {
            let mut whole_r = Renderer::with_asset_root(&scene, rig(w, h), 11, &root).unwrap();
            let mut lazy_r = Renderer::with_asset_root(&scene, rig(w, h), 11, &root).unwrap();
            let n = scene.sensor.blur_samples as usize;
            for (i, &(object, pan, tilt, zoom)) in views.iter().enumerate() {
                let s = samples(n, object, pan, tilt, zoom);
                let what = format!("{name} {w}x{h} view {i}");
                let mut whole = StereoFrame::new(w, h);
                let t_whole = whole_r.render(&s, 40 + i as u64, &mut whole);
                let mut lazy = StereoFrame::new(w, h);
                let t_lazy = lazy_r.prepare(&s, 40 + i as u64, &mut lazy);
                assert_eq!(t_lazy, t_whole, "{what}: truth");
                occluded += usize::from(t_whole.left.occluded_fraction > 0.0);
                assert_eq!(lazy.pose, whole.pose, "{what}: pose");
                for (k, &r) in rects.iter().enumerate() {
                    // Left and right regions differ, as a ROI's do.
                    let other = rects[(k + 1) % rects.len()];
                    lazy_r.materialise(&mut lazy, Some(r), Some(other));
                    same_in(&lazy, &whole, r, other, &format!("{what} rect {k}"));
                }
                lazy_r.materialise_all(&mut lazy);
                assert!(lazy == whole, "{what}: whole frame after all regions");
            }
        }
    }
    assert!(
        occluded >= 2,
        "views with the target partly hidden: {occluded}"
    );
}

#[test]
fn a_whole_render_leaves_nothing_to_draw_and_no_samples_give_black() {
    let scene = SceneConfig::default();
    let mut r = Renderer::new(&scene, rig(64, 48), 3).unwrap();
    let s = samples(1, Point3::new(0.0, 3.0, 0.0), 0.0, 0.0, 1.0);
    let mut f = StereoFrame::new(64, 48);
    r.render(&s, 1, &mut f);
    let drawn = f.clone();
    f.left.fill(9);
    r.materialise_all(&mut f);
    assert!(
        f.left.iter().all(|&c| c == 9),
        "render leaves nothing pending"
    );
    let t = r.prepare(&[], 2, &mut f);
    assert_eq!(t, Default::default());
    assert!(f.left.iter().chain(f.right.iter()).all(|&c| c == 0));
    r.materialise_all(&mut f);
    assert!(f.left.iter().all(|&c| c == 0));
    assert_ne!(drawn.left, f.left);
}

#[test]
fn the_truth_of_a_frame_set_up_on_demand_is_the_whole_render_s_along_a_path() {
    // The target sweeps across the cluttered scene, in and out of the distractors' shadows.
    let (name, scene) = scenes().remove(0);
    let mut whole_r = Renderer::new(&scene, rig(320, 240), 5).unwrap();
    let mut lazy_r = Renderer::new(&scene, rig(320, 240), 5).unwrap();
    let n = scene.sensor.blur_samples as usize;
    let (mut hidden, mut whole, mut lazy) =
        (0, StereoFrame::new(320, 240), StereoFrame::new(320, 240));
    for k in 0..60 {
        let x = -1.6 + 0.05 * k as f64;
        let object = Point3::new(x, 5.9 + 0.3 * (k as f64 * 0.7).sin(), -0.6);
        let s = samples(n, object, x.atan2(5.9) * 0.8, -0.12, 1.0 + 0.05 * k as f64);
        let t = whole_r.render(&s, k, &mut whole);
        assert_eq!(lazy_r.prepare(&s, k, &mut lazy), t, "{name}: step {k}");
        hidden += usize::from(t.left.occluded_fraction > 0.0 || t.right.occluded_fraction > 0.0);
    }
    assert!(hidden >= 3, "steps with the target partly hidden: {hidden}");
}
