//! Per-frame vision latency `tau_k`: fixed, replayed from a trace, drawn from a distribution,
//! or measured on the wall clock (`tau = scale * L + offset`).

use crate::scenario::{Latency, LatencySource};
use crate::SimError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal, Uniform};
use std::path::Path;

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

/// Reads the `latency_s` column of a CSV (e.g. `frames.csv` of an earlier run); rows with an
/// empty `latency_s` (dropped frames) are skipped. A file of bare numbers, one per line, is
/// accepted too. Errors are messages for the scenario error that names `latency.path`.
pub fn read_trace(path: &Path) -> Result<Vec<f64>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read latency trace {}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, first)) = lines.next() else {
        return Err(format!("latency trace {} is empty", path.display()));
    };
    let header: Vec<&str> = first.split(',').map(str::trim).collect();
    let (column, mut values) = match header.iter().position(|h| *h == "latency_s") {
        Some(c) => (c, Vec::new()),
        None if header.len() == 1 => match header[0].parse::<f64>() {
            Ok(v) => (0, vec![v]),
            Err(_) => return Err(format!("{}: no `latency_s` column", path.display())),
        },
        None => {
            return Err(format!(
                "{}: no `latency_s` column in the header",
                path.display()
            ))
        }
    };
    for (i, line) in lines {
        let cell = line.split(',').nth(column).map(str::trim).unwrap_or("");
        if cell.is_empty() {
            continue;
        }
        let v: f64 = cell
            .parse()
            .map_err(|_| format!("{}:{}: `{cell}` is not a number", path.display(), i + 1))?;
        if !(v >= 0.0 && v.is_finite()) {
            return Err(format!(
                "{}:{}: latency must be >= 0, got {v}",
                path.display(),
                i + 1
            ));
        }
        values.push(v);
    }
    if values.is_empty() {
        return Err(format!("latency trace {} has no values", path.display()));
    }
    Ok(values)
}
