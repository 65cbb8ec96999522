//! Per-frame vision latency `tau_k`: fixed, replayed from a trace, drawn from a distribution,
//! or measured on the wall clock (`tau = scale * L + offset`).

use crate::model::{Latency, LatencySource};
use crate::SimError;

pub use crate::model::{frame_step, trace_values_needed};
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
                        .map_err(|source| SimError::LatencyRange {
                            min_s: *min_s,
                            max_s: *max_s,
                            source,
                        })?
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
                let l = measured_s.ok_or(SimError::UntimedSource)?;
                self.config.scale * l + self.config.offset_s
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ProcessingKind;

    fn model(source: LatencySource) -> LatencyModel {
        LatencyModel::new(
            &Latency {
                source,
                scale: 1.0,
                offset_s: 0.0,
                processing: ProcessingKind::Pipelined,
            },
            7,
        )
    }

    fn draws(m: &mut LatencyModel, n: usize) -> Vec<f64> {
        (0..n as u64).map(|k| m.next(k, None).unwrap()).collect()
    }

    /// Lognormal(median m, sigma s): ln tau ~ N(ln m, s^2). With N = 200,000 draws the sample
    /// median of ln tau has a standard error of 1.2533 s / sqrt(N) = 0.0014 (s = 0.5) and
    /// the sample standard deviation s / sqrt(2N) = 0.0008; the tolerances are ~7 and ~6
    /// standard errors (a median off by 1.3x is 0.26 in ln, half the sigma 0.25 away).
    #[test]
    fn lognormal_draws_have_the_configured_median_and_sigma() {
        let mut m = model(LatencySource::Lognormal {
            median_s: 0.3,
            sigma: 0.5,
        });
        let n = 200_000;
        let mut ln: Vec<f64> = draws(&mut m, n).iter().map(|t| t.ln()).collect();
        let mean = ln.iter().sum::<f64>() / n as f64;
        let sd = (ln.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        ln.sort_by(f64::total_cmp);
        let median = ln[n / 2].exp();
        assert!((median / 0.3 - 1.0).abs() < 0.01, "median {median}");
        assert!((mean - 0.3f64.ln()).abs() < 0.01, "mean of ln {mean}");
        assert!((sd - 0.5).abs() < 0.005, "sigma {sd}");
    }

    /// Uniform on [a, b]: every draw inside, the extremes within (b - a) * 1e-3 of the ends
    /// (the chance that 100,000 draws all miss an end's 1e-3 is (1 - 1e-3)^1e5 = e^-100),
    /// mean (a + b) / 2 and variance (b - a)^2 / 12 within ~6 standard errors.
    #[test]
    fn uniform_draws_cover_the_configured_range() {
        let (a, b) = (0.04, 0.16);
        let mut m = model(LatencySource::Uniform { min_s: a, max_s: b });
        let n = 100_000;
        let v = draws(&mut m, n);
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(lo >= a && hi <= b, "[{lo}, {hi}]");
        assert!(
            lo - a < 1e-3 * (b - a) && b - hi < 1e-3 * (b - a),
            "[{lo}, {hi}]"
        );
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // sd of the mean: (b - a) / sqrt(12 N) = 1.1e-4
        assert!((mean - 0.5 * (a + b)).abs() < 7e-4, "mean {mean}");
        let want_var = (b - a).powi(2) / 12.0;
        // sd of the variance: sqrt((mu4 - sigma^4) / N), mu4 = (b - a)^4 / 80: 0.28 % relative
        assert!(
            (var / want_var - 1.0).abs() < 0.03,
            "variance {var} vs {want_var}"
        );
        // A degenerate range is its one value.
        let mut one = model(LatencySource::Uniform { min_s: a, max_s: a });
        assert_eq!(draws(&mut one, 3), vec![a; 3]);
    }

    #[test]
    fn fixed_trace_and_measured_latencies() {
        assert_eq!(
            draws(&mut model(LatencySource::Fixed { tau_s: 0.1 }), 3),
            vec![0.1; 3]
        );
        let mut t = model(LatencySource::Trace {
            path: "t.csv".into(),
            values_s: vec![0.1, 0.2],
        });
        assert_eq!(draws(&mut t, 2), vec![0.1, 0.2]);
        assert!(!t.is_measured(), "a trace is replayed, not measured");
        assert!(matches!(
            t.next(2, None),
            Err(SimError::TraceExhausted {
                len: 2,
                frame: 2,
                ..
            })
        ));
        let mut m = LatencyModel::new(
            &Latency {
                source: LatencySource::Measured,
                scale: 3.0,
                offset_s: 0.01,
                processing: ProcessingKind::Pipelined,
            },
            1,
        );
        assert!(m.is_measured());
        assert!((m.next(0, Some(0.02)).unwrap() - 0.07).abs() < 1e-15);
        assert!(m.next(1, None).is_err());
    }
}
