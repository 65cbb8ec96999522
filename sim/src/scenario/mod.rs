//! Scenarios: the TOML file a user writes, `--set` overrides, and the validated model the
//! simulator and the analysis both build from.
//!
//! Raw serde structs (`raw`) are turned into a [`Scenario`] in SI units in exactly one place
//! (`validate`); errors name the file, the line and the dotted key and say what is valid.

mod error;
mod load;
pub mod raw;
mod validate;

pub use error::ScenarioError;
pub use load::{Override, ScenarioSource};

use nalgebra::Point3;
use serde::Serialize;
use std::path::PathBuf;

pub use raw::{
    CameraModelKind, DriveKind, LatencyKind, OuterLawKind, PixelToAngleKind, ProcessingKind,
    ZoomModeKind,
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
    pub axes: Axes,
    pub outer: Outer,
    pub latency: Latency,
    pub camera: Camera,
    /// Scene of the renderer (target radius = `object.radius_m`).
    pub scene: crate::render::SceneConfig,
    /// Stage list of the vision pipeline (the default one when the file has none); checked by
    /// building it once during validation.
    pub vision_stages: Vec<vision::pipeline::StageSpec>,
    /// The stage kinds `vision_stages` were checked against (built-in plus any the caller
    /// registered on the [`ScenarioSource`]).
    #[serde(skip)]
    pub stage_registry: std::sync::Arc<vision::registry::Registry>,
    pub object: Object,
    pub log: raw::LogFile,
    pub stability: raw::StabilityFile,
    /// The `[monte_carlo]` table, validated (used by `avsim batch`).
    #[serde(skip)]
    pub monte_carlo: Option<crate::batch::monte_carlo::MonteCarlo>,
    /// Stable hash of the resolved scenario (file plus overrides), hex.
    pub hash: String,
    /// The resolved scenario in the file's units, defaults filled in, for the record.
    #[serde(skip)]
    pub resolved: raw::ScenarioFile,
    /// File the scenario came from.
    #[serde(skip)]
    pub source_path: PathBuf,
}

/// Which axis of the head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisName {
    Pan,
    Tilt,
    Zoom,
}

impl AxisName {
    pub const ALL: [AxisName; 3] = [AxisName::Pan, AxisName::Tilt, AxisName::Zoom];

    pub fn as_str(self) -> &'static str {
        match self {
            AxisName::Pan => "pan",
            AxisName::Tilt => "tilt",
            AxisName::Zoom => "zoom",
        }
    }
}

impl std::str::FromStr for AxisName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "pan" => Ok(AxisName::Pan),
            "tilt" => Ok(AxisName::Tilt),
            "zoom" => Ok(AxisName::Zoom),
            other => Err(format!("unknown axis `{other}`; valid: pan, tilt, zoom")),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Axes {
    pub pan: Axis,
    pub tilt: Axis,
    pub zoom: Axis,
}

impl Axes {
    pub fn get(&self, name: AxisName) -> &Axis {
        match name {
            AxisName::Pan => &self.pan,
            AxisName::Tilt => &self.tilt,
            AxisName::Zoom => &self.zoom,
        }
    }
}

/// One axis in SI units: radians for pan/tilt, the zoom factor for zoom.
#[derive(Debug, Clone, Serialize)]
pub struct Axis {
    /// PI gain `Kc`.
    pub kc: f64,
    /// PI integral time `Tc`, s.
    pub tc_s: f64,
    pub drive: Drive,
    /// Controller output limit (+-).
    pub u_max: f64,
    /// Conditional integration while the output or the axis is at a limit.
    pub anti_windup: bool,
    /// Position range.
    pub min: f64,
    pub max: f64,
    /// Rate limit, units per second.
    pub rate_max: f64,
    /// Starting position.
    pub initial: f64,
}

/// The process an axis controller drives.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Drive {
    /// `P(s) = Km / (1 + Tm s)`.
    Pt1 { km: f64, tm_s: f64 },
    /// Armature-controlled DC motor with gearbox.
    DcMotor(DcMotor),
}

/// DC motor with armature `R, L`, torque constant `Kt`, back-emf `Ke`, rotor inertia `J`,
/// viscous friction `b` (motor side) and gear ratio `N` (motor angle / load angle); the file's
/// units are already SI, so the validated motor is the checked file table.
pub type DcMotor = raw::DcMotorFile;

/// The outer (vision) loop.
#[derive(Debug, Clone, Serialize)]
pub struct Outer {
    pub law: OuterLawKind,
    pub kp: f64,
    /// Integral gain of the `pi` law, 1/s.
    pub ki_per_s: f64,
    pub pixel_to_angle: PixelToAngleKind,
    /// Zoom at which a `calibrated` pixel-to-angle gain was measured.
    pub calibration_zoom: f64,
    pub zoom: ZoomLaw,
}

#[derive(Debug, Clone, Serialize)]
pub struct ZoomLaw {
    pub mode: ZoomModeKind,
    pub kp: f64,
    pub target_radius_px: f64,
}

/// Where each frame's latency comes from.
#[derive(Debug, Clone, Serialize)]
pub struct Latency {
    pub source: LatencySource,
    /// `tau = scale * L + offset` for measured latency.
    pub scale: f64,
    pub offset_s: f64,
    pub processing: ProcessingKind,
}

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LatencySource {
    Fixed {
        tau_s: f64,
    },
    /// One latency per frame, replayed in order.
    Trace {
        path: PathBuf,
        #[serde(skip)]
        values_s: Vec<f64>,
    },
    /// Lognormal with median `tau_s` and shape `sigma`.
    Lognormal {
        median_s: f64,
        sigma: f64,
    },
    Uniform {
        min_s: f64,
        max_s: f64,
    },
    /// Wall-clock time of the vision pipeline.
    Measured,
}

#[derive(Debug, Clone, Serialize)]
pub struct Camera {
    pub model: CameraModelKind,
    pub frame_rate_hz: f64,
    pub rig: vision::camera::StereoRig,
    pub pixel_noise_px: f64,
}

impl Camera {
    /// Frame period, s.
    pub fn frame_period_s(&self) -> f64 {
        1.0 / self.frame_rate_hz
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Object {
    pub radius_m: f64,
    pub trajectory: crate::trajectory::Trajectory,
}

impl Scenario {
    /// Loads and validates a scenario file with `--set` overrides.
    pub fn load(path: &std::path::Path, overrides: &[Override]) -> Result<Self, ScenarioError> {
        ScenarioSource::read(path)?.build(overrides)
    }

    /// Number of physics steps in the run.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.dt_s).round() as u64
    }
}
