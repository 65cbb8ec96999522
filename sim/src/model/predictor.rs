//! A validated `[outer.predictor]`: which target-motion filter, its horizon and lead (the
//! filter itself is `crate::control::predictor`).

use serde::Serialize;

/// Which filter estimates the target's motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PredictorKind {
    /// No prediction (the law as it is).
    None,
    /// `x += alpha r`, `v += beta r / h` with the residual `r` of the constant-velocity
    /// prediction over the interval `h` between captures.
    AlphaBeta { alpha: f64, beta: f64 },
    /// Constant-velocity Kalman filter: white (piecewise constant) acceleration of standard
    /// deviation `accel_sigma_rad_s2`, measurement noise `meas_sigma_rad`.
    Kalman {
        accel_sigma_rad_s2: f64,
        meas_sigma_rad: f64,
    },
}

/// How far ahead the estimate at capture is carried at the arrival.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Horizon {
    /// Each measurement's own dead-time (arrival minus capture).
    Latency,
    /// A fixed time, s.
    Fixed(f64),
}

/// A validated `[outer.predictor]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PredictorSpec {
    pub kind: PredictorKind,
    pub horizon: Horizon,
    /// Velocity lead, s; `None`: the axis loop's own velocity lag (from its model).
    pub lead_s: Option<f64>,
}

impl Default for PredictorSpec {
    fn default() -> Self {
        Self {
            kind: PredictorKind::None,
            horizon: Horizon::Latency,
            lead_s: None,
        }
    }
}

impl PredictorSpec {
    /// True when a filter is configured.
    pub fn is_active(&self) -> bool {
        !matches!(self.kind, PredictorKind::None)
    }
}
