//! Where each frame's dead-time comes from, and how frames are processed.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where each frame's latency comes from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Latency {
    pub source: LatencySource,
    /// `tau = scale * L + offset` for measured latency.
    pub scale: f64,
    pub offset_s: f64,
    pub processing: ProcessingKind,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LatencySource {
    Fixed {
        tau_s: f64,
    },
    /// One latency per frame, replayed in order.
    Trace {
        path: PathBuf,
        #[serde(skip)]
        values_s: Vec<f64>,
    },
    /// Lognormal with median `tau_s` and shape `sigma`.
    Lognormal {
        median_s: f64,
        sigma: f64,
    },
    Uniform {
        min_s: f64,
        max_s: f64,
    },
    /// Wall-clock time of the vision pipeline.
    Measured,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ProcessingKind {
    /// One vision worker: a frame that arrives while it is busy is dropped.
    #[default]
    SingleWorker,
    /// Every frame is processed; several may be in flight.
    Pipelined,
}
