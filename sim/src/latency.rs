//! Per-frame vision latency `tau_k`: fixed, replayed from a trace, drawn from a distribution,
//! or measured on the wall clock (`tau = scale * L + offset`).

use crate::scenario::{Latency, LatencySource};
use crate::SimError;

pub use crate::scenario::schedule::{frame_step, trace_values_needed};
pub use crate::scenario::trace::{
    read_trace, read_trace_from, TraceError, MAX_TRACE_BYTES, MAX_TRACE_LINE_BYTES,
    MAX_TRACE_VALUES,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal, Uniform};

/// Draws one latency per processed frame, in processing order.
#[derive(Debug, Clone)]
pub struct LatencyModel {
    config: Latency,
    rng: ChaCha8Rng,
    next_trace: usize,
}

impl LatencyModel {
    pub fn new(config: &Latency, seed: u64) -> Self {
        Self {
            config: config.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6c61_7465_6e63_7921),
            next_trace: 0,
        }
    }

    /// Whether the model needs a wall-clock measurement of the pipeline.
    pub fn is_measured(&self) -> bool {
        matches!(self.config.source, LatencySource::Measured)
    }

    /// Latency of the next processed frame; `measured_s` is the pipeline's wall-clock time.
    pub fn next(&mut self, frame: u64, measured_s: Option<f64>) -> Result<f64, SimError> {
        Ok(match &self.config.source {
            LatencySource::Fixed { tau_s } => *tau_s,
            LatencySource::Lognormal { median_s, sigma } => {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                median_s * (sigma * z).exp()
            }
            LatencySource::Uniform { min_s, max_s } => {
                if max_s > min_s {
                    Uniform::new(*min_s, *max_s)
                        .map_err(|e| SimError::Config(e.to_string()))?
                        .sample(&mut self.rng)
                } else {
                    *min_s
                }
            }
            LatencySource::Trace { values_s, path } => {
                let v = values_s.get(self.next_trace).copied().ok_or_else(|| {
                    SimError::TraceExhausted {
                        path: path.clone(),
                        len: values_s.len(),
                        frame,
                    }
                })?;
                self.next_trace += 1;
                v
            }
            LatencySource::Measured => {
                let l = measured_s.ok_or_else(|| {
                    SimError::Config(
                        "latency.kind = \"measured\" needs a measurement source that is timed \
                         (camera.model = \"rendered\" with a vision pipeline)"
                            .into(),
                    )
                })?;
                self.config.scale * l + self.config.offset_s
            }
        })
    }
}
