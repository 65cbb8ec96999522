//! A [`Pipeline`]: stages built from configuration and run in order on each stereo frame, each
//! timed on the wall clock.
//!
//! Configuration is a list of tables, one per stage, as in a scenario:
//!
//! ```toml
//! [[vision.stages]]
//! kind = "segment"
//! hsv = { h_min_deg = 340, h_max_deg = 20, s_min = 0.45, v_min = 0.12 }
//!
//! [[vision.stages]]
//! kind = "morphology"
//! op = "open"
//! radius = 1
//! ```
//!
//! `kind` picks the [`crate::registry::StageKind`]; an optional `name` labels the stage in
//! timings (default: the kind, with `#i` appended when a kind appears more than once); every
//! other key is the stage's own parameter, checked by the stage (unknown keys are errors).

use crate::frame::{LazyFrame, StereoFrame};
use crate::measurement::Measurement;
use crate::registry::{ConfigError, Registry};
use crate::stage::{CameraModel, Flow, LostReason, PipelineState, Stage, StageContext, StageError};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// One `[[vision.stages]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageSpec {
    /// Registered kind name.
    pub kind: String,
    /// Label in timings and errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The stage's own parameters.
    #[serde(flatten)]
    pub params: toml::Table,
}

impl StageSpec {
    /// A spec from a kind and its parameters written as TOML (`"op = \"open\"\nradius = 1"`).
    pub fn parse(kind: &str, params_toml: &str) -> Result<Self, toml::de::Error> {
        Ok(Self {
            kind: kind.to_string(),
            name: None,
            params: toml::from_str(params_toml)?,
        })
    }
}

/// Errors while processing a frame.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("frame is {got_width}x{got_height} pixels but the camera is {width}x{height}")]
    FrameSize {
        got_width: u32,
        got_height: u32,
        width: u32,
        height: u32,
    },
    #[error("frame pose has zoom {0}; the zoom factor must be a finite number > 0")]
    BadZoom(f64),
    #[error("stage {index} ({name}): {source}")]
    Stage {
        index: usize,
        name: String,
        #[source]
        source: Box<StageError>,
    },
}

/// What one frame gave.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameReport {
    /// The target measurement, `None` when lost.
    pub measurement: Option<Measurement>,
    /// Why there is no measurement.
    pub lost: Option<LostReason>,
    /// Wall-clock time of each stage that ran, seconds, in pipeline order.
    pub stage_times_s: Vec<(String, f64)>,
    /// Wall-clock time of the whole call, seconds, without `materialise_s`.
    pub total_s: f64,
    /// Time spent making the pixels the stages read (a frame drawn on demand), seconds; 0 for
    /// a frame that was complete.
    pub materialise_s: f64,
}

struct Entry {
    name: String,
    stage: Box<dyn Stage>,
}

/// Stages plus the state they share.
pub struct Pipeline {
    camera: CameraModel,
    stages: Vec<Entry>,
    state: PipelineState,
    frame_index: u64,
    /// The images a stage made for the later ones (a rectified pair), and the buffer the
    /// next such stage writes into.
    made: StereoFrame,
    making: StereoFrame,
    /// Whether the last frame's later stages read `made`.
    images_made: bool,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("camera", &self.camera)
            .field("stages", &self.stage_names().collect::<Vec<_>>())
            .finish()
    }
}

impl Pipeline {
    /// Builds the stages from their specs with the kinds of `registry`.
    pub fn build(
        specs: &[StageSpec],
        registry: &Registry,
        camera: CameraModel,
    ) -> Result<Self, ConfigError> {
        if specs.is_empty() {
            return Err(ConfigError::Empty {
                known: registry.names(),
            });
        }
        let mut stages = Vec::with_capacity(specs.len());
        for (index, spec) in specs.iter().enumerate() {
            let stage = registry.build(index, &spec.kind, &spec.params)?;
            let name = spec.name.clone().unwrap_or_else(|| {
                if specs.iter().filter(|s| s.kind == spec.kind).count() > 1 {
                    format!("{}#{index}", spec.kind)
                } else {
                    spec.kind.clone()
                }
            });
            stages.push(Entry { name, stage });
        }
        Ok(Self::from_parts(camera, stages))
    }

    /// A pipeline of already-built stages, named by the caller.
    pub fn from_stages(camera: CameraModel, stages: Vec<(String, Box<dyn Stage>)>) -> Self {
        let stages = stages
            .into_iter()
            .map(|(name, stage)| Entry { name, stage })
            .collect();
        Self::from_parts(camera, stages)
    }

    /// The images a stage made from the last frame for the stages after it (the rectified
    /// pair of a `rectify` stage), if one did.
    pub fn made_images(&self) -> Option<&StereoFrame> {
        self.images_made.then_some(&self.made)
    }

    fn from_parts(camera: CameraModel, stages: Vec<Entry>) -> Self {
        Self {
            camera,
            stages,
            state: PipelineState::default(),
            frame_index: 0,
            made: StereoFrame::new(0, 0),
            making: StereoFrame::new(0, 0),
            images_made: false,
        }
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Stage labels in order.
    pub fn stage_names(&self) -> impl Iterator<Item = &str> {
        self.stages.iter().map(|e| e.name.as_str())
    }

    /// The state after the last frame (masks, blobs, match), for inspection and tests.
    pub fn state(&self) -> &PipelineState {
        &self.state
    }

    /// Starts over: every stage forgets earlier frames.
    pub fn reset(&mut self) {
        self.frame_index = 0;
        for e in &mut self.stages {
            e.stage.reset();
        }
    }

    /// Runs every stage on `frame`. `hint` is an optional guess of the target's left-image
    /// position. A lost target is a normal result; an error means a stage failed.
    pub fn process(
        &mut self,
        frame: &StereoFrame,
        hint: Option<Point2<f64>>,
    ) -> Result<FrameReport, PipelineError> {
        self.run(&mut Ready(frame), false, hint)
    }

    /// [`Self::process`] on a frame whose pixels are produced on demand: before each stage, the
    /// pixels its [`Stage::reads`] declares are materialised. That time is not the stages': it
    /// is in [`FrameReport::materialise_s`], outside `stage_times_s` and `total_s`.
    pub fn process_on_demand(
        &mut self,
        frame: &mut dyn LazyFrame,
        hint: Option<Point2<f64>>,
    ) -> Result<FrameReport, PipelineError> {
        self.run(frame, true, hint)
    }

    /// The frame's measurement in its real images: the stages' own when they worked on the
    /// frame as given, taken back through the rectification when a `rectify` stage warped it.
    fn real_measurement(&self, frame: &StereoFrame) -> Option<Measurement> {
        let m = self.state.measurement?;
        match (&self.state.rectification, &frame.eyes) {
            (Some(pair), Some(eyes)) if self.images_made => {
                Some(crate::stages::rectify::measurement_in_real_images(
                    pair,
                    &m,
                    eyes,
                    &self.camera.intrinsics,
                ))
            }
            _ => Some(m),
        }
    }

    fn run(
        &mut self,
        lazy: &mut dyn LazyFrame,
        on_demand: bool,
        hint: Option<Point2<f64>>,
    ) -> Result<FrameReport, PipelineError> {
        let t0 = Instant::now();
        let k = &self.camera.intrinsics;
        let frame = lazy.frame();
        if frame.left.dimensions() != (k.width, k.height)
            || frame.right.dimensions() != (k.width, k.height)
        {
            return Err(PipelineError::FrameSize {
                got_width: frame.left.width(),
                got_height: frame.left.height(),
                width: k.width,
                height: k.height,
            });
        }
        if !(frame.pose.zoom > 0.0 && frame.pose.zoom.is_finite()) {
            return Err(PipelineError::BadZoom(frame.pose.zoom));
        }
        let ctx = StageContext {
            camera: &self.camera,
            frame_index: self.frame_index,
            hint,
        };
        self.state.begin_frame(k.width, k.height);
        let mut stage_times_s = Vec::with_capacity(self.stages.len());
        let mut materialise_s = 0.0;
        let mut failure = None;
        let mut images_made = false;
        for (index, e) in self.stages.iter_mut().enumerate() {
            if on_demand && !images_made {
                let tm = Instant::now();
                let reads = e.stage.reads(lazy.frame(), &ctx, &self.state);
                if !reads.is_nothing() {
                    lazy.materialise(&reads);
                }
                materialise_s += tm.elapsed().as_secs_f64();
            }
            let frame = if images_made {
                &self.made
            } else {
                lazy.frame()
            };
            let t = Instant::now();
            let r = e.stage.process(frame, &ctx, &mut self.state);
            let made = matches!(r, Ok(Flow::Continue))
                && e.stage.images(frame, &ctx, &self.state, &mut self.making);
            stage_times_s.push((e.name.clone(), t.elapsed().as_secs_f64()));
            if made {
                std::mem::swap(&mut self.made, &mut self.making);
                images_made = true;
            }
            match r {
                Ok(Flow::Continue) => {}
                Ok(Flow::Lost(reason)) => {
                    self.state.lost = Some(reason);
                    self.state.measurement = None;
                    break;
                }
                Err(source) => {
                    failure = Some(PipelineError::Stage {
                        index,
                        name: e.name.clone(),
                        source: Box::new(source),
                    });
                    break;
                }
            }
        }
        self.images_made = images_made;
        if self.state.measurement.is_none() && self.state.lost.is_none() {
            self.state.lost = Some(LostReason::NoMeasurement);
        }
        for e in &mut self.stages {
            e.stage.end_frame(&self.state);
        }
        self.frame_index += 1;
        if let Some(f) = failure {
            return Err(f);
        }
        Ok(FrameReport {
            measurement: self.real_measurement(lazy.frame()),
            lost: self.state.lost,
            stage_times_s,
            total_s: (t0.elapsed().as_secs_f64() - materialise_s).max(0.0),
            materialise_s,
        })
    }
}

/// A frame already drawn, as a [`LazyFrame`] with nothing left to make.
struct Ready<'a>(&'a StereoFrame);

impl LazyFrame for Ready<'_> {
    fn frame(&self) -> &StereoFrame {
        self.0
    }
    fn materialise(&mut self, _reads: &crate::stage::Reads) {}
}

/// The `[vision]` table of a scenario: just the stage list for now.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineConfig {
    #[serde(default)]
    pub stages: Vec<StageSpec>,
}

/// The default stage list (colour segmentation of a red target, open + close, components,
/// largest circular blob, blob stereo match with SAD refinement, triangulation), with a ROI
/// tracker in front when `roi` is true.
pub fn default_specs(roi: bool) -> Vec<StageSpec> {
    let mut text = String::new();
    if roi {
        text.push_str("[[stages]]\nkind = \"roi\"\n");
    }
    text.push_str(
        r#"
[[stages]]
kind = "segment"
hsv = { h_min_deg = 340.0, h_max_deg = 20.0, s_min = 0.45, v_min = 0.12 }

[[stages]]
kind = "morphology"
op = "open"
radius = 1

[[stages]]
kind = "morphology"
op = "close"
radius = 1

[[stages]]
kind = "components"
min_area = 6

[[stages]]
kind = "select"
by = "circular"

[[stages]]
kind = "stereo"

[[stages]]
kind = "triangulate"
"#,
    );
    let cfg: PipelineConfig = toml::from_str(&text).expect("the default stage list parses");
    cfg.stages
}
