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
pub mod schedule;
pub mod trace;
mod validate;

pub use error::{Origin, ScenarioError};
pub use load::{Override, ScenarioSource};
pub use scene::{SceneConfig, SceneError};
pub use validate::MAX_STEPS;

use nalgebra::Point3;
use serde::Serialize;
use std::path::PathBuf;

pub use raw::{
    CameraModelKind, DriveKind, LatencyKind, PixelToAngleKind, ProcessingKind, RenderMode,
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
    pub scene: SceneConfig,
    /// Stage list of the vision pipeline (the default one when the file has none); checked by
    /// building it once during validation.
    pub vision_stages: Vec<vision::pipeline::StageSpec>,
    /// The stage kinds `vision_stages` were checked against (built-in plus any the caller
    /// registered on the [`ScenarioSource`]).
    #[serde(skip)]
    pub stage_registry: std::sync::Arc<vision::registry::Registry>,
    /// The law kinds `outer.law` was checked against.
    #[serde(skip)]
    pub law_registry: std::sync::Arc<crate::control::LawRegistry>,
    pub object: Object,
    pub log: raw::LogFile,
    pub stability: raw::StabilityFile,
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

#[derive(Debug, Clone, PartialEq, Serialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize)]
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

impl Default for Axis {
    /// The paper's axis: `Kc = 0.5`, `Tc = 0.2 s` around `P(s) = 1 / (1 + s)`, no limits,
    /// starting at 0.
    fn default() -> Self {
        Self {
            kc: 0.5,
            tc_s: 0.2,
            drive: Drive::default(),
            u_max: f64::INFINITY,
            anti_windup: true,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
            rate_max: f64::INFINITY,
            initial: 0.0,
        }
    }
}

/// The process an axis controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Drive {
    /// `P(s) = Km / (1 + Tm s)`.
    Pt1 { km: f64, tm_s: f64 },
    /// Armature-controlled DC motor with gearbox.
    DcMotor(DcMotor),
}

impl Default for Drive {
    /// The paper's process, `Km = 1`, `Tm = 1 s`.
    fn default() -> Self {
        Drive::Pt1 { km: 1.0, tm_s: 1.0 }
    }
}

/// Armature-controlled DC motor with gearbox and load-velocity feedback `kv`:
/// `L di/dt = V - R i - Ke w_m`, `J dw_m/dt = Kt i - b w_m`, load angle `theta_m / N`,
/// `V = Kc (e + (1/Tc) int e) - kv w_load`, voltage limited to `v_max`, current to `i_max_a`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DcMotor {
    /// Armature resistance, ohm.
    pub r_ohm: f64,
    /// Armature inductance, H.
    pub l_h: f64,
    /// Torque constant, N m/A.
    pub kt_nm_a: f64,
    /// Back-EMF constant, V s/rad.
    pub ke_v_s_rad: f64,
    /// Rotor + reflected inertia, kg m^2.
    pub j_kg_m2: f64,
    /// Viscous friction, N m s/rad (motor side).
    pub b_nm_s_rad: f64,
    /// Gear ratio (motor turns per load turn), > 0.
    pub gear_ratio: f64,
    /// Voltage limit, V (infinite: none).
    pub v_max: f64,
    /// Current limit, A (infinite: none).
    pub i_max_a: f64,
    /// Load-velocity feedback gain, V s/rad.
    pub kv: f64,
}

/// A motor parameter out of its range: the field and what is valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    pub field: &'static str,
    pub message: String,
}

impl DcMotor {
    /// The one range check of a motor (scenario validation and the analysis both use it).
    pub fn check(&self) -> std::result::Result<(), FieldError> {
        let fail = |field, what: &str, v: f64| {
            Err(FieldError {
                field,
                message: format!("must be {what}, got {v}"),
            })
        };
        for (field, v) in [
            ("r_ohm", self.r_ohm),
            ("l_h", self.l_h),
            ("kt_nm_a", self.kt_nm_a),
            ("ke_v_s_rad", self.ke_v_s_rad),
            ("j_kg_m2", self.j_kg_m2),
            ("gear_ratio", self.gear_ratio),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return fail(field, "a finite number > 0", v);
            }
        }
        for (field, v) in [("b_nm_s_rad", self.b_nm_s_rad), ("kv", self.kv)] {
            if !(v >= 0.0 && v.is_finite()) {
                return fail(field, "a finite number >= 0", v);
            }
        }
        for (field, v) in [("v_max", self.v_max), ("i_max_a", self.i_max_a)] {
            if v.is_nan() || v <= 0.0 {
                return fail(field, "> 0 (or left out for no limit)", v);
            }
        }
        Ok(())
    }
}

impl Default for DcMotor {
    /// A small gearmotor (the one of `scenarios/evi_d70_dc_motor.toml`'s pan axis scale),
    /// without voltage or current limits.
    fn default() -> Self {
        Self {
            r_ohm: 2.0,
            l_h: 2e-3,
            kt_nm_a: 0.05,
            ke_v_s_rad: 0.05,
            j_kg_m2: 2e-5,
            b_nm_s_rad: 1e-5,
            gear_ratio: 50.0,
            v_max: f64::INFINITY,
            i_max_a: f64::INFINITY,
            kv: 0.0,
        }
    }
}

/// The outer (vision) loop: the pan/tilt law (a plugin, see [`crate::control`]), the
/// pixel-to-angle conversion and the zoom law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outer {
    pub law: crate::control::LawSpec,
    pub pixel_to_angle: PixelToAngleKind,
    /// Zoom at which a `calibrated` pixel-to-angle gain was measured.
    pub calibration_zoom: f64,
    pub zoom: ZoomLaw,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoomLaw {
    pub mode: ZoomModeKind,
    pub kp: f64,
    pub target_radius_px: f64,
}

impl Default for ZoomLaw {
    /// No zoom control (the file's defaults for the gain and the reference radius).
    fn default() -> Self {
        Self {
            mode: ZoomModeKind::Off,
            kp: 0.5,
            target_radius_px: 40.0,
        }
    }
}

impl Default for Outer {
    /// The paper's outer loop: law `paper`, `kp = 1`, pixel errors through the current focal
    /// length, no zoom control.
    fn default() -> Self {
        Self {
            law: crate::control::LawSpec::new("paper", 1.0),
            pixel_to_angle: PixelToAngleKind::CurrentFocal,
            calibration_zoom: 1.0,
            zoom: ZoomLaw::default(),
        }
    }
}

/// Where each frame's latency comes from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Latency {
    pub source: LatencySource,
    /// `tau = scale * L + offset` for measured latency.
    pub scale: f64,
    pub offset_s: f64,
    pub processing: ProcessingKind,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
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

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Camera {
    pub model: CameraModelKind,
    /// How rendered frames are drawn (no effect on results; not serialised).
    #[serde(skip)]
    pub render: RenderMode,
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

    /// Builds the scenario's pan/tilt law (a fresh one, for one run).
    pub fn build_law(&self) -> Result<Box<dyn crate::control::Law>, crate::control::LawError> {
        self.law_registry.build(
            &self.outer.law,
            &validate::law_context(&self.axes, &self.camera, self.dt_s),
        )
    }

    /// Number of physics steps in the run.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.dt_s).round() as u64
    }
}
