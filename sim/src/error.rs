//! The engine's error: what stopped a run or its set-up, and whether the input caused it.

pub use crate::model::ErrorKind;
use std::path::PathBuf;

/// Errors of a simulation run (scenario errors have their own type).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("numerical breakdown at t = {t_s} s: {state}")]
    NumericalBreakdown { t_s: f64, state: String },
    #[error("latency trace {} has {len} values; frame {frame} needs one more", path.display())]
    TraceExhausted {
        path: PathBuf,
        len: usize,
        frame: u64,
    },
    #[error("{0}")]
    Config(String),
    /// The outer law refused its parameters.
    #[error("outer law: {0}")]
    Law(#[from] crate::control::LawError),
    /// The run would exceed a documented bound (frames in flight, pose history).
    #[error("{0}")]
    Limit(String),
    #[error("vision: {0}")]
    Vision(String),
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("plot {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
    /// The renderer refused the scene or the camera, or cannot read its backdrop.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
}

impl SimError {
    /// Whether the error is the user's input (exit code 2) rather than a run-time failure.
    pub fn is_input_error(&self) -> bool {
        self.kind() == ErrorKind::Input
    }

    /// The input's fault (a scenario, a law's parameters, a limit the input passes) or the
    /// run's (a numerical breakdown, an exhausted trace, the pipeline, I/O).
    pub fn kind(&self) -> ErrorKind {
        match self {
            SimError::Scenario(_)
            | SimError::Config(_)
            | SimError::Render(_)
            | SimError::Law(_)
            | SimError::Limit(_) => ErrorKind::Input,
            SimError::NumericalBreakdown { .. }
            | SimError::TraceExhausted { .. }
            | SimError::Vision(_)
            | SimError::Io { .. }
            | SimError::Plot { .. } => ErrorKind::Runtime,
        }
    }
}

/// An error with its causes, `a: b: c`, as one line (as the CLI prints it).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
