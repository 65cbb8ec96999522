//! The stability boundary in fixed latency: the smallest `latency.tau_s` at which the loop is
//! unstable, by a scan and then bisection.
//!
//! *Unstable* here is the boundary test, stricter than the verdict's tolerance band: a run is
//! unstable when its verdict is `diverged`, `lost_target` or `limit_cycle`, or when the swing
//! growth rate [`crate::stability::oscillation_growth_rate`] exceeds `growth_threshold_per_s`
//! (default 0: the sign of the growth rate) while the oscillation is larger than
//! `stability.settle_tol_deg`; when the run has too few swings for that estimate, a
//! `growing_oscillation` verdict counts as unstable. For a moving target the forced response
//! is itself an oscillation of growth rate about 0; pass a threshold such as the verdict's
//! `growth_per_s` there.
//!
//! The loop applies a measurement at the first physics step at or after capture + tau, so it
//! only distinguishes latencies by whole steps `k dt`: the bisection runs on that grid and
//! stops when the bracket `[stable, unstable]` is no wider than the tolerance (default, and
//! at least, `dt`). `critical_latency_s` is the bracket's midpoint: within half the tolerance
//! of the simulated boundary. The scan first finds the smallest unstable latency on the sweep
//! grid, so the boundary reported is the first one, as the analysis' delay margin is.

use crate::evaluate::PointOutcome;
use crate::stability::VerdictKind;
use serde::Serialize;

/// Largest `max_s` (`--critical-max`), s: 11.6 days of dead-time, far beyond any loop's
/// critical latency, and small enough that every scanned latency is a finite number.
pub const MAX_CRITICAL_LATENCY_S: f64 = 1e6;

/// How the boundary is searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalSpec {
    /// Bracket width to stop at, s (`None`: the scenario's `dt_s`; raised to `dt_s` if below).
    pub tol_s: Option<f64>,
    /// Largest latency scanned when the sweep does not vary `latency.tau_s`, s.
    pub max_s: f64,
    /// Swing growth rate above which a run counts as unstable, 1/s.
    pub growth_threshold_per_s: f64,
}

impl Default for CriticalSpec {
    fn default() -> Self {
        Self {
            tol_s: None,
            max_s: 2.0,
            growth_threshold_per_s: 0.0,
        }
    }
}

/// How a boundary search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CriticalStatus {
    /// A bracket `[stable, unstable]` no wider than the tolerance was found.
    Found,
    /// Unstable already without latency.
    UnstableAtZero,
    /// Stable at every latency scanned.
    StableThroughout,
}

/// The result of one boundary search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Critical {
    pub status: CriticalStatus,
    /// Midpoint of the final bracket, s (`0` when unstable at zero, `None` when stable
    /// throughout).
    pub critical_latency_s: Option<f64>,
    /// Largest latency found stable and smallest found unstable, s.
    pub bracket_s: Option<[f64; 2]>,
    pub tolerance_s: f64,
    /// Largest latency scanned (meaningful for `stable_throughout`), s.
    pub scanned_to_s: f64,
    /// Runs made for the search beyond the sweep's own points.
    pub extra_runs: usize,
}

/// The boundary test (see the module docs).
pub fn unstable(o: &PointOutcome, growth_threshold_per_s: f64, settle_tol_rad: f64) -> bool {
    match o.verdict {
        VerdictKind::Diverged | VerdictKind::LostTarget | VerdictKind::LimitCycle => true,
        _ => match o.metrics.oscillation_growth_per_s {
            Some(g) => {
                g > growth_threshold_per_s
                    && o.metrics.final_amplitude_deg.to_radians() > settle_tol_rad
            }
            None => o.verdict == VerdictKind::GrowingOscillation,
        },
    }
}

pub use crate::model::timebase::steps_to_latency;

/// Searches the boundary. `scan` holds `(latency, unstable?)` pairs already known, sorted by
/// latency; `probe(tau)` runs one more latency. Errors of `probe` end the search.
pub fn search<E>(
    scan: &[(f64, bool)],
    dt_s: f64,
    spec: &CriticalSpec,
    mut probe: impl FnMut(f64) -> Result<bool, E>,
) -> Result<Critical, E> {
    let tol = spec.tol_s.unwrap_or(dt_s).max(dt_s);
    let scanned_to_s = scan.last().map_or(0.0, |s| s.0);
    let result = |status, critical_latency_s, bracket_s, extra_runs| Critical {
        status,
        critical_latency_s,
        bracket_s,
        tolerance_s: tol,
        scanned_to_s,
        extra_runs,
    };
    let unstable_at_zero =
        |extra_runs| result(CriticalStatus::UnstableAtZero, Some(0.0), None, extra_runs);
    let mut extra_runs = 0;
    let first_unstable = scan.iter().position(|s| s.1);
    let Some(j) = first_unstable else {
        return Ok(result(
            CriticalStatus::StableThroughout,
            None,
            None,
            extra_runs,
        ));
    };
    let steps = |tau: f64| crate::delay::latency_steps(tau, dt_s);
    let mut hi = steps(scan[j].0);
    let mut lo = if j > 0 {
        steps(scan[j - 1].0)
    } else if hi == 0 {
        0
    } else {
        extra_runs += 1;
        if probe(0.0)? {
            return Ok(unstable_at_zero(extra_runs));
        }
        0
    };
    if hi == lo {
        // A stable and an unstable latency within the same physics step: unstable at zero
        // is the only way (both are step 0).
        return Ok(unstable_at_zero(extra_runs));
    }
    while hi - lo > 1 && (hi - lo) as f64 * dt_s > tol * (1.0 + 1e-9) {
        let mid = lo + (hi - lo) / 2;
        extra_runs += 1;
        if probe(steps_to_latency(mid, dt_s))? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let (a, b) = (steps_to_latency(lo, dt_s), steps_to_latency(hi, dt_s));
    Ok(result(
        CriticalStatus::Found,
        Some(0.5 * (a + b)),
        Some([a, b]),
        extra_runs,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A loop whose boundary is at `limit` steps: unstable iff k > limit.
    fn run(limit: u64, scan: &[f64], tol: Option<f64>) -> (Critical, Vec<f64>) {
        let dt = 1e-3;
        let unstable_at = |tau: f64| crate::delay::latency_steps(tau, dt) > limit;
        let scan: Vec<(f64, bool)> = scan.iter().map(|t| (*t, unstable_at(*t))).collect();
        let mut probes = Vec::new();
        let spec = CriticalSpec {
            tol_s: tol,
            ..CriticalSpec::default()
        };
        let c = search::<()>(&scan, dt, &spec, |tau| {
            probes.push(tau);
            Ok(unstable_at(tau))
        })
        .unwrap();
        (c, probes)
    }

    #[test]
    fn bisection_brackets_the_boundary_to_one_step() {
        let scan: Vec<f64> = (0..=24).map(|i| i as f64 * 0.05).collect();
        let (c, probes) = run(969, &scan, None);
        assert_eq!(c.status, CriticalStatus::Found);
        assert_eq!(c.bracket_s, Some([0.969, 0.97]));
        assert!((c.critical_latency_s.unwrap() - 0.9695).abs() < 1e-12);
        // 50 steps between scan points: 6 bisections
        assert_eq!(probes.len(), 6);
        assert_eq!(c.extra_runs, 6);
    }

    #[test]
    fn a_coarser_tolerance_stops_earlier_and_still_brackets() {
        let scan: Vec<f64> = (0..=24).map(|i| i as f64 * 0.05).collect();
        let (c, _) = run(969, &scan, Some(0.01));
        let [a, b] = c.bracket_s.unwrap();
        assert!(b - a <= 0.01 + 1e-12 && a <= 0.969 && b >= 0.970, "{a} {b}");
        // below dt is raised to dt
        let (c, _) = run(969, &scan, Some(1e-6));
        assert_eq!(c.tolerance_s, 1e-3);
    }

    #[test]
    fn ends_of_the_range() {
        let (c, _) = run(5000, &[0.0, 0.5, 1.0], None);
        assert_eq!(c.status, CriticalStatus::StableThroughout);
        assert_eq!(c.critical_latency_s, None);
        assert_eq!(c.scanned_to_s, 1.0);
        let (c, probes) = run(0, &[0.5, 1.0], None);
        // tau = 0 is probed first and is stable (k = 0 is not > 0): boundary in (0, 1] ms
        assert_eq!(probes[0], 0.0);
        assert_eq!(c.bracket_s, Some([0.0, 0.001]));
        let (c, _) = run(300, &[0.5, 1.0], None);
        assert_eq!(c.bracket_s, Some([0.3, 0.301]));
    }
}
