//! The `rectify` stage on rendered frames of heads whose cameras point apart: after it, the
//! built-in stages measure a rectified pair (the target on one row in both images) and the
//! triangulated point, taken back to the world by the rectification, is the rendered target
//! within the disparity-quantisation bound.

use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use vision::camera::{bearing, HeadPose, Intrinsics};
use vision::frame::StereoFrame;
use vision::head::{Head, Mount, PairPose};
use vision::pipeline::{default_specs, Pipeline, StageSpec};
use vision::registry::Registry;
use vision::stage::CameraModel;

const BASELINE_M: f64 = 0.3;

fn intrinsics() -> Intrinsics {
    Intrinsics::from_hfov(640, 480, 60f64.to_radians())
}

fn mount(x: f64, yaw_deg: f64) -> Mount {
    Mount {
        position: Point3::new(x, 0.0, 1.2),
        yaw_rad: yaw_deg.to_radians(),
        ..Mount::default()
    }
}

fn pipeline() -> Pipeline {
    let mut specs = vec![StageSpec::parse("rectify", "").unwrap()];
    specs.extend(default_specs(false));
    let camera = CameraModel {
        intrinsics: intrinsics(),
        baseline_m: BASELINE_M,
    };
    Pipeline::build(&specs, &Registry::builtin(), camera).unwrap()
}

/// A camera at `mount` aimed at `target`, off by `miss` (pan, tilt) radians, at `zoom`.
fn aim(head: &Head, left: bool, target: &Point3<f64>, miss: (f64, f64), zoom: f64) -> HeadPose {
    let Head::Independent {
        left: l, right: r, ..
    } = head
    else {
        unreachable!()
    };
    let m = if left { l } else { r };
    let (pan, tilt) = bearing(&m.position, target);
    HeadPose {
        pan: pan - m.yaw_rad + miss.0,
        tilt: tilt + miss.1,
        zoom,
    }
}

#[test]
fn a_rectified_pair_of_two_ptz_cameras_measures_the_rendered_target() {
    let scene = SceneConfig::default();
    // (target, yaw of the mounts, each camera's aiming error and zoom): converged, diverged
    // mounts, different zooms, tilted apart.
    let cases = [
        (
            Point3::new(0.1, 3.0, 1.3),
            (0.0, 0.0),
            [(0.0, 0.0), (0.0, 0.0)],
            [1.0, 1.0],
        ),
        (
            Point3::new(-0.3, 4.0, 1.0),
            (-8.0, 8.0),
            [(0.03, 0.0), (-0.02, 0.01)],
            [1.0, 1.0],
        ),
        (
            Point3::new(0.2, 3.5, 1.5),
            (0.0, 0.0),
            [(0.0, 0.0), (0.01, 0.0)],
            [1.0, 1.4],
        ),
        (
            Point3::new(0.0, 3.0, 1.2),
            (3.0, -2.0),
            [(0.0, 0.04), (0.0, -0.03)],
            [1.2, 1.2],
        ),
    ];
    for (k, (target, (yaw_l, yaw_r), miss, zoom)) in cases.into_iter().enumerate() {
        let head = Head::Independent {
            intrinsics: intrinsics(),
            left: mount(-0.5 * BASELINE_M, yaw_l),
            right: mount(0.5 * BASELINE_M, yaw_r),
        };
        let pose = PairPose {
            left: aim(&head, true, &target, miss[0], zoom[0]),
            right: aim(&head, false, &target, miss[1], zoom[1]),
        };
        let mut renderer = Renderer::new(&scene, head, 7).unwrap();
        let mut frame = StereoFrame::new(640, 480);
        renderer.render(
            &[ExposureSample {
                object: target,
                pose,
            }],
            k as u64,
            &mut frame,
        );
        let mut p = pipeline();
        let report = p.process(&frame, None).unwrap();
        let real = report
            .measurement
            .unwrap_or_else(|| panic!("case {k}: lost ({:?})", report.lost));
        // The stages' own measurement, on the rectified pair.
        let m = p.state().measurement.expect("measured");
        let made = p.made_images().expect("rectify made the images");
        let rect = p.state().rectification.expect("rectified");

        // The target's rows agree in the rectified images, and its centroids sit where the
        // rectified projections put its centre (up to a sphere's centroid offset).
        let right_px = m.right_px.expect("matched");
        assert!(
            (m.left_px.y - right_px.y).abs() < 0.5,
            "case {k}: rows {} and {}",
            m.left_px.y,
            right_px.y
        );
        let l = vision::rectify::project(&rect.p_left, &target).unwrap();
        let r = vision::rectify::project(&rect.p_right, &target).unwrap();
        assert!(
            (l.y - r.y).abs() < 1e-9,
            "case {k}: truth rows {} {}",
            l.y,
            r.y
        );
        assert!(
            (m.left_px - l).norm() < 1.0,
            "case {k}: left {:?} vs {l:?}",
            m.left_px
        );

        // Depth within the disparity-quantisation bound: dZ = Z^2 dd / (f B), dd = 0.5 px.
        let f = rect.k[(0, 0)];
        assert_eq!(made.pose.zoom, f / intrinsics().focal_wide_px);
        let p_cam = m.position_m.expect("triangulated");
        let eyes = frame.eyes.unwrap();
        let centre_left = eyes[0].centre;
        let world = Point3::from(rect.r.transpose() * p_cam.coords + centre_left.coords);
        let z = (rect.r * (target - centre_left)).z;
        let bound = z * z * 0.5 / (f * BASELINE_M);
        assert!(
            (p_cam.z - z).abs() <= bound,
            "case {k}: depth {} vs {z} (bound {bound})",
            p_cam.z
        );
        assert!(
            (world - target).norm() <= bound + 0.01,
            "case {k}: {world:?} vs {target:?}"
        );

        // What the pipeline reports is in the real images and the real left camera: each
        // image position where that camera sees the target, the same world point.
        let k_real = intrinsics();
        for (eye, px) in [(0, real.left_px), (1, real.right_px.expect("matched"))] {
            let truth = eyes[eye].project(&k_real, &target).unwrap();
            assert!(
                (px - truth).norm() < 1.0,
                "case {k}: camera {eye} at {px:?}, the target at {truth:?}"
            );
        }
        let in_left = real.position_m.expect("triangulated");
        let world_real = eyes[0].centre + eyes[0].camera_to_world * in_left.coords;
        assert!(
            (world_real - world).norm() < 1e-9,
            "case {k}: {world_real:?} vs {world:?}"
        );
        assert_eq!(real.disparity_px, m.disparity_px);
    }
}

#[test]
fn a_frame_without_camera_poses_is_refused_by_name() {
    let mut p = pipeline();
    let mut frame = StereoFrame::new(640, 480);
    frame.pose.zoom = 1.0;
    let err = p.process(&frame, None).unwrap_err().to_string();
    assert!(
        err.contains("rectify needs a source that knows them"),
        "{err}"
    );
}
