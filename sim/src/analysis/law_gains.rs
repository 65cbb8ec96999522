//! The outer law as a sampled controller: the gains the frame-rate analyses read.

use super::error::{AnalysisError, Refusal, Result};
use super::model::LoopModel;
use crate::model::LinearLaw;

/// The outer law as a sampled controller at frame period `t`:
/// `u_k = cc xi_{k-1} - g (C x_k)`, `xi_k = xi_{k-1} - bc (C x_k)` (`nc` = 1 with an integral).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawGains {
    /// Proportional feedback gain on the measured output.
    pub g: f64,
    /// Controller states (1 for the `pi` law).
    pub nc: usize,
    /// Integral gain on the accumulated error.
    pub cc: f64,
    /// Integral increment per unit output.
    pub bc: f64,
}

/// [`LawGains`] of a model; the PI integral accumulates `T e_k` per arrival, as the
/// simulator's law does.
pub fn law_gains(model: &LoopModel, t: f64) -> Result<LawGains> {
    let s = model.error_scale;
    let (g, nc, cc, bc) = match model.outer {
        LinearLaw::Smith { .. } => return Err(AnalysisError::InvalidInput(Refusal::SampledSmith)),
        LinearLaw::Paper { kp } => (kp * s, 0, 0.0, 0.0),
        LinearLaw::LookAt { kp } => (kp * s - 1.0, 0, 0.0, 0.0),
        LinearLaw::Pi { kp, ki_per_s } => (s * (kp + ki_per_s * t), 1, ki_per_s, s * t),
    };
    Ok(LawGains { g, nc, cc, bc })
}
