//! The scenario file as written: serde structs mirroring the TOML, in the file's units.
//!
//! Every key is documented in `scenarios/reference.toml`. These structs only describe the
//! shape of the file; `validate.rs` turns them into a checked [`super::Scenario`] in SI units.

use crate::model::{CameraModelKind, PixelToAngleKind, ProcessingKind, RenderMode, ZoomModeKind};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Top level of a scenario file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    pub duration_s: f64,
    #[serde(default = "defaults::dt_s")]
    pub dt_s: f64,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub head: HeadFile,
    pub axes: AxesFile,
    /// The two cameras of an `independent` head (`[cameras.left]`, `[cameras.right]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cameras: Option<CamerasFile>,
    pub outer: OuterFile,
    pub latency: LatencyFile,
    #[serde(default)]
    pub camera: CameraFile,
    /// What rendered cameras see (`camera.model = "rendered"`); see [`super::SceneConfig`].
    #[serde(default)]
    pub scene: super::SceneConfig,
    /// The vision pipeline of rendered cameras: `[[vision.stages]]` tables, each with a `kind`
    /// and that kind's parameters (see `vision::stages`). Empty: the default ROI pipeline.
    #[serde(default)]
    pub vision: vision::pipeline::PipelineConfig,
    pub object: ObjectFile,
    #[serde(default)]
    pub log: LogFile,
    #[serde(default)]
    pub stability: StabilityFile,
    /// Distributions for `avsim batch` (ignored by `avsim run`, but checked like the rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<MonteCarloFile>,
}

mod defaults {
    pub fn dt_s() -> f64 {
        0.001
    }
    pub fn infinity() -> f64 {
        f64::INFINITY
    }
    pub fn one() -> f64 {
        1.0
    }
    pub fn frame_rate_hz() -> f64 {
        25.0
    }
    pub fn width_px() -> u32 {
        640
    }
    pub fn height_px() -> u32 {
        480
    }
    pub fn hfov_deg() -> f64 {
        48.0
    }
    pub fn baseline_m() -> f64 {
        0.12
    }
    pub fn object_radius_m() -> f64 {
        0.1
    }
    pub fn true_() -> bool {
        true
    }
    pub fn growth_per_s() -> f64 {
        0.02
    }
    pub fn settle_tol_deg() -> f64 {
        0.05
    }
    pub fn saturation_fraction() -> f64 {
        0.25
    }
    pub fn lost_fraction() -> f64 {
        0.5
    }
    pub fn knot_interval_s() -> f64 {
        0.5
    }
}

/// Where the pan-tilt head stands, and how it carries its cameras.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HeadFile {
    /// Intersection of the pan and tilt axes, world metres.
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Written only when it is not the default, so that a shared head's hash stays as it was.
    #[serde(default, skip_serializing_if = "HeadKind::is_shared")]
    pub kind: HeadKind,
    /// What the software gets wrong of a vergence head's bar (`[head.pose_error]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_error: Option<PoseErrorFile>,
}

/// `[head] kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadKind {
    /// One pan-tilt-zoom unit carrying a rectified rig (`camera.baseline_m`).
    #[default]
    Shared,
    /// Two pan-tilt-zoom cameras, each on its own mount (`[cameras.left]`, `[cameras.right]`).
    Independent,
    /// One tilting bar of length `camera.baseline_m` carrying a pan axis per camera.
    Vergence,
}

impl HeadKind {
    pub fn is_shared(&self) -> bool {
        *self == HeadKind::Shared
    }
}

/// `[cameras.left]` and `[cameras.right]` of an independent head.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CamerasFile {
    pub left: CameraMountFile,
    pub right: CameraMountFile,
}

/// One camera of an independent head: where its mount stands and how it is turned, and its
/// axes. `[cameras.left.axes.pan]` (and so on) lists only what differs from `[axes.pan]`: the
/// reader fills in the rest from the shared table before this is read.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMountFile {
    /// Where the camera's pan and tilt axes cross, world metres.
    pub position_m: [f64; 3],
    /// The mount's zero pose turned right (about world up), degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// ... then up (about the mount's right axis), degrees.
    #[serde(default)]
    pub pitch_deg: f64,
    /// ... then clockwise about its forward axis, degrees.
    #[serde(default)]
    pub roll_deg: f64,
    /// The shared `[axes]` with this camera's differences applied.
    pub axes: AxesFile,
    /// What the software gets wrong about this camera's pose (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_error: Option<PoseErrorFile>,
}

/// `[cameras.SIDE.pose_error]`: believed minus true mount position and orientation, and the
/// pan and tilt encoders' step.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PoseErrorFile {
    #[serde(default)]
    pub position_m: [f64; 3],
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default)]
    pub pitch_deg: f64,
    #[serde(default)]
    pub roll_deg: f64,
    #[serde(default)]
    pub encoder_step_deg: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AxesFile {
    pub pan: AxisFile,
    pub tilt: AxisFile,
    pub zoom: AxisFile,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveKind {
    /// The paper's PT1 process `Km / (1 + Tm s)`.
    Pt1,
    /// A physical DC motor (R, L, Kt, Ke, J, b, gear) closing to position.
    DcMotor,
}

/// One axis: inner PI controller, drive, and limits. Positions are degrees for pan and tilt and
/// the zoom factor for zoom; rates are those units per second.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AxisFile {
    pub kc: f64,
    pub tc_s: f64,
    #[serde(default = "pt1")]
    pub drive: DriveKind,
    #[serde(default)]
    pub km: Option<f64>,
    #[serde(default)]
    pub tm_s: Option<f64>,
    #[serde(default)]
    pub dc_motor: Option<DcMotorFile>,
    /// Controller output limit (+-), in controller units (volts for the DC motor).
    #[serde(default = "defaults::infinity")]
    pub u_max: f64,
    #[serde(default = "defaults::true_")]
    pub anti_windup: bool,
    #[serde(default = "neg_infinity")]
    pub min: f64,
    #[serde(default = "defaults::infinity")]
    pub max: f64,
    #[serde(default = "defaults::infinity")]
    pub rate_max: f64,
    #[serde(default)]
    pub initial: Option<f64>,
}

fn pt1() -> DriveKind {
    DriveKind::Pt1
}

fn neg_infinity() -> f64 {
    f64::NEG_INFINITY
}

/// Physical DC motor parameters as written (SI units); validated into
/// [`super::DcMotor`].
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotorFile {
    pub r_ohm: f64,
    pub l_h: f64,
    pub kt_nm_a: f64,
    pub ke_v_s_rad: f64,
    pub j_kg_m2: f64,
    pub b_nm_s_rad: f64,
    #[serde(default = "defaults::one")]
    pub gear_ratio: f64,
    #[serde(default = "defaults::infinity")]
    pub v_max: f64,
    #[serde(default = "defaults::infinity")]
    pub i_max_a: f64,
    /// Velocity feedback gain, volts per (load unit per second).
    #[serde(default)]
    pub kv: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OuterFile {
    /// A law kind of the law registry (`paper`, `look_at`, `pi`, or one a crate registered).
    pub law: String,
    pub kp: f64,
    #[serde(default)]
    pub ki_per_s: f64,
    /// The law's own parameters (`[outer.params]`), checked by the law's kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<toml::Table>,
    /// Target-motion prediction with velocity feedforward (`look_at` and `pi`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predictor: Option<PredictorFile>,
    #[serde(default = "current_focal")]
    pub pixel_to_angle: PixelToAngleKind,
    #[serde(default = "defaults::one")]
    pub calibration_zoom: f64,
    #[serde(default)]
    pub zoom: ZoomLawFile,
}

/// `[outer.predictor]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PredictorFile {
    #[serde(default)]
    pub kind: PredictorKindFile,
    /// alpha_beta: position gain, (0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// alpha_beta: rate gain, (0, 4 - 2 alpha).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// kalman: standard deviation of the target's (white) angular acceleration, deg/s^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_sigma_deg_s2: Option<f64>,
    /// kalman: standard deviation of a measured angle, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub meas_sigma_deg: Option<f64>,
    /// `"latency"` (each measurement's own dead-time) or a fixed time in s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<HorizonFile>,
    /// Velocity lead, s (default: the axis loop's own velocity lag).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lead_s: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PredictorKindFile {
    #[default]
    None,
    AlphaBeta,
    Kalman,
}

/// `horizon = "latency"` or a number of seconds.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum HorizonFile {
    Seconds(f64),
    Word(String),
}

fn current_focal() -> PixelToAngleKind {
    PixelToAngleKind::CurrentFocal
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZoomLawFile {
    #[serde(default)]
    pub mode: ZoomModeKind,
    #[serde(default = "half")]
    pub kp: f64,
    #[serde(default = "forty")]
    pub target_radius_px: f64,
}

impl Default for ZoomLawFile {
    fn default() -> Self {
        Self {
            mode: ZoomModeKind::Off,
            kp: half(),
            target_radius_px: forty(),
        }
    }
}

fn half() -> f64 {
    0.5
}

fn forty() -> f64 {
    40.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LatencyKind {
    Fixed,
    Trace,
    Lognormal,
    Uniform,
    Measured,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyFile {
    pub kind: LatencyKind,
    #[serde(default)]
    pub tau_s: Option<f64>,
    #[serde(default)]
    pub sigma: Option<f64>,
    #[serde(default)]
    pub min_s: Option<f64>,
    #[serde(default)]
    pub max_s: Option<f64>,
    #[serde(default)]
    pub path: Option<String>,
    #[serde(default = "defaults::one")]
    pub scale: f64,
    #[serde(default)]
    pub offset_s: f64,
    #[serde(default)]
    pub processing: ProcessingKind,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    #[serde(default)]
    pub model: CameraModelKind,
    /// A speed switch that changes no result: left out of the resolved scenario and its hash,
    /// so `summary.json` and the hash are the same either way.
    #[serde(default, skip_serializing)]
    pub render: RenderMode,
    #[serde(default = "defaults::frame_rate_hz")]
    pub frame_rate_hz: f64,
    #[serde(default = "defaults::width_px")]
    pub width_px: u32,
    #[serde(default = "defaults::height_px")]
    pub height_px: u32,
    #[serde(default = "defaults::hfov_deg")]
    pub hfov_deg: f64,
    #[serde(default = "defaults::baseline_m")]
    pub baseline_m: f64,
    #[serde(default)]
    pub pixel_noise_px: f64,
    #[serde(default)]
    pub k1: f64,
    #[serde(default)]
    pub k2: f64,
}

impl Default for CameraFile {
    fn default() -> Self {
        Self {
            model: CameraModelKind::Ideal,
            render: RenderMode::OnDemand,
            frame_rate_hz: defaults::frame_rate_hz(),
            width_px: defaults::width_px(),
            height_px: defaults::height_px(),
            hfov_deg: defaults::hfov_deg(),
            baseline_m: defaults::baseline_m(),
            pixel_noise_px: 0.0,
            k1: 0.0,
            k2: 0.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    #[serde(default = "defaults::object_radius_m")]
    pub radius_m: f64,
    pub trajectory: TrajectoryFile,
}

/// An object trajectory; `kind` picks which of the other keys apply.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryFile {
    /// Fixed point, given as a position or as a bearing and distance from the head.
    Static {
        #[serde(default)]
        position_m: Option<[f64; 3]>,
        #[serde(default)]
        pan_deg: Option<f64>,
        #[serde(default)]
        tilt_deg: Option<f64>,
        #[serde(default)]
        distance_m: Option<f64>,
    },
    /// Constant velocity from a start point.
    Linear {
        position_m: [f64; 3],
        velocity_m_s: [f64; 3],
    },
    /// Horizontal circle around a centre.
    Circle {
        centre_m: [f64; 3],
        radius_m: f64,
        period_s: f64,
        #[serde(default)]
        phase_deg: f64,
    },
    /// `position + amplitude * sin(2 pi f t + phase)` per coordinate.
    Sinusoid {
        position_m: [f64; 3],
        amplitude_m: [f64; 3],
        frequency_hz: f64,
        #[serde(default)]
        phase_deg: f64,
    },
    /// Smooth cubic spline through `[t_s, x, y, z]` points; holds the last point afterwards.
    Waypoints { points: Vec<[f64; 4]> },
    /// Seeded random walk of the velocity, smoothed into a C1 path.
    RandomWalk {
        position_m: [f64; 3],
        /// Velocity diffusion, m/s per sqrt(s).
        sigma_m_s: f64,
        #[serde(default = "defaults::knot_interval_s")]
        knot_interval_s: f64,
        /// Maximum speed, m/s (the walk's velocity is clamped to it).
        #[serde(default = "defaults::infinity")]
        max_speed_m_s: f64,
        /// Axes the walk moves along (`[1, 1, 0]`: horizontal only).
        #[serde(default = "horizontal")]
        axes_mask: [f64; 3],
    },
}

fn horizontal() -> [f64; 3] {
    [1.0, 1.0, 0.0]
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LogFile {
    /// Write one time-series row every this many physics steps.
    #[serde(default = "one_u32")]
    pub every_n_steps: u32,
    /// Write PNG plots next to the CSV.
    #[serde(default = "defaults::true_")]
    pub plots: bool,
    /// `avsim run` writes `animation.gif` (both eyes with the project's overlays).
    #[serde(default, skip_serializing_if = "is_false")]
    pub animation: bool,
    /// One animation frame every this many camera frames.
    #[serde(
        default = "default_animation_every_n_frames",
        skip_serializing_if = "is_default_animation_every_n_frames"
    )]
    pub animation_every_n_frames: u32,
    /// Width of each eye's image in the animation, pixels (the height follows the camera's
    /// aspect ratio).
    #[serde(
        default = "default_animation_width_px",
        skip_serializing_if = "is_default_animation_width_px"
    )]
    pub animation_width_px: u32,
    /// Most frames in the animation: a longer run is decimated evenly (every m-th of the
    /// frames `animation_every_n_frames` picks), and the run's summary says which were kept.
    #[serde(
        default = "default_animation_max_frames",
        skip_serializing_if = "is_default_animation_max_frames"
    )]
    pub animation_max_frames: u32,
}

impl Default for LogFile {
    fn default() -> Self {
        Self {
            every_n_steps: 1,
            plots: true,
            animation: false,
            animation_every_n_frames: default_animation_every_n_frames(),
            animation_width_px: default_animation_width_px(),
            animation_max_frames: default_animation_max_frames(),
        }
    }
}

// The animation keys are left out of the resolved scenario (and so of its hash) while they
// have their defaults: scenarios written before them keep their hashes.
fn is_false(v: &bool) -> bool {
    !*v
}

fn is_default_animation_every_n_frames(v: &u32) -> bool {
    *v == default_animation_every_n_frames()
}

fn is_default_animation_width_px(v: &u32) -> bool {
    *v == default_animation_width_px()
}

/// Default of `log.animation_every_n_frames`.
pub fn default_animation_every_n_frames() -> u32 {
    1
}

fn is_default_animation_max_frames(v: &u32) -> bool {
    *v == default_animation_max_frames()
}

/// Default of `log.animation_max_frames`.
pub fn default_animation_max_frames() -> u32 {
    crate::model::log::DEFAULT_ANIMATION_MAX_FRAMES
}

/// Default of `log.animation_width_px`.
pub fn default_animation_width_px() -> u32 {
    320
}

fn one_u32() -> u32 {
    1
}

/// Thresholds of the stability verdict (see `sim::stability`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityFile {
    /// Envelope growth rate above which the loop is called unstable, 1/s.
    #[serde(default = "defaults::growth_per_s")]
    pub growth_per_s: f64,
    /// Oscillations smaller than this (degrees) are treated as settled.
    #[serde(default = "defaults::settle_tol_deg")]
    pub settle_tol_deg: f64,
    /// Fraction of the judged window with an axis at a limit that, with a sustained
    /// oscillation, makes a limit cycle.
    #[serde(default = "defaults::saturation_fraction")]
    pub saturation_fraction: f64,
    /// Fraction of lost frames in the judged window that counts as a lost target.
    #[serde(default = "defaults::lost_fraction")]
    pub lost_fraction: f64,
}

impl Default for StabilityFile {
    fn default() -> Self {
        Self {
            growth_per_s: defaults::growth_per_s(),
            settle_tol_deg: defaults::settle_tol_deg(),
            saturation_fraction: defaults::saturation_fraction(),
            lost_fraction: defaults::lost_fraction(),
        }
    }
}

/// `[monte_carlo]`: what `avsim batch` draws for each run (see `sim::batch::monte_carlo`).
///
/// ```toml
/// [monte_carlo]
/// runs = 200                       # default for --runs
/// [monte_carlo.vary."axes.pan.km"]
/// dist = "normal"
/// mean = 1.0
/// std = 0.1
/// ```
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloFile {
    /// Number of runs when `avsim batch` is not given `--runs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<u64>,
    /// Give every run its own `seed`, derived from the scenario's seed and the run index
    /// (pixel noise, random latencies and random-walk trajectories then differ per run).
    #[serde(default = "defaults::true_")]
    pub vary_seed: bool,
    /// Distributions by scenario key, the dotted paths of `--set` (quote them as TOML keys:
    /// `[monte_carlo.vary."axes.pan.km"]`).
    #[serde(default)]
    pub vary: BTreeMap<String, DistFile>,
}

/// One distribution; `dist` picks which of the other keys apply.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistFile {
    /// Uniform on `[min, max)`.
    Uniform { min: f64, max: f64 },
    /// Normal with `mean` and standard deviation `std`.
    Normal { mean: f64, std: f64 },
    /// `median * exp(sigma * z)`, `z` standard normal (`sigma` is the std of the log).
    Lognormal { median: f64, sigma: f64 },
    /// One of `values` (any TOML values), with optional relative `weights`.
    Choice {
        values: Vec<toml::Value>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        weights: Option<Vec<f64>>,
    },
}
