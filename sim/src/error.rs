//! The engine's error: what stopped a run or its set-up, and whether the input caused it.

pub use crate::model::ErrorKind;
use std::path::PathBuf;

/// Errors of a simulation run (scenario errors have their own type).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// `state` says in words which axis went bad and its values (see `engine`).
    #[error("numerical breakdown at t = {} s: {state}", crate::model::short(*t_s))]
    NumericalBreakdown { t_s: f64, state: String },
    #[error("latency trace {} has {len} values; frame {frame} needs one more", path.display())]
    TraceExhausted {
        path: PathBuf,
        len: usize,
        frame: u64,
    },
    /// `latency.kind = "measured"` with a source whose frames are not timed.
    #[error(
        "latency.kind = \"measured\" needs a measurement source that is timed \
         (camera.model = \"rendered\" with a vision pipeline)"
    )]
    UntimedSource,
    /// A source that only replays recorded frames was asked to measure one.
    #[error("the `{source_name}` source measures nothing (it replays recorded frames)")]
    NotObservable { source_name: &'static str },
    /// A uniform latency whose range the sampler refuses.
    #[error("latency: cannot draw from {min_s}..{max_s} s: {source}")]
    LatencyRange {
        min_s: f64,
        max_s: f64,
        #[source]
        source: rand_distr::uniform::Error,
    },
    /// The outer law refused its parameters.
    #[error("outer law: {0}")]
    Law(#[from] crate::control::LawError),
    /// A loop was given laws in code for a number of laws its head does not run (`cameras`:
    /// how many it runs).
    #[error(
        "{given} laws were given for a head that runs {cameras}: one per camera (left first; \
         a vergence head's version, then vergence), or none for the scenario's law"
    )]
    LawCount { given: usize, cameras: usize },
    /// The outer law failed while the loop ran (a plugin's error).
    #[error("outer law at t = {t_s} s: {source}")]
    LawFailed {
        t_s: f64,
        #[source]
        source: crate::control::LawError,
    },
    /// The vision stages cannot form a pipeline.
    #[error(transparent)]
    Pipeline(#[from] vision::registry::ConfigError),
    /// The camera's exposure reaches further back than the pose history keeps.
    #[error(
        "the camera's exposure looks back {lookback_s} s, {steps} physics steps of {dt_s} s; \
         at most {max} are kept (shorten the exposure or lengthen dt_s)"
    )]
    ExposureTooLong {
        lookback_s: f64,
        steps: f64,
        dt_s: f64,
        max: usize,
    },
    /// More frames in flight at once than the delay line holds.
    #[error(
        "more than {max} frames in flight at once (frame {frame} has a latency of {latency_s} \
         s); lower the latency or the frame rate"
    )]
    TooManyInFlight {
        max: usize,
        frame: u64,
        latency_s: f64,
    },
    /// A `render --at` snapshot of this camera would take more memory than allowed.
    #[error(
        "camera.width_px x camera.height_px = {width} x {height} would take about {:.1} GiB to \
         render and write (about {} bytes per pixel), more than the limit of {} GiB for a \
         snapshot: lower camera.width_px or camera.height_px",
        *bytes as f64 / f64::from(1u32 << 30),
        crate::model::camera::SNAPSHOT_BYTES_PER_PIXEL,
        crate::model::camera::MAX_SNAPSHOT_BYTES >> 30
    )]
    SnapshotTooLarge { width: u32, height: u32, bytes: u64 },
    /// An instant asked for lies outside the run.
    #[error(transparent)]
    OutsideRun(#[from] OutsideRun),
    /// The analysis of the run's loop failed or refused it.
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
    /// A report could not be serialised.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// An observer of the run (a writer, a user's recorder) refused a record.
    #[error("{0}")]
    Observer(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The vision pipeline failed on a frame.
    #[error("vision: frame {frame}: {source}")]
    Vision {
        frame: u64,
        #[source]
        source: vision::pipeline::PipelineError,
    },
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

/// The instant asked for lies outside the run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the instant must lie within the run, 0..={} s, got {}",
    crate::model::short(*duration_s),
    crate::model::short(*t_s)
)]
pub struct OutsideRun {
    pub t_s: f64,
    pub duration_s: f64,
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
            | SimError::UntimedSource
            | SimError::NotObservable { .. }
            | SimError::LatencyRange { .. }
            | SimError::Render(_)
            | SimError::Law(_)
            | SimError::Pipeline(_)
            | SimError::ExposureTooLong { .. }
            | SimError::TooManyInFlight { .. }
            | SimError::SnapshotTooLarge { .. }
            | SimError::OutsideRun(_) => ErrorKind::Input,
            SimError::Analysis(e) => e.kind(),
            SimError::NumericalBreakdown { .. }
            | SimError::TraceExhausted { .. }
            | SimError::Json(_)
            | SimError::LawFailed { .. }
            | SimError::LawCount { .. }
            | SimError::Observer(_)
            | SimError::Vision { .. }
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
