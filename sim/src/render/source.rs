//! `camera.model = "rendered"`: a measurement source that renders every frame the loop captures.
//!
//! **Stand-in measurement.** Until the vision pipeline lands (its own issue), the target is
//! measured by the renderer's *ground-truth* disk centroids, not by image processing: the
//! rendered images exist (and cost their time), but nothing is segmented in them. What this
//! already adds over the ideal camera is the centroid's true off-axis bias, occlusion by
//! distractors, the disk leaving the image, and motion blur in the truth. The source's name,
//! `rendered+truth-centroid`, says so in every report.

use super::{
    ExposureSample, EyeTruth, GroundTruth, RenderError, Renderer, SceneConfig, SensorConfig,
};
use crate::source::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::SimError;
use vision::camera::StereoRig;
use vision::frame::StereoFrame;
use vision::measurement::Measurement;

/// Renders each captured frame and measures the target by the ground-truth centroids.
pub struct RenderedCamera {
    renderer: Renderer,
    sensor: SensorConfig,
    rig: StereoRig,
    frame: StereoFrame,
    truth: Option<GroundTruth>,
    samples: Vec<ExposureSample>,
}

/// More than this fraction of the disk hidden by distractors counts as losing the target.
pub const MAX_OCCLUDED_FRACTION: f64 = 0.5;

impl RenderedCamera {
    /// A rendered camera on `rig` (head position included) seeing `scene`; `seed` drives the
    /// sensor noise.
    pub fn new(scene: &SceneConfig, rig: StereoRig, seed: u64) -> Result<Self, RenderError> {
        let renderer = Renderer::new(scene, rig, seed)?;
        let k = rig.intrinsics;
        Ok(Self {
            renderer,
            sensor: scene.sensor,
            rig,
            frame: StereoFrame::new(k.width, k.height),
            truth: None,
            samples: Vec::with_capacity(scene.sensor.blur_samples as usize),
        })
    }

    /// The last frame rendered and its ground truth.
    pub fn last_frame(&self) -> Option<(&StereoFrame, &GroundTruth)> {
        self.truth.as_ref().map(|t| (&self.frame, t))
    }

    /// The stand-in measurement: both disks' true centroids, when the target is visible in
    /// both images (centroid inside the image, at most [`MAX_OCCLUDED_FRACTION`] hidden).
    fn measure(&self, truth: &GroundTruth, zoom: f64) -> Option<Measurement> {
        let k = &self.rig.intrinsics;
        let seen = |e: &EyeTruth| {
            e.centroid_px.filter(|c| {
                e.in_view && k.in_image(c) && e.occluded_fraction <= MAX_OCCLUDED_FRACTION
            })
        };
        let (l, r) = (seen(&truth.left)?, seen(&truth.right)?);
        let hidden = truth
            .left
            .occluded_fraction
            .max(truth.right.occluded_fraction);
        Some(Measurement::from_stereo(
            k,
            zoom,
            self.rig.baseline_m,
            l,
            Some(r),
            truth.left.radius_px.unwrap_or(0.0),
            1.0 - hidden,
        ))
    }
}

impl MeasurementSource for RenderedCamera {
    fn name(&self) -> &str {
        "rendered+truth-centroid"
    }

    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError> {
        self.samples.clear();
        self.samples.extend(
            self.sensor
                .sample_times(capture.t_s)
                .map(|t| ExposureSample {
                    object: (capture.object_at)(t),
                    pose: (capture.pose_at)(t),
                }),
        );
        let truth = self
            .renderer
            .render(&self.samples, capture.frame, &mut self.frame);
        self.frame.t_capture_s = capture.t_s;
        self.truth = Some(truth);
        Ok(Observation {
            measurement: self.measure(&truth, capture.pose.zoom),
            processing_s: None,
            stage_times_s: Vec::new(),
            truth: FrameTruth::of(&self.rig, &capture.pose, &capture.object),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use vision::camera::{bearing, HeadPose, Intrinsics};

    fn camera(scene: &SceneConfig) -> RenderedCamera {
        let rig = StereoRig {
            intrinsics: Intrinsics::from_hfov(320, 240, 50f64.to_radians()),
            baseline_m: 0.1,
            head_position: Point3::new(0.0, 0.0, 1.2),
        };
        RenderedCamera::new(scene, rig, 5).unwrap()
    }

    fn observe(cam: &mut RenderedCamera, object: Point3<f64>, pose: HeadPose) -> Observation {
        let object_at = move |_t: f64| object;
        let pose_at = move |_t: f64| pose;
        cam.observe(&Capture {
            frame: 3,
            t_s: 0.12,
            object,
            pose,
            object_at: &object_at,
            pose_at: &pose_at,
        })
        .unwrap()
    }

    #[test]
    fn measures_the_true_centroids_and_keeps_the_frame() {
        let mut cam = camera(&SceneConfig::default());
        let object = Point3::new(0.5, 4.0, 1.0);
        let (pan, tilt) = bearing(&Point3::new(0.0, 0.0, 1.2), &object);
        let pose = HeadPose {
            pan: pan + 0.05,
            tilt,
            zoom: 2.0,
        };
        let obs = observe(&mut cam, object, pose);
        let m = obs.measurement.expect("in view");
        let (frame, truth) = cam.last_frame().unwrap();
        assert_eq!(frame.t_capture_s, 0.12);
        assert_eq!(m.left_px, truth.left.centroid_px.unwrap());
        assert_eq!(m.right_px, truth.right.centroid_px);
        assert!(
            m.err_x_px < 0.0,
            "panned past the target: it sits left of centre"
        );
        let depth = m.depth_m().unwrap();
        assert!((depth - truth.depth_m.unwrap()).abs() < 0.01 * depth);
        assert!(obs.truth.in_view);
    }

    #[test]
    fn a_target_out_of_view_or_hidden_is_not_measured() {
        let mut cam = camera(&SceneConfig::default());
        let pose = HeadPose {
            pan: 0.0,
            tilt: 0.0,
            zoom: 1.0,
        };
        let behind = observe(&mut cam, Point3::new(0.0, -3.0, 1.2), pose);
        assert!(behind.measurement.is_none());

        let scene: SceneConfig = toml::from_str(
            r#"
            [[distractors]]
            shape = "box"
            position_m = [0.0, 2.0, 1.2]
            size_m = [1.0, 0.2, 1.0]
            "#,
        )
        .unwrap();
        let mut cam = camera(&scene);
        let hidden = observe(&mut cam, Point3::new(0.0, 4.0, 1.2), pose);
        assert!(hidden.measurement.is_none());
        assert!(cam.last_frame().unwrap().1.left.occluded);
    }
}
