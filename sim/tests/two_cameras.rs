//! Heads whose two cameras move apart (issue 23): `[head] kind = "independent"` with its
//! `[cameras.*]` tables, each camera's own loop, the depth of the rectified pair against the
//! rendered truth, and the summary's per-camera figures. Every run here has a fixed latency,
//! so nothing depends on the machine's speed.

use sim::engine::{FrameRecord, Loop, Observer, StepRecord};
use sim::metrics::summarize;
use sim::scenario::{Override, Scenario, ScenarioError};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::{Path, PathBuf};
use vision::camera::Eye;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn load(path: &str, sets: &[&str]) -> Result<Scenario, ScenarioError> {
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::load(&repo(path), &overrides)
}

/// Keeps every logged step and every frame record.
#[derive(Default)]
struct Records {
    steps: Vec<StepRecord>,
    frames: Vec<FrameRecord>,
}

impl Observer for Records {
    fn step(&mut self, r: &StepRecord) -> Result<(), SimError> {
        self.steps.push(*r);
        Ok(())
    }
    fn reads_frames(&self) -> bool {
        false
    }
    fn frame(&mut self, r: &FrameRecord, _: &dyn MeasurementSource) -> Result<(), SimError> {
        self.frames.push(r.clone());
        Ok(())
    }
}

/// `evi_d70_pair.toml` as shipped (4 s, fixed 80 ms latency): the rendered pair, rectified from
/// the two poses every frame, gives the depth of the ball within the disparity-quantisation
/// bound `Z^2 * 0.5 px / (f B)` once the cameras are on it (and its centre in the world within
/// that distance), and both cameras' loops are stable
/// with their own errors in the summary.
#[test]
fn a_pair_of_ptz_cameras_tracks_the_ball_and_measures_its_depth_within_the_bound() {
    let scenario = load("scenarios/evi_d70_pair.toml", &[]).unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let (outcome, Records { frames, .. }) =
        Loop::with_observer(scenario.clone(), source, Records::default())
            .unwrap()
            .run()
            .unwrap();
    let k = scenario.camera.rig.intrinsics;
    let baseline_m = 0.3;
    // The acquisition slew (the first 0.3 s, both cameras turning at up to 100 deg/s) blurs
    // the ball by pixels; from then on the cameras follow it.
    let tracking: Vec<&FrameRecord> = frames
        .iter()
        .filter(|f| f.t_capture_s >= 0.3 && f.depth_m.is_finite())
        .collect();
    assert!(
        tracking.len() >= 40,
        "{} frames with a depth",
        tracking.len()
    );
    for f in &tracking {
        let [left, right] = f.cameras.expect("per-camera records");
        let focal = 0.5 * (k.focal_px(left.pose.zoom) + k.focal_px(right.pose.zoom));
        let z = f.truth.depth_m;
        let bound = z * z * 0.5 / (focal * baseline_m);
        assert!(
            (f.depth_m - z).abs() <= bound,
            "frame {}: depth {} m, truth {z} m, bound {bound} m",
            f.frame,
            f.depth_m
        );
        // Triangulated in the world: off the ball's centre by about the depth error (the
        // lateral error, a fraction of a pixel at Z / f, is far smaller; measured <= 0.44 b).
        let off_m = (f.target_world_m - f.object_world_m).norm();
        assert!(off_m <= bound, "frame {}: {off_m} m from the ball", f.frame);
    }
    let summary = summarize(&scenario, &outcome);
    let cameras = summary.cameras.as_ref().expect("per-camera summary");
    for (name, c) in [("left", &cameras.left), ("right", &cameras.right)] {
        assert!(c.stable, "{name}: {:?}", c.stability);
        assert!(
            c.rms_error_deg.is_finite() && c.rms_error_deg < 6.0,
            "{name}: rms {}",
            c.rms_error_deg
        );
    }
    assert!(summary.stable);
    let depth = summary.depth_error.expect("depth error");
    assert!(depth.frames >= 45, "{depth:?}");
    assert!(depth.rms_m.unwrap() < 0.1, "{depth:?}");
    // The largest error over its frame's bound `Z^2 * 0.5 px / (f B)` (2.37 here, from the
    // first frames, before the cameras are on the ball): a finite multiple of the bound.
    let over = depth.max_over_bound.expect("errors over their bounds");
    assert!(over > 0.5 && over < 5.0, "{depth:?}");
    // The two cameras' errors are their own: the right camera looks from 0.3 m further right.
    assert_ne!(cameras.left.rms_error_deg, cameras.right.rms_error_deg);
}

/// Every frame of a two-camera run has each camera's part, a dropped frame too (it shows the
/// last processed one: the poses and the truth, no measurement), and every logged step that
/// has a measurement in use carries each camera's own pixel error of it. (80 ms of latency
/// with one worker at 25 fps: every other frame is dropped.)
#[test]
fn every_frame_and_logged_step_of_a_pair_has_each_cameras_part() {
    let scenario = load(
        "scenarios/evi_d70_pair.toml",
        &["camera.model=ideal", "vision.stages=[]", "duration_s=2"],
    )
    .unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let (_, Records { steps, frames }) = Loop::with_observer(scenario, source, Records::default())
        .unwrap()
        .run()
        .unwrap();
    let dropped = frames.iter().filter(|f| f.dropped).count();
    assert!(
        dropped >= 20 && dropped < frames.len(),
        "{dropped} of {}",
        frames.len()
    );
    for f in &frames {
        let cameras = f
            .cameras
            .unwrap_or_else(|| panic!("frame {}: no per-camera part", f.frame));
        for c in cameras {
            assert!(
                c.truth_err_x_px.is_finite() && c.pose.zoom >= 1.0,
                "frame {}",
                f.frame
            );
            let measured = c.err_x_px.is_finite() && c.err_y_px.is_finite();
            assert_eq!(
                measured, f.found,
                "frame {} (dropped: {})",
                f.frame, f.dropped
            );
        }
    }
    let in_use: Vec<&StepRecord> = steps.iter().filter(|s| s.measurement_ok).collect();
    assert!(
        in_use.len() > steps.len() / 2,
        "{} of {}",
        in_use.len(),
        steps.len()
    );
    for s in in_use {
        let cameras = s.cameras.expect("per-camera steps");
        assert!(
            cameras
                .iter()
                .all(|c| c.err_x_px.is_finite() && c.err_y_px.is_finite()),
            "t = {} s: {cameras:?}",
            s.t_s
        );
    }
}

/// Each camera's law centres the target in its own image: with the ideal camera and a target
/// at rest, both optical axes end on the target (the cameras converge on it).
#[test]
fn each_camera_of_an_independent_head_centres_a_still_target_in_its_own_image() {
    let scenario = load(
        "scenarios/evi_d70_pair.toml",
        &[
            "camera.model=ideal",
            "vision.stages=[]",
            "duration_s=6",
            "object.trajectory.kind=static",
            "object.trajectory.position_m=[0.8, 3.0, 1.5]",
        ],
    )
    .unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let mut lp = Loop::new(scenario.clone(), source).unwrap();
    lp.run_until(6.0).unwrap();
    let target = nalgebra::Point3::new(0.8, 3.0, 1.5);
    let eyes = lp.head().eyes(&lp.pair_pose());
    for (eye, e) in [Eye::Left, Eye::Right].into_iter().zip(eyes) {
        let to = (target - e.centre).normalize();
        let off = e.gaze().cross(&to).norm();
        assert!(off < 1e-3, "{eye:?} camera off the target by {off} rad");
        // (the two look along different directions: they converge)
        let pose = lp.camera_axes(eye)[0].position();
        assert!(pose.is_finite());
    }
    let pans = [Eye::Left, Eye::Right].map(|e| lp.camera_axes(e)[0].position());
    assert!(
        pans[0] > pans[1] + 0.05,
        "the left camera turns further right: {pans:?}"
    );
}

#[test]
fn a_cameras_axis_table_lists_only_what_differs_from_the_shared_one() {
    let s = load(
        "scenarios/evi_d70_pair.toml",
        &[
            "cameras.right.axes.pan.kc=7.5",
            "cameras.right.axes.tilt.drive=dc_motor",
            "cameras.right.axes.tilt.dc_motor={ r_ohm = 2.0, l_h = 0.001, kt_nm_a = 0.05, ke_v_s_rad = 0.05, j_kg_m2 = 1e-5, b_nm_s_rad = 1e-5, gear_ratio = 100.0 }",
            "axes.zoom.rate_max=5",
        ],
    )
    .unwrap();
    let units = s.layout.units();
    assert_eq!(units.len(), 2);
    let (left, right) = (&units[0].axes, &units[1].axes);
    assert_eq!(left.pan.kc, 4.0, "inherited");
    assert_eq!(right.pan.kc, 7.5, "the camera's own");
    assert_eq!(right.pan.tc_s, left.pan.tc_s, "the rest inherited");
    assert!(
        matches!(right.tilt.drive, sim::model::Drive::DcMotor(_)),
        "a camera that changes drive does not inherit the shared drive's km and tm_s"
    );
    assert!(matches!(left.tilt.drive, sim::model::Drive::Pt1 { .. }));
    assert_eq!(left.zoom.rate_max, 5.0, "a --set of [axes.*] reaches both");
    assert_eq!(right.zoom.rate_max, 5.0);
}

fn refusal(sets: &[&str]) -> String {
    match load("scenarios/evi_d70_pair.toml", sets) {
        Ok(_) => panic!("{sets:?} accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_head_that_does_not_fit_its_cameras_tables_is_refused_by_key() {
    let m = refusal(&["head.kind=shared"]);
    assert!(
        m.contains("cameras") && m.contains("head.kind = \"independent\""),
        "{m}"
    );
    let m = load("scenarios/paper_step.toml", &["head.kind=independent"])
        .unwrap_err()
        .to_string();
    assert!(m.contains("cameras") && m.contains("is required"), "{m}");
    let m = refusal(&["cameras.right.position_m=[-0.15, 0.0, 1.2]"]);
    assert!(
        m.contains("cameras.right.position_m") && m.contains("no baseline"),
        "{m}"
    );
    let m = refusal(&["cameras.left.yaw_deg=nan"]);
    assert!(m.contains("cameras.left.yaw_deg"), "{m}");
    let m = refusal(&["cameras.left.axes.pan.kc=-1"]);
    assert!(m.contains("cameras.left.axes.pan.kc"), "{m}");
    let m = refusal(&["cameras.left.lens=1"]);
    assert!(m.contains("lens"), "{m}");
    let m = refusal(&["cameras.right.pose_error.yaw_deg=20"]);
    assert!(
        m.contains("cameras.right.pose_error.yaw_deg") && m.contains("[-10, 10]"),
        "{m}"
    );
    let m = refusal(&["cameras.left.pose_error.encoder_step_deg=-0.1"]);
    assert!(
        m.contains("cameras.left.pose_error.encoder_step_deg"),
        "{m}"
    );
    let m = refusal(&["cameras.left.pose_error.position_m=[2.0, 0.0, 0.0]"]);
    assert!(m.contains("cameras.left.pose_error.position_m"), "{m}");
    let m = refusal(&["vision.stages=[{ kind = \"segment\" }]"]);
    assert!(m.contains("vision.stages") && m.contains("rectify"), "{m}");
}

#[test]
fn a_law_given_in_code_must_come_one_per_camera() {
    let scenario = load(
        "scenarios/evi_d70_pair.toml",
        &["camera.model=ideal", "vision.stages=[]"],
    )
    .unwrap();
    let law = scenario
        .build_law(&sim::control::LawRegistry::builtin())
        .unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let e = Loop::builder(scenario, source)
        .law(law)
        .build()
        .err()
        .expect("one law for two cameras");
    assert!(
        matches!(
            e,
            SimError::LawCount {
                given: 1,
                cameras: 2
            }
        ),
        "{e}"
    );
}

/// A calibration error in one camera's yaw becomes depth error as the disparity shift says:
/// the believed ray turns by `d_psi`, the disparity moves by `f d_psi`, so `Z' = Z / (1 - Z
/// d_psi / B)`, to first order `dZ ~ Z^2 d_psi / B` (larger depth for a right camera believed
/// turned further right). Ideal camera (no rendering noise): the mean error over the frames
/// agrees with that at the frames' true depths to 3 % (what is left: the rays are not exactly
/// on the rectified baseline's plane, and the zoom law moves the focal length).
#[test]
fn a_yaw_calibration_error_makes_the_depth_error_of_the_first_order_bound() {
    let yaw_deg = 0.2;
    let scenario = load(
        "scenarios/evi_d70_pair.toml",
        &[
            "camera.model=ideal",
            "vision.stages=[]",
            &format!("cameras.right.pose_error.yaw_deg={yaw_deg}"),
        ],
    )
    .unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let (outcome, Records { frames, .. }) =
        Loop::with_observer(scenario.clone(), source, Records::default())
            .unwrap()
            .run()
            .unwrap();
    let d_psi = f64::to_radians(yaw_deg);
    let (mut measured, mut predicted, mut n) = (0.0, 0.0, 0.0);
    for f in frames.iter().filter(|f| f.depth_m.is_finite()) {
        let z = f.truth.depth_m;
        measured += f.depth_m - z;
        predicted += z / (1.0 - z * d_psi / 0.3) - z;
        n += 1.0;
    }
    assert!(n >= 45.0);
    let (measured, predicted) = (measured / n, predicted / n);
    assert!(
        (measured - predicted).abs() <= 0.03 * predicted,
        "mean depth error {measured} m, from the disparity shift {predicted} m"
    );
    let summary = summarize(&scenario, &outcome);
    let d = summary.depth_error.unwrap();
    assert!((d.mean_m.unwrap() - measured).abs() < 1e-12);
}

/// Encoders that read in whole steps are believed, not rendered: the loop runs as without them
/// (each camera's law sees the error in its own image, which a believed pose only takes through
/// a homography and back: equal to 1e-12), the depth error grows.
#[test]
fn encoder_steps_change_the_depth_not_the_tracking() {
    let run = |step: f64| {
        let sets = [
            "camera.model=ideal".to_string(),
            "vision.stages=[]".to_string(),
            "outer.zoom.mode=off".to_string(),
            format!("cameras.left.pose_error.encoder_step_deg={step}"),
            format!("cameras.right.pose_error.encoder_step_deg={step}"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let scenario = load("scenarios/evi_d70_pair.toml", &sets).unwrap();
        let source = sim::make_source(&scenario).unwrap();
        let (outcome, _) = Loop::new(scenario.clone(), source)
            .unwrap()
            .run()
            .map(|o| (o, ()))
            .unwrap()
            .0;
        summarize(&scenario, &outcome)
    };
    let exact = run(0.0);
    let stepped = run(0.5);
    let rel = (exact.rms_error_deg - stepped.rms_error_deg).abs() / exact.rms_error_deg;
    assert!(
        rel < 1e-12,
        "{} vs {}",
        exact.rms_error_deg,
        stepped.rms_error_deg
    );
    let (e, s) = (exact.depth_error.unwrap(), stepped.depth_error.unwrap());
    assert!(s.rms_m.unwrap() > 10.0 * e.rms_m.unwrap(), "{e:?} vs {s:?}");
}

/// `vergence_head.toml` as shipped (8 s, rendered room, fixed 80 ms latency): from 3 s on, the
/// version law keeps the drifting ball in the cyclopean image centre and the vergence law
/// keeps both optical axes on it, each passing within 1 cm of the ball's centre (the distance
/// from the ball's centre to the camera's optical axis, exactly).
#[test]
fn a_vergence_head_fixates_a_drifting_ball_with_both_optical_axes_within_1_cm() {
    let scenario = load("scenarios/vergence_head.toml", &[]).unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let head = scenario.head();
    let (outcome, records) = Loop::with_observer(scenario.clone(), source, Records::default())
        .unwrap()
        .run()
        .unwrap();
    let mut worst = [0.0f64; 2];
    for r in records.steps.iter().filter(|r| r.t_s >= 3.0) {
        let [l, rr] = r.cameras.expect("a vergence head logs each camera");
        let at = |c: &sim::engine::CameraStep| vision::camera::HeadPose {
            pan: c.pan_rad,
            tilt: c.tilt_rad,
            zoom: c.zoom,
        };
        let pose = vision::head::PairPose {
            left: at(&l),
            right: at(&rr),
        };
        assert_eq!(pose.left.tilt, pose.right.tilt, "one tilt for both");
        let object = scenario.object.trajectory.position(r.t_s);
        for (i, e) in head.eyes(&pose).iter().enumerate() {
            let off_m = e.gaze().cross(&(object - e.centre)).norm();
            worst[i] = worst[i].max(off_m);
        }
    }
    assert!(
        worst.iter().all(|w| *w < 0.01),
        "optical axes off the ball by {worst:?} m"
    );
    let summary = summarize(&scenario, &outcome);
    let cameras = summary.cameras.expect("per-camera figures");
    assert!(cameras.left.stable && cameras.right.stable && summary.stable);
    assert!(summary.vergence_depth_error.is_some());
}

/// The depth from the vergence angle (the fixation point's depth in the left camera) against
/// the rectified pair's stereo depth, on the same frames of the run above from 3 s on. The
/// stereo depth is within its disparity-quantisation bound `b = Z^2 * 0.5 px / (f B)` of the
/// truth; the vergence depth is off the truth by what the vergence has not yet removed, the
/// true disparity `d` of the real images at the capture (`Z^2 d / (f B) = 2 b d`, first
/// order), so the two agree within `b (1 + 2 |d|)`. Measured (seeds 11, 1, 2, 3): at most
/// 0.98 b, median 0.1 b.
#[test]
fn vergence_depth_agrees_with_the_rectified_pairs_depth_within_the_bound() {
    let scenario = load("scenarios/vergence_head.toml", &[]).unwrap();
    let source = sim::make_source(&scenario).unwrap();
    let (_, records) = Loop::with_observer(scenario.clone(), source, Records::default())
        .unwrap()
        .run()
        .unwrap();
    let k = scenario.camera.rig.intrinsics;
    let baseline_m = scenario.camera.rig.baseline_m;
    let mut compared = 0;
    for f in records.frames.iter().filter(|f| f.t_capture_s >= 3.0) {
        if !f.depth_m.is_finite() {
            continue;
        }
        let [l, r] = f
            .cameras
            .expect("a vergence head's frames list each camera");
        let z = f.truth.depth_m;
        let bound = z * z * 0.5 / (k.focal_px(l.pose.zoom) * baseline_m);
        let d_px = l.truth_err_x_px - r.truth_err_x_px;
        let vergence = f.vergence_depth_m.expect("a vergence head's depth");
        assert!(
            (f.depth_m - z).abs() <= bound,
            "frame {}: stereo depth {} vs truth {z} (bound {bound})",
            f.frame,
            f.depth_m
        );
        assert!(
            (vergence - f.depth_m).abs() <= bound * (1.0 + 2.0 * d_px.abs()),
            "frame {}: vergence depth {vergence} vs stereo {} (bound {bound}, d {d_px} px)",
            f.frame,
            f.depth_m
        );
        compared += 1;
    }
    assert!(compared > 50, "{compared} frames compared");
}

#[test]
fn a_vergence_head_takes_no_cameras_tables() {
    let m = refusal(&["head.kind=vergence"]);
    assert!(m.contains("`cameras`") && m.contains("vergence"), "{m}");
}

/// One element of an array value can be set (`position_m[0]`, so that a Monte Carlo batch
/// draws a mount's or a calibration's coordinate); an index past the end, or into a value that
/// is not an array in the file, is refused by name.
#[test]
fn one_element_of_a_mounts_position_can_be_set() {
    let s = load(
        "scenarios/evi_d70_pair.toml",
        &[
            "cameras.right.position_m[0]=0.25",
            "cameras.right.pose_error.position_m[2]=0.001",
        ],
    )
    .unwrap();
    let sim::model::HeadLayout::Independent(units) = &s.layout else {
        panic!("an independent head");
    };
    assert_eq!(
        units[1].mount.position,
        nalgebra::Point3::new(0.25, 0.0, 1.2)
    );
    assert_eq!(units[1].pose_error.position_m.z, 0.001);
    let m = refusal(&["cameras.right.position_m[3]=1"]);
    assert!(m.contains("`position_m` has 3 elements; index 3"), "{m}");
    let m = refusal(&["outer.kp[0]=1"]);
    assert!(m.contains("`outer.kp` is not an array"), "{m}");
}

/// A vergence head's `[head.pose_error]`: a calibration error of the whole bar turns (or moves)
/// both cameras alike, so the believed pair is the true one moved rigidly and the depth in the
/// left camera is unchanged (to rounding); encoders that read the pans in steps change the
/// believed vergence angle, so the depth error grows while the tracking, driven by the images,
/// changes only by what the believed rectification moves: a matcher along rows puts the right
/// image's point on the left one's row of the believed rectified pair, which moves the right
/// image's row by the residual vertical disparity and the version law averages that into the
/// tilt (measured 1.8e-7 of the RMS error; asserted below 1e-5) (ideal camera).
#[test]
fn a_vergence_bars_pose_error_moves_depth_only_through_its_vergence() {
    let run = |extra: &[&str]| {
        let mut sets = vec!["camera.model=ideal", "vision.stages=[]", "duration_s=4"];
        sets.extend_from_slice(extra);
        let scenario = load("scenarios/vergence_head.toml", &sets).unwrap();
        let source = sim::make_source(&scenario).unwrap();
        let (outcome, _) = Loop::new(scenario.clone(), source).unwrap().run().unwrap();
        summarize(&scenario, &outcome)
    };
    let exact = run(&[]);
    let turned = run(&[
        "head.pose_error.yaw_deg=2.0",
        "head.pose_error.pitch_deg=-1.0",
        "head.pose_error.position_m=[0.05, 0.0, 0.02]",
    ]);
    let stepped = run(&["head.pose_error.encoder_step_deg=0.2"]);
    let rms = |s: &sim::metrics::Summary| s.depth_error.unwrap().rms_m.unwrap();
    assert!(
        (rms(&turned) - rms(&exact)).abs() < 1e-9,
        "{} vs {}",
        rms(&turned),
        rms(&exact)
    );
    assert_eq!(turned.rms_error_deg, exact.rms_error_deg);
    let rel = (stepped.rms_error_deg - exact.rms_error_deg).abs() / exact.rms_error_deg;
    assert!(
        rel < 1e-5,
        "{} vs {}",
        stepped.rms_error_deg,
        exact.rms_error_deg
    );
    assert!(
        rms(&stepped) > 10.0 * rms(&exact),
        "{} vs {}",
        rms(&stepped),
        rms(&exact)
    );
    let m = refusal(&["head.pose_error.yaw_deg=1"]);
    assert!(
        m.contains("head.pose_error") && m.contains("vergence"),
        "{m}"
    );
}
