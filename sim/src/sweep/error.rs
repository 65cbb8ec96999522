//! What stops a sweep, and whether the input caused it.

use crate::model::ErrorKind;
use crate::param::ParamError;
use crate::scenario::ScenarioError;
use crate::SimError;
use std::path::PathBuf;

/// Errors of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Param(#[from] crate::param::ParamError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A point's scenario is bad; the message holds the scenario error whole (not chained,
    /// so that it is said once).
    #[error("sweep point {point} ({values}): {error}")]
    Point {
        point: usize,
        values: String,
        error: ScenarioError,
    },
    /// A sweep of no scenario file.
    #[error("no scenario file given")]
    NoScenario,
    /// The worker threads would not start.
    #[error(transparent)]
    Pool(#[from] crate::workers::PoolError),
    #[error("latency budget {}: {message}", path.display())]
    Budget { path: PathBuf, message: String },
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl SweepError {
    /// The request parameter the error is about, if it is one.
    pub fn param(&self) -> Option<&ParamError> {
        match self {
            SweepError::Param(p) => Some(p),
            _ => None,
        }
    }

    /// Whether the error is the user's input (exit code 2).
    pub fn is_input_error(&self) -> bool {
        self.kind() == ErrorKind::Input
    }

    /// The input's fault or the run's; a run's error says for itself.
    pub fn kind(&self) -> ErrorKind {
        match self {
            SweepError::Scenario(_)
            | SweepError::Point { .. }
            | SweepError::NoScenario
            | SweepError::Param(_)
            | SweepError::Budget { .. } => ErrorKind::Input,
            SweepError::Sim(e) => e.kind(),
            SweepError::Io { .. } | SweepError::Pool(_) => ErrorKind::Runtime,
        }
    }
}
