//! Statistics of a batch: per metric the mean, standard deviation, quantiles and a 95 %
//! confidence interval of the mean; per event a fraction with its 95 % confidence interval.
//!
//! * Means: Student's t interval, `mean +- t(0.975, n - 1) s / sqrt(n)`, with `s` the sample
//!   standard deviation (n - 1). It assumes the mean is about normal, which holds for the
//!   sample sizes of a batch unless the metric is very heavy-tailed; the quantiles show that.
//! * Fractions: Wilson score interval, which, unlike the normal approximation, stays inside
//!   [0, 1] and is sensible for 0 or n successes.
//! * Quantiles: linear interpolation between order statistics (type 7, as numpy's default).

use serde::Serialize;

/// Two-sided confidence level of every interval.
pub const CONFIDENCE: f64 = 0.95;

/// Standard normal quantile at 0.975.
const Z_975: f64 = 1.959_963_984_540_054;

/// Statistics of one metric over the runs that have it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricStats {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1); `None` for n < 2.
    pub std: Option<f64>,
    pub min: f64,
    pub max: f64,
    pub p05: f64,
    pub p25: f64,
    pub p50: f64,
    pub p75: f64,
    pub p95: f64,
    /// Student-t interval of the mean; `None` for n < 2.
    pub mean_ci95: Option<[f64; 2]>,
}

/// A fraction of runs with its interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fraction {
    pub count: usize,
    pub n: usize,
    /// `None` when `n = 0`.
    pub fraction: Option<f64>,
    /// Wilson score interval.
    pub ci95: Option<[f64; 2]>,
}

/// Linear-interpolation quantile of sorted values.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = p.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, frac) = (h.floor() as usize, h - h.floor());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

impl MetricStats {
    /// Statistics of the finite values; `None` if there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        // Sum in sorted order: the result is the same whatever order the runs finished in.
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = (n > 1)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        let mean_ci95 = std.map(|s| {
            let half = student_t_quantile(0.975, (n - 1) as f64) * s / (n as f64).sqrt();
            [mean - half, mean + half]
        });
        Some(Self {
            n,
            mean,
            std,
            min: v[0],
            max: v[n - 1],
            p05: quantile(&v, 0.05),
            p25: quantile(&v, 0.25),
            p50: quantile(&v, 0.5),
            p75: quantile(&v, 0.75),
            p95: quantile(&v, 0.95),
            mean_ci95,
        })
    }
}

impl Fraction {
    pub fn of(count: usize, n: usize) -> Self {
        if n == 0 {
            return Self {
                count,
                n,
                fraction: None,
                ci95: None,
            };
        }
        let nf = n as f64;
        let p = count as f64 / nf;
        let z2 = Z_975 * Z_975;
        let denom = 1.0 + z2 / nf;
        let centre = (p + z2 / (2.0 * nf)) / denom;
        let half = Z_975 * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt() / denom;
        Self {
            count,
            n,
            fraction: Some(p),
            // at 0 or n successes the bound is exactly 0 or 1 (the formula leaves rounding)
            ci95: Some([
                if count == 0 {
                    0.0
                } else {
                    (centre - half).max(0.0)
                },
                if count == n {
                    1.0
                } else {
                    (centre + half).min(1.0)
                },
            ]),
        }
    }
}

/// Quantile of Student's t with `df` degrees of freedom (`statrs`). From 1e5 degrees of
/// freedom on, the normal quantile (within 2.5e-5 of t's there; statrs' t inversion loses
/// precision at such `df`).
pub fn student_t_quantile(p: f64, df: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
    if df >= 1e5 {
        return Normal::standard().inverse_cdf(p);
    }
    match StudentsT::new(0.0, 1.0, df) {
        Ok(t) => t.inverse_cdf(p),
        Err(_) => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        for (df, t) in [
            (1.0, 12.706_204_736),
            (2.0, 4.302_652_730),
            (5.0, 2.570_581_836),
            (10.0, 2.228_138_852),
            (30.0, 2.042_272_456),
            (199.0, 1.971_956_544),
        ] {
            let got = student_t_quantile(0.975, df);
            assert!((got - t).abs() < 1e-6, "df {df}: {got} vs {t}");
        }
        assert!((student_t_quantile(0.975, 1e6) - Z_975).abs() < 1e-5);
    }

    #[test]
    fn wilson_interval_known_values() {
        // 8 of 10: Wilson 95 % = [0.4902, 0.9433]
        let f = Fraction::of(8, 10);
        let [lo, hi] = f.ci95.unwrap();
        assert!(
            (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
            "{lo} {hi}"
        );
        // 0 of 20: lower bound 0, upper 0.1611
        let [lo, hi] = Fraction::of(0, 20).ci95.unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - 0.1611).abs() < 1e-4, "{hi}");
        assert_eq!(Fraction::of(0, 0).fraction, None);
    }

    #[test]
    fn metric_stats_and_quantiles() {
        let s = MetricStats::of([4.0, 1.0, 3.0, 2.0, f64::NAN, 5.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max, s.p50), (5, 3.0, 1.0, 5.0, 3.0));
        assert!((s.std.unwrap() - 2.5f64.sqrt()).abs() < 1e-12);
        assert!((s.p25 - 2.0).abs() < 1e-12 && (s.p05 - 1.2).abs() < 1e-12);
        let [lo, hi] = s.mean_ci95.unwrap();
        let half = 2.776_445_105 * 2.5f64.sqrt() / 5f64.sqrt();
        assert!((lo - (3.0 - half)).abs() < 1e-6 && (hi - (3.0 + half)).abs() < 1e-6);
        let one = MetricStats::of([7.0]).unwrap();
        assert_eq!((one.std, one.mean_ci95), (None, None));
        assert!(MetricStats::of([f64::NAN]).is_none());
    }
}
