//! The outer (vision) loop's settings: the pan/tilt law with its parameters and predictor,
//! the pixel-to-angle conversion, the zoom law.

use super::predictor::PredictorSpec;
use serde::{Deserialize, Serialize};

/// The outer (vision) loop: the pan/tilt law (a plugin of the law registry), the
/// pixel-to-angle conversion and the zoom law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outer {
    pub law: LawSpec,
    pub pixel_to_angle: PixelToAngleKind,
    /// Zoom at which a `calibrated` pixel-to-angle gain was measured.
    pub calibration_zoom: f64,
    pub zoom: ZoomLaw,
    /// The law's linear form on pan and tilt, as its kind gives it from the spec (`None`: the
    /// law has none, and the analysis says so).
    #[serde(skip)]
    pub linear: [Option<LinearLaw>; 2],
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
            law: LawSpec::new("paper", 1.0),
            pixel_to_angle: PixelToAngleKind::CurrentFocal,
            calibration_zoom: 1.0,
            zoom: ZoomLaw::default(),
            linear: [Some(LinearLaw::Paper { kp: 1.0 }); 2],
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PixelToAngleKind {
    CurrentFocal,
    Calibrated,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoomModeKind {
    /// Zoom setpoint stays at the axis' initial value.
    #[default]
    Off,
    /// Desired zoom from the stereo depth: `zoom = target_radius_px * Z / (R * f_wide)`.
    Depth,
    /// Desired zoom from the apparent size: `zoom = zoom_at_capture * target_radius_px / r_px`.
    Size,
}

/// A validated `[outer]` law choice: the kind and its parameters. `kp` and `ki_per_s` are the
/// scenario's own keys (`outer.kp`, `outer.ki_per_s`); everything else a law needs comes
/// from the `[outer.params]` table, which the law's kind checks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawSpec {
    pub kind: String,
    /// Outer gain.
    pub kp: f64,
    /// Integral gain, 1/s (0 for laws without an integrator).
    pub ki_per_s: f64,
    /// `[outer.params]`: the law's own parameters.
    pub params: toml::Table,
    /// `[outer.predictor]`: target-motion prediction (`look_at` and `pi` only).
    pub predictor: PredictorSpec,
}

impl LawSpec {
    /// A built-in law with gain `kp` and no other parameters.
    pub fn new(kind: &str, kp: f64) -> Self {
        Self {
            kind: kind.to_string(),
            kp,
            ki_per_s: 0.0,
            params: toml::Table::new(),
            predictor: PredictorSpec::default(),
        }
    }
}

/// The linear form of an outer law, for the frequency-domain analysis: the structure the
/// law takes on the delayed measurement (a law kind maps its spec onto one of these, or has
/// none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinearLaw {
    /// `u = kp e(t - tau)`: the paper's Fig. 2.
    Paper {
        /// Outer gain.
        kp: f64,
    },
    /// `u = y(t_cap) + kp (r - y(t_cap))`: characteristic `1 + (kp - 1) Gcl e^{-s tau}`.
    LookAt {
        /// Outer gain.
        kp: f64,
    },
    /// `u = kp e + ki int e` over arriving measurements: `C(s) = kp + ki/s`.
    Pi {
        /// Proportional gain.
        kp: f64,
        /// Integral gain, 1/s.
        ki_per_s: f64,
    },
    /// Smith predictor around `C(s) = kp + ki/s` with the internal model `k Gcl(s)
    /// e^{-s tau_m}`: characteristic `1 + k C Gcl (1 - e^{-s tau_m}) + C Gcl e^{-s tau}`.
    Smith {
        /// Proportional gain.
        kp: f64,
        /// Integral gain, 1/s (0: proportional).
        ki_per_s: f64,
        /// `k`: the model's gain relative to the axis loop.
        model_gain_factor: f64,
        /// `tau_m`, s; `None`: the measurement's own dead-time (the model delay follows the
        /// loop's delay).
        assumed_delay_s: Option<f64>,
    },
}

impl LinearLaw {
    /// Short name as in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            LinearLaw::Paper { .. } => "paper",
            LinearLaw::LookAt { .. } => "look_at",
            LinearLaw::Pi { .. } => "pi",
            LinearLaw::Smith { .. } => "smith",
        }
    }

    /// The outer gain `kp`.
    pub fn kp(&self) -> f64 {
        match *self {
            LinearLaw::Paper { kp }
            | LinearLaw::LookAt { kp }
            | LinearLaw::Pi { kp, .. }
            | LinearLaw::Smith { kp, .. } => kp,
        }
    }
}
