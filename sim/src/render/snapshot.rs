//! One rendered frame of a closed-loop run: run the scenario to time `T`, then render what the
//! head sees at `T` (`avsim render`).

use super::{ExposureSample, GroundTruth, Renderer};
use crate::engine::{Recorder, StepRecord};
use crate::scenario::Scenario;
use crate::SimError;
use vision::camera::HeadPose;
use vision::frame::StereoFrame;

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
}

/// Keeps the head pose of every physics step.
#[derive(Default)]
struct PoseLog {
    t_s: Vec<f64>,
    poses: Vec<HeadPose>,
}

impl Recorder for PoseLog {
    fn step(&mut self, r: &StepRecord) -> Result<(), SimError> {
        self.t_s.push(r.t_s);
        self.poses.push(HeadPose {
            pan: r.pan_rad,
            tilt: r.tilt_rad,
            zoom: r.zoom,
        });
        Ok(())
    }
}

impl PoseLog {
    /// Pose of the last step at or before `t` (the first one before the run starts).
    fn at(&self, t: f64) -> HeadPose {
        let i = self.t_s.partition_point(|&s| s <= t + 1e-12);
        self.poses[i.saturating_sub(1).min(self.poses.len() - 1)]
    }
}

/// Runs `scenario` in closed loop (with its own measurement source) up to `t_s`, then renders
/// the scene at `t_s` with the scenario's camera, scene and seed. `t_s` must lie in
/// `[0, duration_s]`.
pub fn run_and_render(scenario: &Scenario, t_s: f64) -> Result<Snapshot, SimError> {
    if !(0.0..=scenario.duration_s).contains(&t_s) {
        return Err(SimError::Config(format!(
            "--at must be within the run, 0..={} s, got {t_s}",
            scenario.duration_s
        )));
    }
    let mut run = scenario.clone();
    run.duration_s = t_s;
    run.log.every_n_steps = 1;
    let mut source = crate::make_source(&run)?;
    let mut log = PoseLog::default();
    crate::engine::run(&run, source.as_mut(), &mut log)?;

    let mut rig = scenario.camera.rig;
    rig.head_position = scenario.head_position_m;
    let mut renderer = Renderer::new(&scenario.scene, rig, scenario.seed)?;
    let samples: Vec<ExposureSample> = scenario
        .scene
        .sensor
        .sample_times(t_s)
        .map(|t| ExposureSample {
            object: scenario.object.trajectory.position(t.max(0.0)),
            pose: log.at(t),
        })
        .collect();
    let frame_index = (t_s / scenario.camera.frame_period_s() + 1e-9).floor() as u64;
    let k = rig.intrinsics;
    let mut frame = StereoFrame::new(k.width, k.height);
    let truth = renderer.render(&samples, frame_index, &mut frame);
    frame.t_capture_s = t_s;
    Ok(Snapshot {
        t_s,
        frame_index,
        frame,
        truth,
    })
}

impl Snapshot {
    /// Writes `left.png`, `right.png` and `side_by_side.png` (truth marked unless `marks` is
    /// false: centre cross green, centroid ring magenta) and `truth.json` into `dir`, creating
    /// it; returns the files written.
    pub fn write(
        &self,
        dir: &std::path::Path,
        marks: bool,
    ) -> Result<Vec<std::path::PathBuf>, SimError> {
        let io = |path: &std::path::Path, e: std::io::Error| SimError::Io {
            path: path.to_path_buf(),
            source: e,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let (left, right) = if marks {
            super::annotate::marked(&self.frame, &self.truth)
        } else {
            (self.frame.left.clone(), self.frame.right.clone())
        };
        let both = super::annotate::side_by_side(&left, &right);
        let mut written = Vec::new();
        for (name, img) in [
            ("left.png", &left),
            ("right.png", &right),
            ("side_by_side.png", &both),
        ] {
            let path = dir.join(name);
            img.save(&path)
                .map_err(|e| io(&path, std::io::Error::other(e)))?;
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
        });
        let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
        std::fs::write(&path, text).map_err(|e| io(&path, e))?;
        written.push(path);
        Ok(written)
    }
}
