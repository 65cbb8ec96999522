//! One rendered frame of a closed-loop run: step the scenario's [`Loop`] to time `T`, then
//! render what the head sees at `T` (`avsim render`). The renderer itself never runs the loop.

use crate::engine::Loop;
use crate::render::{ExposureSample, GroundTruth, Renderer};
use crate::scenario::Scenario;
use crate::SimError;
use vision::camera::Intrinsics;
use vision::frame::StereoFrame;
use vision::rectify::PinholeCamera;
use vision::stages::rectify::{rectification_of, warp_frame};

/// The frame at one instant of a run, with its truth.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The instant, s.
    pub t_s: f64,
    /// Index of the camera frame at or just before `t_s` (it seeds the sensor noise, so a
    /// snapshot on a frame tick is the frame the loop saw with `camera.model = "rendered"`).
    pub frame_index: u64,
    pub frame: StereoFrame,
    pub truth: GroundTruth,
    /// The cameras' intrinsics at zoom 1 (for their `K`).
    pub intrinsics: Intrinsics,
}

pub use crate::error::OutsideRun;

pub use crate::model::camera::{MAX_SNAPSHOT_BYTES, SNAPSHOT_BYTES_PER_PIXEL};

/// Refuses a camera whose snapshot would take more than [`MAX_SNAPSHOT_BYTES`], before
/// anything is allocated (an input error naming the keys).
pub fn check_snapshot_size(scenario: &Scenario) -> Result<(), SimError> {
    let k = &scenario.camera.rig.intrinsics;
    let bytes = u64::from(k.width) * u64::from(k.height) * SNAPSHOT_BYTES_PER_PIXEL;
    if bytes <= MAX_SNAPSHOT_BYTES {
        return Ok(());
    }
    Err(SimError::SnapshotTooLarge {
        width: k.width,
        height: k.height,
        bytes,
    })
}

/// Runs `scenario` in closed loop (with its own measurement source) up to `t_s`, then renders
/// the scene at `t_s` with the scenario's camera, scene and seed from the loop's own pose
/// history. `t_s` must lie in `[0, duration_s]`.
pub fn run_and_render(scenario: &Scenario, t_s: f64) -> Result<Snapshot, SimError> {
    run_and_render_with_laws(scenario, Vec::new(), t_s)
}

/// As [`run_and_render`] with the pan/tilt laws given (of a kind registered elsewhere), as
/// many as the head runs ([`crate::engine::LoopBuilder::law`]; none: the scenario's own).
pub fn run_and_render_with_laws(
    scenario: &Scenario,
    laws: Vec<Box<dyn crate::control::Law>>,
    t_s: f64,
) -> Result<Snapshot, SimError> {
    if !(0.0..=scenario.duration_s).contains(&t_s) {
        return Err(OutsideRun {
            t_s,
            duration_s: scenario.duration_s,
        }
        .into());
    }
    check_snapshot_size(scenario)?;
    // The loop keeps the poses the exposure looks back on: the scene's, whatever the camera.
    let source = crate::make_source(scenario)?;
    let sensor = scenario.scene.sensor;
    // (an ideal camera does not look back, but the snapshot renders the scene's exposure)
    let lookback_s = sensor.sample_times(0.0).fold(0.0_f64, |m, t| m.max(-t));
    let source = Box::new(crate::source::WithLookback::new(source, lookback_s));
    let builder = laws
        .into_iter()
        .fold(Loop::builder(scenario.clone(), source), |b, law| b.law(law));
    let mut lp = builder.build()?;
    lp.run_until(t_s)?;

    let mut renderer = Renderer::new(&scenario.scene, scenario.head(), scenario.seed)?;
    let samples: Vec<ExposureSample> = sensor
        .sample_times(t_s)
        .map(|t| ExposureSample {
            object: scenario.object.trajectory.position(t.max(0.0)),
            pose: lp.pair_pose_at(t),
        })
        .collect();
    let frame_index = (t_s / scenario.camera.frame_period_s() + 1e-9).floor() as u64;
    let k = scenario.camera.rig.intrinsics;
    let mut frame = StereoFrame::new(k.width, k.height);
    let truth = renderer.render(&samples, frame_index, &mut frame);
    frame.t_capture_s = t_s;
    Ok(Snapshot {
        t_s,
        frame_index,
        frame,
        truth,
        intrinsics: k,
    })
}

impl Snapshot {
    /// Both cameras as `K`, `R`, `t` at the frame (world -> camera, `x_cam = R X + t`).
    fn cameras(&self) -> Option<[PinholeCamera; 2]> {
        self.frame
            .eyes
            .map(|eyes| eyes.map(|e| e.pinhole(&self.intrinsics)))
    }

    /// Writes `left.png`, `right.png` and `side_by_side.png` (truth marked unless `marks` is
    /// false: centre cross green, centroid ring magenta), the rectified pair
    /// `rectified_left.png` and `rectified_right.png` (unmarked; a shared head's rig is
    /// rectified already, so they are its images up to interpolation) and `truth.json` into
    /// `dir`, creating it; returns the files written.
    pub fn write(
        &self,
        dir: &std::path::Path,
        marks: bool,
    ) -> Result<Vec<std::path::PathBuf>, SimError> {
        crate::atomic::create_dir_all(dir)?;
        let (left, right) = if marks {
            crate::render::annotate::marked(&self.frame, &self.truth)
        } else {
            (self.frame.left.clone(), self.frame.right.clone())
        };
        let both = crate::render::annotate::side_by_side(&left, &right);
        let mut written = Vec::new();
        let rectified = rectification_of(&self.frame, &self.intrinsics).ok();
        let mut rectified_frame = StereoFrame::new(0, 0);
        if let Some(pair) = &rectified {
            warp_frame(
                &self.frame,
                pair,
                self.intrinsics.focal_wide_px,
                &mut rectified_frame,
            );
        }
        let mut images = vec![
            ("left.png", &left),
            ("right.png", &right),
            ("side_by_side.png", &both),
        ];
        if rectified.is_some() {
            images.extend([
                ("rectified_left.png", &rectified_frame.left),
                ("rectified_right.png", &rectified_frame.right),
            ]);
        }
        for (name, img) in images {
            let path = dir.join(name);
            let mut png = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .map_err(|e| SimError::Io {
                    path: path.clone(),
                    source: std::io::Error::other(e),
                })?;
            crate::atomic::write(&path, png)?;
            written.push(path);
        }
        let path = dir.join("truth.json");
        let json = serde_json::json!({
            "t_s": self.t_s,
            "frame_index": self.frame_index,
            "pose": {
                "pan_rad": self.frame.pose.pan,
                "tilt_rad": self.frame.pose.tilt,
                "zoom": self.frame.pose.zoom,
            },
            "truth": self.truth,
            "cameras": self.cameras().map(|[l, r]| serde_json::json!({
                "left": camera_json(&l),
                "right": camera_json(&r),
            })),
            "rectified": rectified.map(|p| serde_json::json!({
                "P_left": rows(&p.p_left),
                "P_right": rows(&p.p_right),
            })),
        });
        crate::atomic::write_json(&path, &json)?;
        written.push(path);
        Ok(written)
    }
}

/// `{K, R, t}` of one camera, matrices as row-major nested lists.
fn camera_json(c: &PinholeCamera) -> serde_json::Value {
    serde_json::json!({
        "K": rows(&c.k),
        "R": rows(&c.r),
        "t": [c.t.x, c.t.y, c.t.z],
    })
}

/// A matrix as a list of its rows.
fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Vec<[f64; C]> {
    (0..R).map(|i| std::array::from_fn(|j| m[(i, j)])).collect()
}
