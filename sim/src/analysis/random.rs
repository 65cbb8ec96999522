//! Random latency: what a latency distribution implies for the loop.
//!
//! * its quantiles against the constant-delay limit of the processing mode;
//! * the jitter margin ([`super::jitter`]) around its median;
//! * **mean-square stability** of the sampled loop with independent, identically distributed
//!   delays drawn from it (Jitterbug-style, Lincoln & Cervin 2002): each processed frame `j`
//!   draws `tau_j`; the state `z = [x, xi, u_prev]` of [`super::timing`] moves by
//!   `z_{j+1} = F(tau_j) z_j`, with `F` the transition over the interval the delay implies
//!   (single worker: to the first capture at or after the arrival; pipelined: one frame, for
//!   delays below a frame period). The second moment `P_j = E[z_j z_j^T]` obeys
//!   `vec P_{j+1} = E[F (x) F] vec P_j`, so the loop is mean-square stable iff the spectral
//!   radius of `E[F (x) F] = sum_i p_i F_i (x) F_i` is below 1.
//!
//! The delay is quantised to the physics step `dt` the way the simulator counts it (a delay
//! in `((k-1) dt, k dt]` acts as `k dt`), on a grid of at most [`MAX_DELAY_BINS`] bins (a
//! wider grid, a multiple of `dt`, for very wide distributions, said in a note). Captures are
//! at exact multiples of the frame period. A parametric distribution is binned by its CDF up
//! to its `1 - 1e-9` quantile; the remaining mass goes to the last bin.
//!
//! Mean-square stability is stronger than almost-sure stability: an MS-unstable loop can
//! still have decaying sample paths while rare long delays make the mean square grow.

use super::error::{check_delay, AnalysisError, Refusal, Result};
use super::jitter::jitter_margin;
use super::model::LoopModel;
use super::ss::spectral_radius;
use super::timing::{single_worker_interval_matrix, Interval};
use crate::model::ProcessingKind;
use nalgebra::DMatrix;

/// Most delay bins of the mean-square analysis.
pub const MAX_DELAY_BINS: usize = 4000;

/// Most samples read from a latency file (a longer file is refused before it is read past).
pub const MAX_LATENCY_SAMPLES: usize = 10_000_000;

/// A latency distribution.
#[derive(Debug, Clone, PartialEq)]
pub enum LatencyDistribution {
    /// One value.
    Fixed(f64),
    /// `median * exp(sigma Z)`.
    Lognormal {
        /// s.
        median_s: f64,
        /// Log-standard deviation.
        sigma: f64,
    },
    /// Uniform on `[min, max]`.
    Uniform {
        /// s.
        min_s: f64,
        /// s.
        max_s: f64,
    },
    /// An empirical sample (a trace, a run's `frames.csv`).
    Samples(Vec<f64>),
}

fn std_normal_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

/// Inverse of the standard normal CDF by bisection on [`std_normal_cdf`] (1e-14).
fn std_normal_quantile(p: f64) -> f64 {
    let (mut a, mut b) = (-40.0, 40.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if std_normal_cdf(m) < p {
            a = m;
        } else {
            b = m;
        }
        if b - a < 1e-14 {
            break;
        }
    }
    0.5 * (a + b)
}

impl LatencyDistribution {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        let bad = |why: Refusal| Err(AnalysisError::InvalidInput(why));
        match self {
            Self::Fixed(t) => {
                check_delay(*t)?;
            }
            Self::Lognormal { median_s, sigma } => {
                if !(median_s.is_finite() && *median_s > 0.0 && sigma.is_finite() && *sigma >= 0.0)
                {
                    return bad(Refusal::Lognormal {
                        median_s: *median_s,
                        sigma: *sigma,
                    });
                }
            }
            Self::Uniform { min_s, max_s } => {
                check_delay(*min_s)?;
                check_delay(*max_s)?;
                if max_s < min_s {
                    return bad(Refusal::UniformBounds {
                        min_s: *min_s,
                        max_s: *max_s,
                    });
                }
            }
            Self::Samples(v) => {
                if v.is_empty() {
                    return bad(Refusal::EmptyLatencySample);
                }
                for &t in v {
                    check_delay(t)?;
                }
            }
        }
        Ok(())
    }

    /// Quantile `p` in [0, 1] (samples: the nearest-rank-interpolated quantile, numpy's
    /// default "linear" method).
    pub fn quantile(&self, p: f64) -> f64 {
        match self {
            Self::Fixed(t) => *t,
            Self::Lognormal { median_s, sigma } => {
                if p <= 0.0 {
                    0.0
                } else if p >= 1.0 {
                    f64::INFINITY
                } else {
                    median_s * (sigma * std_normal_quantile(p)).exp()
                }
            }
            Self::Uniform { min_s, max_s } => min_s + p.clamp(0.0, 1.0) * (max_s - min_s),
            Self::Samples(v) => {
                let mut s = v.clone();
                s.sort_by(f64::total_cmp);
                let x = p.clamp(0.0, 1.0) * (s.len() - 1) as f64;
                let i = x.floor() as usize;
                let j = (i + 1).min(s.len() - 1);
                s[i] + (x - i as f64) * (s[j] - s[i])
            }
        }
    }

    /// `P(tau <= x)`.
    pub fn cdf(&self, x: f64) -> f64 {
        match self {
            Self::Fixed(t) => f64::from(u8::from(x >= *t)),
            Self::Lognormal { median_s, sigma } => {
                if x <= 0.0 {
                    0.0
                } else if *sigma == 0.0 {
                    f64::from(u8::from(x >= *median_s))
                } else {
                    std_normal_cdf((x / median_s).ln() / sigma)
                }
            }
            Self::Uniform { min_s, max_s } => {
                if max_s > min_s {
                    ((x - min_s) / (max_s - min_s)).clamp(0.0, 1.0)
                } else {
                    f64::from(u8::from(x >= *min_s))
                }
            }
            Self::Samples(v) => v.iter().filter(|&&t| t <= x).count() as f64 / v.len() as f64,
        }
    }

    /// Smallest and largest delay binned (the `1e-9` and `1 - 1e-9` quantiles for a lognormal).
    fn support(&self) -> (f64, f64) {
        match self {
            Self::Lognormal { .. } => (self.quantile(1e-9), self.quantile(1.0 - 1e-9)),
            Self::Samples(v) => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(0.0, f64::max),
            ),
            _ => (self.quantile(0.0), self.quantile(1.0)),
        }
    }

    /// Probability mass on delays `k * grid` (the delays in `((k-1) grid, k grid]`, as the
    /// simulator rounds up to its step), from the smallest to the largest delay binned.
    pub fn binned(&self, grid: f64) -> Result<Vec<(f64, f64)>> {
        let (lo, hi) = self.support();
        let k_lo = crate::model::latency_steps(lo, grid);
        let k_hi = crate::model::latency_steps(hi, grid);
        if k_hi - k_lo + 1 > MAX_DELAY_BINS as u64 {
            return Err(AnalysisError::InvalidInput(Refusal::DelayBins {
                bins: k_hi - k_lo + 1,
                grid_s: grid,
                most: MAX_DELAY_BINS,
            }));
        }
        let mut out = Vec::new();
        if let Self::Samples(v) = self {
            let mut counts = vec![0usize; (k_hi - k_lo + 1) as usize];
            for &t in v {
                counts[(crate::model::latency_steps(t, grid) - k_lo) as usize] += 1;
            }
            for (i, c) in counts.into_iter().enumerate() {
                if c > 0 {
                    out.push(((k_lo + i as u64) as f64 * grid, c as f64 / v.len() as f64));
                }
            }
            return Ok(out);
        }
        let mut prev = 0.0;
        for k in k_lo..=k_hi {
            let edge = k as f64 * grid;
            let c = if k == k_hi { 1.0 } else { self.cdf(edge) };
            let p = c - prev;
            if p > 0.0 {
                out.push((edge, p));
            }
            prev = c;
        }
        Ok(out)
    }
}

/// The mean-square verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeanSquare {
    /// Spectral radius of `E[F (x) F]` per processed frame.
    pub spectral_radius: f64,
    /// `spectral_radius < 1`.
    pub stable: bool,
    /// Width of the delay bins, s.
    pub grid_s: f64,
    /// Number of bins with mass.
    pub bins: usize,
    /// Mean time between processed frames, s.
    pub mean_interval_s: f64,
}

/// Interval of one processed frame at delay `tau` for the processing mode (captures at
/// exact frame times); `None` for a pipelined delay of a frame or more.
pub fn interval(processing: ProcessingKind, t: f64, tau: f64) -> Option<Interval> {
    match processing {
        ProcessingKind::SingleWorker => {
            let n = (tau / t - 1e-12).ceil().max(1.0);
            Some(Interval {
                h: n * t,
                delay: tau,
            })
        }
        ProcessingKind::Pipelined => (tau < t).then_some(Interval { h: t, delay: tau }),
    }
}

/// Mean-square stability with i.i.d. delays from `dist`, quantised to `dt` (or a coarser
/// multiple of it when the distribution needs more than [`MAX_DELAY_BINS`] bins).
/// `Ok(None)`: not covered (pipelined with delays of a frame period or more).
pub fn mean_square(
    model: &LoopModel,
    processing: ProcessingKind,
    t: f64,
    dt: f64,
    dist: &LatencyDistribution,
) -> Result<Option<MeanSquare>> {
    dist.validate()?;
    let (lo, hi) = dist.support();
    if !hi.is_finite() || hi > 1e4 {
        return Err(AnalysisError::InvalidInput(Refusal::MeanSquareLatency {
            hi_s: hi,
        }));
    }
    let mut grid = dt;
    let span = (hi - lo) / dt;
    if span > (MAX_DELAY_BINS - 2) as f64 {
        grid = dt * (span / (MAX_DELAY_BINS - 2) as f64).ceil();
    }
    let bins = dist.binned(grid)?;
    let mut ivs = Vec::with_capacity(bins.len());
    for &(tau, p) in &bins {
        match interval(processing, t, tau) {
            Some(iv) => ivs.push((iv, p)),
            None => return Ok(None),
        }
    }
    let mut e: Option<DMatrix<f64>> = None;
    let mut mean_h = 0.0;
    for (iv, p) in &ivs {
        let f = single_worker_interval_matrix(model, t, *iv)?;
        let k = f.kronecker(&f) * *p;
        mean_h += p * iv.h;
        e = Some(match e {
            None => k,
            Some(acc) => acc + k,
        });
    }
    let e = e.ok_or(AnalysisError::InvalidInput(
        Refusal::EmptyLatencyDistribution,
    ))?;
    let rho = spectral_radius(&e)?;
    Ok(Some(MeanSquare {
        spectral_radius: rho,
        stable: rho < 1.0,
        grid_s: grid,
        bins: bins.len(),
        mean_interval_s: mean_h,
    }))
}

/// What a latency distribution implies (the `random_latency` object of `avsim analyze`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RandomLatencyReport {
    /// Where the distribution came from (`scenario` or the file).
    pub source: String,
    /// `fixed`, `lognormal`, `uniform` or `samples`.
    pub kind: &'static str,
    /// Number of samples (files and traces).
    pub samples: Option<usize>,
    /// s.
    pub p50_s: f64,
    /// s.
    pub p90_s: f64,
    /// s.
    pub p99_s: f64,
    /// s (samples and bounded distributions; `None` for a lognormal).
    pub max_s: Option<f64>,
    /// The constant-delay limit of the processing mode (`sampled_delay_margin_s`), s.
    pub limit_s: Option<f64>,
    /// `P(tau > limit)`: the share of frames whose delay alone would destabilise the loop
    /// were it constant.
    pub fraction_above_limit: Option<f64>,
    /// Continuous jitter margin at the median, s (`None`: the loop is unstable at the median).
    pub jitter_margin_at_median_s: Option<f64>,
    /// `p99 - p50`, s: the jitter above the median the margin is compared with.
    pub jitter_p50_to_p99_s: f64,
    /// Mean-square stability of the sampled loop with i.i.d. delays (`None`: not covered).
    pub mean_square: Option<MeanSquare>,
    /// Remarks.
    pub notes: Vec<String>,
}

/// Builds the report.
pub fn random_latency_report(
    model: &LoopModel,
    processing: ProcessingKind,
    t: f64,
    dt: f64,
    dist: &LatencyDistribution,
    source: String,
    limit_s: Option<f64>,
) -> Result<RandomLatencyReport> {
    dist.validate()?;
    let mut notes = Vec::new();
    let (kind, samples) = match dist {
        LatencyDistribution::Fixed(_) => ("fixed", None),
        LatencyDistribution::Lognormal { .. } => ("lognormal", None),
        LatencyDistribution::Uniform { .. } => ("uniform", None),
        LatencyDistribution::Samples(v) => ("samples", Some(v.len())),
    };
    let p50 = dist.quantile(0.5);
    let p99 = dist.quantile(0.99);
    let max = match dist {
        LatencyDistribution::Lognormal { .. } => None,
        _ => Some(dist.support().1),
    };
    let jm = match jitter_margin(&model.open_loop()?, p50) {
        Ok(j) => j.map(|j| j.j_s).filter(|j| j.is_finite()),
        Err(AnalysisError::InvalidInput(m)) => {
            notes.push(format!("jitter margin not computed: {m}"));
            None
        }
        Err(e) => return Err(e),
    };
    let ms = match mean_square(model, processing, t, dt, dist) {
        Ok(Some(m)) => {
            if m.grid_s > dt * (1.0 + 1e-9) {
                notes.push(format!(
                    "mean square: delays binned to {} s (a wide distribution), not the physics step",
                    m.grid_s
                ));
            }
            Some(m)
        }
        Ok(None) => {
            notes.push(
                "mean square not computed: with latency.processing = pipelined and delays of a \
                 frame period or more, frames overtake each other (not covered)"
                    .into(),
            );
            None
        }
        Err(AnalysisError::InvalidInput(m)) => {
            notes.push(format!("mean square not computed: {m}"));
            None
        }
        Err(e) => return Err(e),
    };
    notes.push(
        "jitter margin: continuous Kao-Lincoln bound at the median delay, sufficient only; \
         mean square: i.i.d. delays, captures at exact frame times"
            .into(),
    );
    Ok(RandomLatencyReport {
        source,
        kind,
        samples,
        p50_s: p50,
        p90_s: dist.quantile(0.9),
        p99_s: p99,
        max_s: max,
        limit_s,
        fraction_above_limit: limit_s.map(|l| 1.0 - dist.cdf(l)),
        jitter_margin_at_median_s: jm,
        jitter_p50_to_p99_s: p99 - p50,
        mean_square: ms,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each parameter out of its range is refused as that distribution's refusal; the edges
    /// of each range are accepted (sigma 0, min = max, a one-value sample).
    #[test]
    fn each_distribution_refuses_parameters_out_of_range_and_takes_its_edges() {
        use LatencyDistribution::*;
        let lognormal = |median_s, sigma| Lognormal { median_s, sigma };
        for d in [
            lognormal(0.0, 0.2),
            lognormal(-0.1, 0.2),
            lognormal(f64::NAN, 0.2),
            lognormal(f64::INFINITY, 0.2),
            lognormal(0.1, -0.01),
            lognormal(0.1, f64::NAN),
            lognormal(0.1, f64::INFINITY),
        ] {
            let err = d.validate().unwrap_err();
            assert!(
                matches!(err, AnalysisError::InvalidInput(Refusal::Lognormal { .. })),
                "{d:?}: {err}"
            );
        }
        let backwards = Uniform {
            min_s: 0.2,
            max_s: 0.1,
        };
        assert!(matches!(
            backwards.validate(),
            Err(AnalysisError::InvalidInput(Refusal::UniformBounds { .. }))
        ));
        assert!(matches!(
            Samples(vec![]).validate(),
            Err(AnalysisError::InvalidInput(Refusal::EmptyLatencySample))
        ));
        for d in [
            Fixed(-0.1),
            Uniform {
                min_s: -0.1,
                max_s: 0.1,
            },
            Uniform {
                min_s: 0.1,
                max_s: f64::NAN,
            },
            Samples(vec![0.1, f64::NAN]),
        ] {
            assert!(d.validate().is_err(), "{d:?}");
        }
        for d in [
            lognormal(0.1, 0.0),
            Uniform {
                min_s: 0.1,
                max_s: 0.1,
            },
            Samples(vec![0.1]),
            Fixed(0.0),
        ] {
            assert!(d.validate().is_ok(), "{d:?}");
        }
    }

    #[test]
    fn a_fixed_delay_is_the_constant_delay_analysis() {
        // mean-square radius of a point mass = (spectral radius of F)^2
        let m = LoopModel::paper_reference();
        for tau in [0.1, 0.5, 0.7] {
            let ms = mean_square(
                &m,
                ProcessingKind::SingleWorker,
                0.04,
                0.001,
                &LatencyDistribution::Fixed(tau),
            )
            .unwrap()
            .unwrap();
            let r = super::super::timing::single_worker_stability(
                &m,
                0.04,
                tau,
                super::super::timing::Timing::Ideal,
            )
            .unwrap()
            .spectral_radius;
            assert!(
                (ms.spectral_radius - r * r).abs() < 1e-9,
                "{tau}: {} {}",
                ms.spectral_radius,
                r * r
            );
        }
    }

    /// Quantiles and the CDF of each distribution at interior points and at the edges:
    /// `cdf(quantile(p)) = p` where the distribution is continuous, clamped outside [0, 1].
    #[test]
    fn quantiles_and_cdfs_of_each_distribution() {
        use LatencyDistribution::*;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let uniform = Uniform {
            min_s: 0.1,
            max_s: 0.3,
        };
        assert!(
            close(uniform.quantile(0.25), 0.15),
            "{}",
            uniform.quantile(0.25)
        );
        assert_eq!((uniform.quantile(-1.0), uniform.quantile(2.0)), (0.1, 0.3));
        assert!(close(uniform.cdf(0.15), 0.25));
        assert_eq!((uniform.cdf(0.05), uniform.cdf(0.4)), (0.0, 1.0));
        let point = Uniform {
            min_s: 0.2,
            max_s: 0.2,
        };
        assert_eq!((point.cdf(0.199), point.cdf(0.2)), (0.0, 1.0));
        let fixed = Fixed(0.2);
        assert_eq!(
            (fixed.quantile(0.7), fixed.cdf(0.199), fixed.cdf(0.2)),
            (0.2, 0.0, 1.0)
        );
        let lognormal = Lognormal {
            median_s: 0.1,
            sigma: 0.3,
        };
        assert_eq!(
            (lognormal.quantile(0.0), lognormal.quantile(1.0)),
            (0.0, f64::INFINITY)
        );
        assert_eq!((lognormal.cdf(0.0), lognormal.cdf(-1.0)), (0.0, 0.0));
        for p in [1e-6, 0.01, 0.3, 0.5, 0.9, 0.999] {
            let x = lognormal.quantile(p);
            assert!(
                (lognormal.cdf(x) - p).abs() < 1e-12 * p.max(1e-3),
                "{p}: {x}"
            );
        }
        let sharp = Lognormal {
            median_s: 0.1,
            sigma: 0.0,
        };
        assert_eq!(
            (sharp.cdf(0.0999), sharp.cdf(0.1), sharp.quantile(0.9)),
            (0.0, 1.0, 0.1)
        );
        // numpy: np.quantile([0.4, 0.1, 0.3, 0.2], [0, 0.4, 1]) = [0.1, 0.22, 0.4]
        let samples = Samples(vec![0.4, 0.1, 0.3, 0.2]);
        assert_eq!((samples.quantile(0.0), samples.quantile(1.0)), (0.1, 0.4));
        assert!(
            close(samples.quantile(0.4), 0.22),
            "{}",
            samples.quantile(0.4)
        );
        assert_eq!((samples.cdf(0.25), samples.cdf(0.4)), (0.5, 1.0));
    }

    /// Bins of each kind: a delay in `((k-1) grid, k grid]` lands on `k grid`; the mass of a
    /// continuous distribution is its CDF's step between edges (the last bin takes the rest);
    /// samples are counted, empty bins left out; too many bins are refused before any work.
    #[test]
    fn delays_are_binned_up_to_the_grid() {
        use LatencyDistribution::*;
        let close = |a: &[(f64, f64)], b: &[(f64, f64)]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| (x.0 - y.0).abs() < 1e-12 && (x.1 - y.1).abs() < 1e-12)
        };
        let uniform = Uniform {
            min_s: 0.1,
            max_s: 0.3,
        };
        let b = uniform.binned(0.1).unwrap();
        assert!(close(&b, &[(0.2, 0.5), (0.3, 0.5)]), "{b:?}");
        let b = uniform.binned(0.08).unwrap();
        // edges 0.16 (cdf 0.3), 0.24 (0.7), 0.32 (the rest)
        assert!(close(&b, &[(0.16, 0.3), (0.24, 0.4), (0.32, 0.3)]), "{b:?}");
        let b = Samples(vec![0.1, 0.3, 0.1, 0.25]).binned(0.1).unwrap();
        assert!(close(&b, &[(0.1, 0.5), (0.3, 0.5)]), "{b:?}");
        let b = Fixed(0.25).binned(0.1).unwrap();
        assert!(close(&b, &[(0.3, 1.0)]), "{b:?}");
        let wide = Uniform {
            min_s: 0.0,
            max_s: 1.0,
        };
        assert_eq!(
            wide.binned(1.0 / (MAX_DELAY_BINS - 1) as f64)
                .unwrap()
                .len(),
            MAX_DELAY_BINS - 1
        );
        // the limit exactly: 4000 bins pass, 4001 do not (from 0, and from 1 s on)
        let from_one = Uniform {
            min_s: 1.0,
            max_s: 2.0,
        };
        let at_limit = 1.0 / (MAX_DELAY_BINS - 1) as f64;
        assert_eq!(from_one.binned(at_limit).unwrap().len(), MAX_DELAY_BINS - 1);
        for (d, bins) in [(&wide, 4001), (&from_one, 4001)] {
            let err = d.binned(1.0 / MAX_DELAY_BINS as f64).unwrap_err();
            assert!(
                matches!(err, AnalysisError::InvalidInput(Refusal::DelayBins { bins: b, .. }) if b == bins),
                "{err}"
            );
        }
        // 1 s in 1/8000 s steps: the edges 0, 1/8000, .., 1 are 8001 bins
        let fine = 1.0 / MAX_DELAY_BINS as f64 / 2.0;
        assert_eq!(
            wide.binned(fine).unwrap_err(),
            AnalysisError::InvalidInput(Refusal::DelayBins {
                bins: 8001,
                grid_s: fine,
                most: MAX_DELAY_BINS,
            })
        );
    }

    /// A single worker's interval is the delay rounded up to whole frame periods (at least
    /// one); a pipeline takes a frame every period while the delay is under one.
    #[test]
    fn the_interval_of_a_processed_frame() {
        let at = |p, tau| interval(p, 0.04, tau).map(|iv| (iv.h, iv.delay));
        let close = |a: Option<(f64, f64)>, h: f64, d: f64| {
            a.is_some_and(|(x, y)| (x - h).abs() < 1e-15 && y == d)
        };
        assert!(close(at(ProcessingKind::SingleWorker, 0.01), 0.04, 0.01));
        assert!(close(at(ProcessingKind::SingleWorker, 0.04), 0.04, 0.04));
        assert!(close(at(ProcessingKind::SingleWorker, 0.05), 0.08, 0.05));
        assert!(close(at(ProcessingKind::SingleWorker, 0.0), 0.04, 0.0));
        assert!(close(at(ProcessingKind::Pipelined, 0.03), 0.04, 0.03));
        assert_eq!(at(ProcessingKind::Pipelined, 0.04), None);
    }

    /// A spread too wide for `dt` is binned on a coarser multiple of it; the mean interval is
    /// the bins' mean; an unbounded or huge delay and a pipelined frame-long delay are not
    /// analysed.
    #[test]
    fn mean_square_bins_coarsely_when_it_must_and_says_what_it_cannot_cover() {
        let m = LoopModel::paper_reference();
        let worker = ProcessingKind::SingleWorker;
        // 1 s in 1e-4 s steps is 10,000 bins: the grid becomes 3 dt (3,334 bins), from 0 or
        // from 0.5 s on alike (the spread counts, not where it starts); a spread of 4,000
        // steps (just past the 3,998 that fit) takes 2 dt
        for (min_s, max_s, grid_s) in [(0.0, 1.0, 3e-4), (0.5, 1.5, 3e-4), (0.0, 0.4, 2e-4)] {
            let d = LatencyDistribution::Uniform { min_s, max_s };
            let ms = mean_square(&m, worker, 0.04, 1e-4, &d).unwrap().unwrap();
            assert!((ms.grid_s - grid_s).abs() < 1e-15, "{ms:?}");
            let span = ((max_s - min_s) / grid_s).round() as usize;
            assert!(ms.bins <= MAX_DELAY_BINS && ms.bins >= span, "{ms:?}");
        }
        // a mixture is weighted by its masses: two nearly equal delays of mass 1/2 each have
        // about the mean-square radius of either alone
        let alone = mean_square(&m, worker, 0.04, 1e-4, &LatencyDistribution::Fixed(0.01))
            .unwrap()
            .unwrap();
        let pair = LatencyDistribution::Samples(vec![0.01, 0.0101]);
        let mix = mean_square(&m, worker, 0.04, 1e-4, &pair).unwrap().unwrap();
        assert_eq!(mix.bins, 2);
        assert!(
            (mix.spectral_radius - alone.spectral_radius).abs() < 0.01 * alone.spectral_radius,
            "{mix:?} vs {alone:?}"
        );
        let two = LatencyDistribution::Samples(vec![0.01, 0.05]);
        let ms = mean_square(&m, worker, 0.04, 1e-3, &two).unwrap().unwrap();
        assert!((ms.mean_interval_s - 0.06).abs() < 1e-12, "{ms:?}");
        assert_eq!((ms.bins, ms.grid_s), (2, 1e-3));
        assert_eq!(ms.stable, ms.spectral_radius < 1.0);
        for far in [
            LatencyDistribution::Fixed(2e4),
            LatencyDistribution::Lognormal {
                median_s: 1e3,
                sigma: 1.0,
            },
        ] {
            assert!(matches!(
                mean_square(&m, worker, 0.04, 1e-3, &far),
                Err(AnalysisError::InvalidInput(
                    Refusal::MeanSquareLatency { .. }
                ))
            ));
        }
        let long = LatencyDistribution::Fixed(0.05);
        let piped = mean_square(&m, ProcessingKind::Pipelined, 0.04, 1e-3, &long);
        assert_eq!(piped.unwrap(), None);
    }

    /// The report's figures for each kind, and the notes that say what was not computed.
    #[test]
    fn the_report_gives_each_kinds_figures_and_says_what_it_left_out() {
        use LatencyDistribution::*;
        let m = LoopModel::paper_reference();
        let worker = ProcessingKind::SingleWorker;
        let report = |d: &LatencyDistribution, p, dt, limit| {
            random_latency_report(&m, p, 0.04, dt, d, "test".into(), limit).unwrap()
        };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let uniform = Uniform {
            min_s: 0.02,
            max_s: 0.06,
        };
        let r = report(&uniform, worker, 1e-3, Some(0.05));
        assert_eq!(
            (r.kind, r.samples, r.max_s, r.limit_s),
            ("uniform", None, Some(0.06), Some(0.05))
        );
        assert!(
            close(r.p50_s, 0.04) && close(r.p90_s, 0.056) && close(r.p99_s, 0.0596),
            "{r:?}"
        );
        assert!(close(r.jitter_p50_to_p99_s, 0.0196), "{r:?}");
        assert!(close(r.fraction_above_limit.unwrap(), 0.25), "{r:?}");
        assert!(
            r.jitter_margin_at_median_s.is_some_and(|j| j > 0.0),
            "{r:?}"
        );
        assert_eq!(r.mean_square.as_ref().map(|ms| ms.grid_s), Some(1e-3));
        assert_eq!(r.notes.len(), 1, "{:?}", r.notes);
        let lognormal = Lognormal {
            median_s: 0.05,
            sigma: 0.2,
        };
        let r = report(&lognormal, worker, 1e-3, None);
        assert_eq!(
            (r.kind, r.max_s, r.fraction_above_limit),
            ("lognormal", None, None)
        );
        let r = report(&Samples(vec![0.03, 0.05, 0.04]), worker, 1e-3, None);
        assert_eq!(
            (r.kind, r.samples, r.max_s),
            ("samples", Some(3), Some(0.05))
        );
        assert_eq!(report(&Fixed(0.03), worker, 1e-3, None).kind, "fixed");
        let note = |r: &RandomLatencyReport, text: &str| r.notes.iter().any(|n| n.contains(text));
        let wide = Uniform {
            min_s: 0.0,
            max_s: 1.0,
        };
        assert!(note(
            &report(&wide, worker, 1e-4, None),
            "delays binned to 0.0003"
        ));
        let long = report(&Fixed(0.05), ProcessingKind::Pipelined, 1e-3, None);
        assert!(long.mean_square.is_none() && note(&long, "pipelined and delays of a frame"));
        let far = Lognormal {
            median_s: 1e3,
            sigma: 1.0,
        };
        let r = report(&far, worker, 1e-3, None);
        assert!(
            r.mean_square.is_none() && note(&r, "mean square not computed: "),
            "{:?}",
            r.notes
        );
    }

    #[test]
    fn quantiles_and_bins() {
        let d = LatencyDistribution::Lognormal {
            median_s: 0.1,
            sigma: 0.3,
        };
        assert!((d.quantile(0.5) - 0.1).abs() < 1e-12);
        // p99 = median exp(2.3263 sigma)
        assert!((d.quantile(0.99) - 0.1 * (0.3f64 * 2.326_347_874_040_841).exp()).abs() < 1e-10);
        let b = d.binned(0.001).unwrap();
        let total: f64 = b.iter().map(|x| x.1).sum();
        assert!((total - 1.0).abs() < 1e-12);
        let s = LatencyDistribution::Samples(vec![0.1, 0.2, 0.3, 0.4]);
        assert!((s.quantile(0.5) - 0.25).abs() < 1e-15);
        assert_eq!(s.binned(0.1).unwrap().len(), 4);
        assert!(LatencyDistribution::Samples(vec![]).validate().is_err());
    }
}
