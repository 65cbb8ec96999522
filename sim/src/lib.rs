//! avsim's engine: head axes, outer controllers, dead-time, trajectories, the closed loop,
//! metrics, output files and plots. The CLI is a thin layer over this crate.

pub mod analysis;
pub mod analyze;
pub mod animation;
pub mod atomic;
pub mod axis;
pub mod batch;
pub mod control;
pub mod delay;
pub mod engine;
pub mod error;
pub mod evaluate;
pub mod latency;
pub mod metrics;
pub mod model;
pub mod output;
pub mod param;
pub mod plot;
pub mod render;
pub mod report;
pub mod result_dirs;
pub mod scenario;
pub mod snapshot;
pub mod source;
pub mod stability;
pub mod sweep;
pub mod trajectory;
pub mod workers;

pub use error::{error_chain, ErrorKind, SimError};
pub use model::fmt;
pub use source::make_source;
