//! avsim's engine: head axes, outer controllers, dead-time, trajectories, the closed loop,
//! metrics, output files and plots. The CLI is a thin layer over this crate.

pub mod analysis;
pub mod animation;
pub mod axis;
pub mod batch;
pub mod control;
pub mod delay;
pub mod engine;
pub mod evaluate;
pub mod latency;
pub mod metrics;
pub mod model;
pub use model::fmt;
pub mod output;
pub mod param;
pub mod plot;
pub mod render;
pub mod rendered;
pub mod report;
pub mod result_dirs;
pub mod scenario;
pub mod snapshot;
pub mod source;
pub mod stability;
pub mod sweep;
pub mod trajectory;
pub mod workers;

use std::path::PathBuf;

/// Errors of a simulation run (scenario errors have their own type).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    /// `state` says in words which axis went bad and its values (see `engine`).
    #[error("numerical breakdown at t = {} s: {state}", crate::fmt::short(*t_s))]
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
    Law(#[from] control::LawError),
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
    Render(#[from] render::RenderError),
}

impl SimError {
    /// Whether the error is the user's input (exit code 2) rather than a run-time failure.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            SimError::Scenario(_)
                | SimError::Config(_)
                | SimError::Render(_)
                | SimError::Law(_)
                | SimError::Limit(_)
        )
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

/// Builds the measurement source a scenario asks for.
pub fn make_source(
    scenario: &scenario::Scenario,
) -> Result<Box<dyn source::MeasurementSource>, SimError> {
    let mut rig = scenario.camera.rig;
    rig.head_position = scenario.head_position_m;
    match scenario.camera.model {
        scenario::CameraModelKind::Ideal => Ok(Box::new(source::IdealCamera::new(
            rig,
            scenario.object.radius_m,
            scenario.camera.pixel_noise_px,
            scenario.seed,
        ))),
        scenario::CameraModelKind::Rendered => {
            Ok(Box::new(rendered::RenderedPipelineSource::new(scenario)?))
        }
    }
}
