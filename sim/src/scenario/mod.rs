//! Scenarios: the TOML file a user writes, `--set` overrides, and the validated model the
//! simulator and the analysis both build from.
//!
//! Raw serde structs (`raw`) are turned into a [`Scenario`] in SI units in exactly one place
//! (`validate`); errors name the file, the line and the dotted key and say what is valid.

mod error;
mod load;
pub mod monte_carlo;
pub mod raw;
pub mod scene;
pub mod trace;
mod validate;

pub use crate::model::timebase::MAX_STEPS;
pub use error::{Origin, ScenarioError};
pub use load::{Override, ScenarioSource};
pub use scene::{CameraRefusal, SceneConfig, SceneError};

use nalgebra::Point3;
use serde::Serialize;
use std::path::PathBuf;

pub use raw::{DriveKind, LatencyKind};

pub use crate::model::{
    Axes, Axis, AxisName, Camera, CameraModelKind, DcMotor, Drive, FieldError, Latency,
    LatencySource, Outer, PixelToAngleKind, ProcessingKind, RenderMode, ZoomLaw, ZoomModeKind,
};

/// A validated scenario, SI units (radians, seconds, metres).
#[derive(Debug, Clone, Serialize)]
pub struct Scenario {
    pub name: String,
    /// Simulated time span, s.
    pub duration_s: f64,
    /// Physics step, s.
    pub dt_s: f64,
    pub seed: u64,
    pub head_position_m: Point3<f64>,
    /// The axes of a shared head; the defaults each camera of another head starts from.
    pub axes: Axes,
    /// How the head carries its cameras (`[head] kind`, `[cameras.*]`).
    #[serde(skip)]
    pub layout: crate::model::HeadLayout,
    pub outer: Outer,
    pub latency: Latency,
    pub camera: Camera,
    /// Scene of the renderer (target radius = `object.radius_m`).
    pub scene: SceneConfig,
    /// Stage list of the vision pipeline (the default one when the file has none); checked by
    /// building it once during validation.
    pub vision_stages: Vec<vision::pipeline::StageSpec>,
    /// The stage kinds `vision_stages` were checked against (built-in plus any the caller
    /// registered on the [`ScenarioSource`]).
    #[serde(skip)]
    pub stage_registry: std::sync::Arc<vision::registry::Registry>,
    pub object: Object,
    pub log: crate::model::Log,
    pub stability: crate::model::StabilityRules,
    /// The `[monte_carlo]` table, validated (used by `avsim batch`).
    #[serde(skip)]
    pub monte_carlo: Option<monte_carlo::MonteCarlo>,
    /// Stable hash of the resolved scenario (file plus overrides), hex.
    pub hash: String,
    /// The resolved scenario in the file's units, defaults filled in, for the record.
    #[serde(skip)]
    pub resolved: raw::ScenarioFile,
    /// File the scenario came from.
    #[serde(skip)]
    pub source_path: PathBuf,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Object {
    pub radius_m: f64,
    pub trajectory: crate::trajectory::Trajectory,
}

impl Scenario {
    /// Loads and validates a scenario file with `--set` overrides.
    pub fn load(path: &std::path::Path, overrides: &[Override]) -> Result<Self, ScenarioError> {
        ScenarioSource::read(path)?.build(overrides)
    }

    /// Builds the scenario's pan/tilt law (a fresh one, for one run) from `laws`, the kinds
    /// it was validated against.
    pub fn build_law(
        &self,
        laws: &crate::control::LawRegistry,
    ) -> Result<Box<dyn crate::control::Law>, crate::control::LawError> {
        laws.build(&self.outer.law, &self.law_context())
    }

    /// The law of camera `index` (0 for a shared head's; 0 left, 1 right for an independent
    /// head; 0 version, 1 vergence for a vergence head), fresh for one run: the scenario's law
    /// over the axes it moves ([`Scenario::law_axes`]).
    pub fn build_camera_law(
        &self,
        index: usize,
        laws: &crate::control::LawRegistry,
    ) -> Result<Box<dyn crate::control::Law>, crate::control::LawError> {
        let axes = self.law_axes(index);
        laws.build(
            &self.outer.law,
            &crate::control::LawContext::of_head(&axes, &self.camera, self.dt_s),
        )
    }

    /// The axes outer law `index` moves: an independent camera's own; for a vergence head's
    /// vergence law (index 1) the half-vergence angle, `(pan_left - pan_right) / 2`, which
    /// starts at 0 (both pans start at `axes.pan.initial`), ranges over half the pan range
    /// either way and follows the pan axes' dynamics (both pans are alike); the scenario's
    /// axes otherwise.
    pub fn law_axes(&self, index: usize) -> crate::model::Axes {
        match (&self.layout, index) {
            (crate::model::HeadLayout::Independent(units), i) => units[i].axes.clone(),
            (crate::model::HeadLayout::Vergence { .. }, 1) => {
                let mut axes = self.axes.clone();
                let half_range = 0.5 * (axes.pan.max - axes.pan.min);
                axes.pan.initial = 0.0;
                axes.pan.min = -half_range;
                axes.pan.max = half_range;
                axes
            }
            _ => self.axes.clone(),
        }
    }

    /// The linear model of one axis' loop at the head's initial zoom (the analysis').
    pub fn loop_model(
        &self,
        axis: AxisName,
    ) -> crate::analysis::Result<crate::analysis::LoopModel> {
        self.loop_model_at_zoom(axis, self.axes.zoom.initial)
    }

    /// As [`Scenario::loop_model`] with the camera at zoom `zoom`.
    pub fn loop_model_at_zoom(
        &self,
        axis: AxisName,
        zoom: f64,
    ) -> crate::analysis::Result<crate::analysis::LoopModel> {
        let k = &self.camera.rig.intrinsics;
        crate::analysis::LoopModel::of_axis(&self.axes, &self.outer, k, axis, zoom)
    }

    /// What the outer law knows of the head.
    pub fn law_context(&self) -> crate::control::LawContext {
        crate::control::LawContext::of_head(&self.axes, &self.camera, self.dt_s)
    }

    /// The head as the renderer and the ideal camera see it, at the scenario's position.
    pub fn head(&self) -> vision::head::Head {
        let mut rig = self.camera.rig;
        rig.head_position = self.head_position_m;
        self.layout.head(&rig)
    }

    /// Number of physics steps in the run.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.dt_s).round() as u64
    }
}
