//! The rendered camera: the renderer draws each frame, the real vision pipeline measures it,
//! and the wall-clock time of `pipeline.process` is the frame's `L_k`.
//!
//! Only the pipeline is timed (not rendering: a real camera delivers the frame for free). The
//! time goes out as `processing_s` with the per-stage times, so `latency.kind = "measured"`
//! uses it (`tau_k = scale * L_k + offset`) and `frames.csv` / `stages.csv` record it; a later
//! `latency.kind = "trace"` run replays it bit for bit. Everything else is deterministic: the
//! renderer's noise is seeded by (seed, frame) and the pipeline has no randomness.
//!
//! With `camera.render = "on_demand"` (the default) a frame is set up but not drawn; before each
//! stage the pipeline has the renderer draw the pixels the stage declares it reads
//! ([`vision::stage::Stage::reads`]), with the bits a whole render gives them. That drawing is
//! taken out of `L_k` and of the stage's time: the time spent rendering, up front and on
//! demand, is the `render` row after the stages' rows in `stages.csv`. `"full"` draws every
//! pixel first, as a real camera delivers its frames.

use super::interface::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::render::{ExposureSample, GroundTruth, Renderer};
use crate::scenario::{RenderMode, Scenario};
use crate::workers::PoolWarmer;
use crate::SimError;
use std::time::Instant;
use vision::frame::{LazyFrame, StereoFrame};
use vision::pipeline::Pipeline;
use vision::stage::{CameraModel, Reads};

/// Name of the rendering time's row in the per-stage times (`stages.csv`).
pub const RENDER_ROW: &str = "render";

/// Renderer + pipeline as a [`MeasurementSource`].
pub struct RenderedPipelineSource {
    renderer: Renderer,
    pipeline: Pipeline,
    sensor: crate::render::SensorConfig,
    frame: StereoFrame,
    samples: Vec<ExposureSample>,
    mode: RenderMode,
    /// Where the pipeline is told the cameras are, when that is not where they are.
    belief: Option<crate::model::Belief>,
    /// Ground truth of the last frame, for tests and diagnostics.
    pub last_truth: GroundTruth,
    /// Keeps the pool's other thread ready for the next frame.
    warmer: PoolWarmer,
}

/// The frame being processed, drawn by the renderer as the stages ask.
struct OnDemand<'a> {
    renderer: &'a mut Renderer,
    frame: &'a mut StereoFrame,
}

impl LazyFrame for OnDemand<'_> {
    fn frame(&self) -> &StereoFrame {
        self.frame
    }
    fn materialise(&mut self, reads: &Reads) {
        self.renderer
            .materialise(self.frame, reads.left, reads.right);
    }
}

impl RenderedPipelineSource {
    /// Builds the renderer for the scenario's scene and rig, and its pipeline.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        // A backdrop path (under assets/) is resolved against the working directory, as
        // `avsim render` does.
        let renderer = Renderer::new(&scenario.scene, scenario.head(), scenario.seed)?;
        let rig = &scenario.camera.rig;
        let camera = CameraModel {
            intrinsics: rig.intrinsics,
            baseline_m: rig.baseline_m,
        };
        let pipeline = Pipeline::build(&scenario.vision_stages, &scenario.stage_registry, camera)?;
        let mut source = Self::from_parts(renderer, pipeline, scenario.scene.sensor);
        source.set_render_mode(scenario.camera.render);
        source.belief = scenario.layout.belief(rig);
        Ok(source)
    }

    /// Draws frames whole or on demand (the same results; see the module's documentation).
    pub fn set_render_mode(&mut self, mode: RenderMode) {
        self.mode = mode;
    }

    /// A source from an existing renderer and pipeline (tests, custom stages).
    pub fn from_parts(
        renderer: Renderer,
        pipeline: Pipeline,
        sensor: crate::render::SensorConfig,
    ) -> Self {
        let k = *renderer.intrinsics();
        Self {
            frame: StereoFrame::new(k.width, k.height),
            renderer,
            pipeline,
            sensor,
            samples: Vec::new(),
            mode: RenderMode::default(),
            belief: None,
            last_truth: GroundTruth::default(),
            warmer: PoolWarmer::default(),
        }
    }

    /// The pipeline (its state after the last frame).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// The last rendered frame (on demand: drawn only where the pipeline read it, until
    /// [`MeasurementSource::complete_frame`]).
    pub fn frame(&self) -> &StereoFrame {
        &self.frame
    }

    /// Frame truth for the logs: the true centroid of the rendered disk (what a blob detector
    /// should find), cyclopean, from the principal point.
    fn truth(&self, g: &GroundTruth) -> FrameTruth {
        let point = |e: &crate::render::EyeTruth| e.centroid_px.or(e.centre_px);
        let mut truth = FrameTruth::from_points(
            self.renderer.intrinsics(),
            [point(&g.left), point(&g.right)],
            g.depth_m.unwrap_or(f64::NAN),
        );
        // In view as the renderer says (the disk, not its centre, decides).
        truth.in_view =
            truth.eyes_px.iter().all(Option::is_some) && g.left.in_view && g.right.in_view;
        truth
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
        self.warmer.cool();
        self.samples.clear();
        for t in self.sensor.sample_times(capture.t_s) {
            self.samples.push(ExposureSample {
                object: (capture.object_at)(t),
                pose: (capture.pose_at)(t),
            });
        }
        let t_render = Instant::now();
        self.last_truth = match self.mode {
            RenderMode::Full => self
                .renderer
                .render(&self.samples, capture.frame, &mut self.frame),
            RenderMode::OnDemand => {
                self.renderer
                    .prepare(&self.samples, capture.frame, &mut self.frame)
            }
        };
        let mut render_s = t_render.elapsed().as_secs_f64();
        self.frame.t_capture_s = capture.t_s;
        if let Some(belief) = &self.belief {
            // Drawn from the true poses, measured from the believed ones.
            self.frame.eyes = Some(belief.eyes(&crate::render::mean_pose(&self.samples)));
        }
        let t0 = Instant::now();
        let report = match self.mode {
            RenderMode::Full => self.pipeline.process(&self.frame, None),
            RenderMode::OnDemand => {
                let mut lazy = OnDemand {
                    renderer: &mut self.renderer,
                    frame: &mut self.frame,
                };
                self.pipeline.process_on_demand(&mut lazy, None)
            }
        }
        .map_err(|source| SimError::Vision {
            frame: capture.frame,
            source,
        })?;
        // The pixels drawn for the stages are rendering, not image processing.
        let processing_s = (t0.elapsed().as_secs_f64() - report.materialise_s).max(0.0);
        render_s += report.materialise_s;
        let mut stage_times_s = report.stage_times_s;
        stage_times_s.push((RENDER_ROW.to_string(), render_s));
        self.warmer.keep_warm();
        Ok(Observation {
            measurement: report.measurement,
            processing_s: Some(processing_s),
            stage_times_s,
            truth: self.truth(&self.last_truth),
            eyes: self.frame.eyes,
        })
    }

    fn complete_frame(&mut self) {
        self.renderer.materialise_all(&mut self.frame);
    }
}
