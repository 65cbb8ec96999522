//! The rendered camera: the renderer draws each frame, the real vision pipeline measures it,
//! and the wall-clock time of `pipeline.process` is the frame's `L_k`.
//!
//! Only the pipeline is timed (not rendering: a real camera delivers the frame for free). The
//! time goes out as `processing_s` with the per-stage times, so `latency.kind = "measured"`
//! uses it (`tau_k = scale * L_k + offset`) and `frames.csv` / `stages.csv` record it; a later
//! `latency.kind = "trace"` run replays it bit for bit. Everything else is deterministic: the
//! renderer's noise is seeded by (seed, frame) and the pipeline has no randomness.

use crate::render::{ExposureSample, GroundTruth, Renderer};
use crate::scenario::Scenario;
use crate::source::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::SimError;
use std::time::Instant;
use vision::frame::StereoFrame;
use vision::pipeline::Pipeline;
use vision::stage::CameraModel;

/// Renderer + pipeline as a [`MeasurementSource`].
pub struct RenderedPipelineSource {
    renderer: Renderer,
    pipeline: Pipeline,
    sensor: crate::render::SensorConfig,
    frame: StereoFrame,
    samples: Vec<ExposureSample>,
    principal: (f64, f64),
    /// Ground truth of the last frame, for tests and diagnostics.
    pub last_truth: GroundTruth,
}

impl RenderedPipelineSource {
    /// Builds the renderer for the scenario's scene and rig, and its pipeline.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        let mut rig = scenario.camera.rig;
        rig.head_position = scenario.head_position_m;
        // A backdrop path (under assets/) is resolved against the working directory, as
        // `avsim render` does.
        let renderer = Renderer::new(&scenario.scene, rig, scenario.seed)?;
        let camera = CameraModel {
            intrinsics: rig.intrinsics,
            baseline_m: rig.baseline_m,
        };
        let pipeline = Pipeline::build(&scenario.vision_stages, &scenario.stage_registry, camera)
            .map_err(|e| SimError::Config(e.to_string()))?;
        Ok(Self::from_parts(renderer, pipeline, scenario.scene.sensor))
    }

    /// A source from an existing renderer and pipeline (tests, custom stages).
    pub fn from_parts(
        renderer: Renderer,
        pipeline: Pipeline,
        sensor: crate::render::SensorConfig,
    ) -> Self {
        let k = renderer.rig().intrinsics;
        Self {
            principal: (k.cx, k.cy),
            frame: StereoFrame::new(k.width, k.height),
            renderer,
            pipeline,
            sensor,
            samples: Vec::new(),
            last_truth: GroundTruth::default(),
        }
    }

    /// The pipeline (its state after the last frame).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// The last rendered frame.
    pub fn frame(&self) -> &StereoFrame {
        &self.frame
    }

    /// Frame truth for the logs: the true centroid of the rendered disk (what a blob detector
    /// should find), cyclopean, from the principal point.
    fn truth(&self, g: &GroundTruth) -> FrameTruth {
        let (cx, cy) = self.principal;
        let depth_m = g.depth_m.unwrap_or(f64::NAN);
        let point = |e: &crate::render::EyeTruth| e.centroid_px.or(e.centre_px);
        match (point(&g.left), point(&g.right)) {
            (Some(l), Some(r)) => FrameTruth {
                err_x_px: 0.5 * (l.x + r.x) - cx,
                err_y_px: 0.5 * (l.y + r.y) - cy,
                depth_m,
                in_view: g.left.in_view && g.right.in_view,
            },
            _ => FrameTruth {
                err_x_px: f64::NAN,
                err_y_px: f64::NAN,
                depth_m,
                in_view: false,
            },
        }
    }
}

impl MeasurementSource for RenderedPipelineSource {
    fn name(&self) -> &str {
        "rendered+pipeline"
    }

    fn lookback_s(&self) -> f64 {
        self.sensor.sample_times(0.0).fold(0.0, |m, t| m.max(-t))
    }

    fn last_view(&self) -> Option<crate::source::SourceView<'_>> {
        Some(crate::source::SourceView {
            frame: &self.frame,
            pipeline: &self.pipeline,
            truth: Some(&self.last_truth),
        })
    }

    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError> {
        self.samples.clear();
        for t in self.sensor.sample_times(capture.t_s) {
            self.samples.push(ExposureSample {
                object: (capture.object_at)(t),
                pose: (capture.pose_at)(t),
            });
        }
        self.last_truth = self
            .renderer
            .render(&self.samples, capture.frame, &mut self.frame);
        self.frame.t_capture_s = capture.t_s;
        let t0 = Instant::now();
        let report = self
            .pipeline
            .process(&self.frame, None)
            .map_err(|e| SimError::Vision(format!("frame {}: {e}", capture.frame)))?;
        let processing_s = t0.elapsed().as_secs_f64();
        Ok(Observation {
            measurement: report.measurement,
            processing_s: Some(processing_s),
            stage_times_s: report.stage_times_s,
            truth: self.truth(&self.last_truth),
        })
    }
}
