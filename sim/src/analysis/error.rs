//! Typed errors of the loop analysis: every user-reachable failure is one of these, never a panic.

use crate::model::ErrorKind;
use thiserror::Error;

/// Why an analysis request was refused or could not be completed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// Dead time below zero: a vision system cannot answer before it captures.
    #[error("delay must be >= 0 s, got {} s", crate::fmt::short(*.0))]
    NegativeDelay(f64),
    /// A NaN or infinite number where a finite one is needed.
    #[error("{what} must be a finite number, got {}", crate::fmt::short(*value))]
    NonFinite {
        /// Which input was bad.
        what: &'static str,
        /// The value received.
        value: f64,
    },
    /// Pade order outside the supported 1..=20 (eq. (5) overflows f64 conditioning beyond).
    #[error("Pade order must be in 1..=20, got {0}")]
    PadeOrder(usize),
    /// Axis name that the head does not have.
    #[error(transparent)]
    UnknownAxis(#[from] crate::model::UnknownAxis),
    /// A loop structure the linear analysis cannot represent.
    #[error("loop not covered by the analysis: {0}")]
    LoopNotCovered(String),
    /// A number outside the range the analysis takes ([`super::inputs`]), by its key.
    #[error("{key} = {value} is outside the analysis' range {range}")]
    OutOfRange {
        /// The scenario key or input named (e.g. `outer.kp`).
        key: String,
        /// The value received, as written in the message.
        value: String,
        /// The range taken, in words.
        range: String,
    },
    /// Any other out-of-range or inconsistent input.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// An inner loop's parameter out of its range (the model's one check,
    /// [`crate::model::InnerLoop::check`], which the scenario's validation uses too).
    #[error("invalid input: inner loop {} {}", .0.field, .0.message)]
    InnerLoop(crate::model::FieldError),
    /// A numerical algorithm failed to converge (reported instead of returning garbage).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl AnalysisError {
    /// A numerical failure is the run's; everything else is refused input.
    pub fn kind(&self) -> ErrorKind {
        match self {
            AnalysisError::NegativeDelay(_)
            | AnalysisError::NonFinite { .. }
            | AnalysisError::PadeOrder(_)
            | AnalysisError::UnknownAxis(_)
            | AnalysisError::LoopNotCovered(_)
            | AnalysisError::OutOfRange { .. }
            | AnalysisError::InvalidInput(_)
            | AnalysisError::InnerLoop(_) => ErrorKind::Input,
            AnalysisError::Numerical(_) => ErrorKind::Runtime,
        }
    }

    /// Whether the user's input caused it (CLI exit code 2) rather than a numerical failure.
    pub fn is_input_error(&self) -> bool {
        self.kind() == ErrorKind::Input
    }
}

/// Result alias for the analysis modules.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// Rejects NaN and infinities with a named error.
pub fn finite(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(AnalysisError::NonFinite { what, value })
    }
}

/// Validates a time that must be finite and positive (a frame period, a physics step).
pub fn positive_time(what: &'static str, value: f64) -> Result<f64> {
    finite(what, value)?;
    if value <= 0.0 {
        return Err(AnalysisError::InvalidInput(format!(
            "{what} must be > 0 s, got {}",
            crate::fmt::short(value)
        )));
    }
    Ok(value)
}

/// Validates a dead time: finite and non-negative.
pub fn check_delay(tau: f64) -> Result<f64> {
    finite("delay", tau)?;
    if tau < 0.0 {
        Err(AnalysisError::NegativeDelay(tau))
    } else {
        Ok(tau)
    }
}
