//! Typed errors of the loop analysis: every user-reachable failure is one of these, never a panic.

mod breakdown;
mod refusal;
mod uncovered;

pub use breakdown::Breakdown;
pub use refusal::Refusal;
pub use uncovered::Uncovered;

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
    /// A camera or loop the scenario's head does not have (`--camera`, `--axis vergence`).
    #[error("{0}")]
    NotOnThisHead(String),
    /// A loop structure the linear analysis cannot represent.
    #[error("loop not covered by the analysis: {0}")]
    LoopNotCovered(Uncovered),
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
    /// Any other out-of-range or inconsistent input, or a request too large to compute.
    #[error("invalid input: {0}")]
    InvalidInput(Refusal),
    /// An inner loop's parameter out of its range (the model's one check,
    /// [`crate::model::InnerLoop::check`], which the scenario's validation uses too).
    #[error("invalid input: inner loop {} {}", .0.field, .0.message)]
    InnerLoop(crate::model::FieldError),
    /// A numerical algorithm failed to converge (reported instead of returning garbage).
    #[error("numerical failure: {0}")]
    Numerical(Breakdown),
}

impl AnalysisError {
    /// A numerical failure is the run's; everything else is refused input.
    pub fn kind(&self) -> ErrorKind {
        match self {
            AnalysisError::NegativeDelay(_)
            | AnalysisError::NonFinite { .. }
            | AnalysisError::PadeOrder(_)
            | AnalysisError::UnknownAxis(_)
            | AnalysisError::NotOnThisHead(_)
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
        return Err(AnalysisError::InvalidInput(Refusal::NotPositive {
            what,
            unit: "s",
            value,
        }));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmt::short;

    #[test]
    fn typed_messages_read_as_the_formatted_ones_did() {
        let (tau, w_r, n, t, dt) = (-1e300, 12345.678, 6.5e7, 0.04, 0.001);
        let cases: Vec<(AnalysisError, String)> = vec![
            (
                positive_time("frame period", tau).unwrap_err(),
                format!(
                    "invalid input: frame period must be > 0 s, got {}",
                    short(tau)
                ),
            ),
            (
                AnalysisError::InvalidInput(Refusal::NotPositive {
                    what: "phase tolerance",
                    unit: "deg",
                    value: tau,
                }),
                // Extreme numbers in exponent form, as everywhere a person reads them.
                "invalid input: phase tolerance must be > 0 deg, got -1e300".to_string(),
            ),
            (
                AnalysisError::InvalidInput(Refusal::JitterGrid {
                    tau_s: 2.5e-7,
                    w_rad_s: w_r,
                    needed: n,
                    most: 50_000_000,
                }),
                format!(
                    "invalid input: jitter margin at {} s: resolving the delay's ripple up to \
                     {w_r:.3e} rad/s needs {n:.3e} frequencies (most 50000000)",
                    short(2.5e-7)
                ),
            ),
            (
                AnalysisError::InvalidInput(Refusal::MethodOfSteps {
                    tau_s: 1e-7,
                    steps: n,
                    t_end_s: 10.0,
                    most: 5e7,
                }),
                format!(
                    "invalid input: the method of steps needs steps no longer than the delay \
                     ({} s): {n:.3e} steps over 10 s, more than {:.0e}",
                    short(1e-7),
                    5e7
                ),
            ),
            (
                AnalysisError::InvalidInput(Refusal::NoScheduleCycle {
                    t_frame_s: t,
                    dt_s: dt,
                    most: 10_000,
                }),
                format!(
                    "invalid input: the frame period {t} s does not repeat on the physics-step \
                     grid ({dt} s) within 10000 frames"
                ),
            ),
            (
                AnalysisError::InvalidInput(Refusal::StepInfoLimits {
                    threshold: 0.02,
                    rise: (0.1, 0.9),
                }),
                "invalid input: bad step_info limits: threshold 0.02, rise (0.1, 0.9)".into(),
            ),
            (
                AnalysisError::Numerical(Breakdown::AtDelay {
                    tau_s: 1e-5,
                    cause: Box::new(Breakdown::NoSignChange {
                        a: 1.0,
                        b: 2.0,
                        fa: 0.5,
                        fb: 0.25,
                    }),
                }),
                format!(
                    "numerical failure: at delay {} s: no sign change on [{:.6e}, {:.6e}] \
                     (f = {:.3e}, {:.3e})",
                    short(1e-5),
                    1.0,
                    2.0,
                    0.5,
                    0.25
                ),
            ),
            (
                AnalysisError::LoopNotCovered(Uncovered::NoLinearModel { law: "bang".into() }),
                "loop not covered by the analysis: law `bang` has no linear model".into(),
            ),
        ];
        for (e, want) in cases {
            assert_eq!(e.to_string(), want);
        }
    }
}
