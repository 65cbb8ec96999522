//! `summary.json` and `histograms.png` of a batch.
//!
//! `summary.json`: `runs` (expected, finished, valid, invalid, failed), `fractions` (stable,
//! lost_target, any_frame_lost, diverged: count, n, fraction, Wilson `ci95`) over the valid
//! runs, `verdicts` (count per verdict), `metrics` (per metric of
//! [`crate::evaluate::METRIC_NAMES`]: n, mean, std, min, max, p05..p95, Student-t `mean_ci95`)
//! and `values` (the same for each numeric drawn key). See [`super::stats`] for the methods.

use super::error::BatchError;
use super::journal::Entry;
use super::manifest::Manifest;
use super::stats::{Fraction, MetricStats, CONFIDENCE};
use crate::evaluate::{METRIC_NAMES, PAIR_METRIC_NAMES};
use crate::plot::{self, Band, Figure, Marker, Panel, Quantity, Series};
use serde_json::{json, Value as Json};
use std::collections::BTreeMap;
use std::path::Path;

/// The summary of the runs in `entries`.
pub fn summary(manifest: &Manifest, entries: &[Entry]) -> Json {
    let valid: Vec<&Entry> = entries
        .iter()
        .filter(|e| e.record.metrics.is_some())
        .collect();
    let count = |f: &dyn Fn(&Entry) -> bool| valid.iter().filter(|e| f(e)).count();
    let n = valid.len();
    let fraction = |f: &dyn Fn(&Entry) -> bool| Fraction::of(count(f), n);
    let mut verdicts: BTreeMap<String, usize> = BTreeMap::new();
    for e in entries {
        *verdicts.entry(e.record.verdict.clone()).or_default() += 1;
    }
    let mut metrics: serde_json::Map<String, Json> = METRIC_NAMES
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let s = MetricStats::of(run_values(valid.iter().copied(), |m| m.values()[i]));
            (
                name.to_string(),
                serde_json::to_value(s).unwrap_or_default(),
            )
        })
        .collect();
    for (i, name) in PAIR_METRIC_NAMES.iter().enumerate() {
        if let Some(s) = MetricStats::of(run_values(valid.iter().copied(), |m| m.pair_values()[i]))
        {
            metrics.insert(
                name.to_string(),
                serde_json::to_value(s).unwrap_or_default(),
            );
        }
    }
    let values: serde_json::Map<String, Json> = drawn_values(entries)
        .into_iter()
        .filter_map(|(k, (xs, _))| {
            let s = MetricStats::of(xs)?;
            Some((k.clone(), serde_json::to_value(s).unwrap_or_default()))
        })
        .collect();
    let invalid = entries
        .iter()
        .filter(|e| e.record.verdict == "invalid")
        .count();
    json!({
        "scenario_name": manifest.scenario_name,
        "scenario_hash": manifest.scenario_hash,
        "shard": manifest.shard,
        "runs": {
            "expected": manifest.end_run - manifest.first_run,
            "finished": entries.len(),
            "valid": n,
            "invalid": invalid,
            "failed": entries.len() - n - invalid,
        },
        "intervals": {
            "confidence": CONFIDENCE,
            "mean": "student_t",
            "fraction": "wilson",
            "quantiles": "linear interpolation (type 7)",
        },
        "fractions": {
            "stable": fraction(&|e| e.record.stable),
            "lost_target": fraction(&|e| e.record.verdict == "lost_target"),
            "any_frame_lost": fraction(&|e| e.record.metrics.as_ref().is_some_and(|m| m.frames_lost > 0)),
            "diverged": fraction(&|e| e.record.verdict == "diverged"),
        },
        "verdicts": verdicts,
        "metrics": metrics,
        "values": values,
    })
}

/// One figure of each run that has it (`pick` reads it from the run's metrics: metric `i` of
/// [`METRIC_NAMES`], `m.values()[i]`, or of [`PAIR_METRIC_NAMES`], `m.pair_values()[i]`).
fn run_values<'a, I, F>(entries: I, pick: F) -> impl Iterator<Item = f64> + use<'a, I, F>
where
    I: IntoIterator<Item = &'a Entry>,
    F: Fn(&crate::evaluate::RunMetrics) -> Option<f64>,
{
    entries
        .into_iter()
        .filter_map(move |e| e.record.metrics.as_ref().and_then(&pick))
}

/// Each drawn key of any run (sorted), with its numeric values over the runs and the values
/// of the runs that were not stable.
fn drawn_values(entries: &[Entry]) -> BTreeMap<&String, (Vec<f64>, Vec<f64>)> {
    let mut out: BTreeMap<&String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for e in entries {
        for (k, v) in &e.record.values {
            let (all, unstable) = out.entry(k).or_default();
            if let Some(x) = v.as_f64() {
                all.push(x);
                if !e.record.stable {
                    unstable.push(x);
                }
            }
        }
    }
    out
}

/// The bins of a histogram of `xs`: `(lo, width, count)`; `None` without a finite value.
fn bins_of(xs: &[f64]) -> Option<(f64, f64, usize)> {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let bins = ((finite.len() as f64).sqrt().ceil() as usize).clamp(5, 40);
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        lo.abs().max(1.0) * 1e-3
    };
    Some((lo, width, bins))
}

/// Histogram of `xs` on the given bins as a staircase outline (plots draw lines); values
/// outside the bins go to the end bins.
fn staircase(xs: &[f64], (lo, width, bins): (f64, f64, usize)) -> Vec<(f64, f64)> {
    let mut counts = vec![0u32; bins];
    for x in xs.iter().filter(|x| x.is_finite()) {
        let i = (((x - lo) / width).max(0.0) as usize).min(bins - 1);
        counts[i] += 1;
    }
    let mut pts = vec![(lo, 0.0)];
    for (i, c) in counts.iter().enumerate() {
        let a = lo + i as f64 * width;
        pts.push((a, f64::from(*c)));
        pts.push((a + width, f64::from(*c)));
    }
    pts.push((lo + bins as f64 * width, 0.0));
    pts
}

/// Histogram of `xs` as a staircase outline, on bins of its own.
#[cfg(test)]
fn histogram(xs: &[f64]) -> Vec<(f64, f64)> {
    bins_of(xs).map_or_else(Vec::new, |b| staircase(xs, b))
}

/// One histogram panel: key, axis label, values, and the values of the runs that were not
/// stable (drawn keys only, so that the plot shows where along a drawn value the loop breaks).
type Histogram = (String, String, Vec<f64>, Option<Vec<f64>>);

/// The histograms drawn: the key metrics, then up to six numeric drawn values.
fn histograms(entries: &[Entry]) -> Vec<Histogram> {
    let metric = |name: &str| -> Vec<f64> {
        let i = METRIC_NAMES.iter().position(|m| *m == name).unwrap_or(0);
        run_values(entries, |m| m.values()[i]).collect()
    };
    let mut data: Vec<Histogram> = [
        ("rms_error_deg", "RMS tracking error [deg]"),
        ("max_error_deg", "max tracking error [deg]"),
        ("overshoot_pct", "overshoot [%]"),
        ("settling_time_s", "settling time [s]"),
    ]
    .iter()
    .map(|(k, label)| (k.to_string(), label.to_string(), metric(k), None))
    .collect();
    let depth_rms: Vec<f64> = run_values(entries, |m| m.pair_values()[1]).collect();
    if !depth_rms.is_empty() {
        let label = "RMS depth error (stereo minus truth) [m]".to_string();
        data.push((PAIR_METRIC_NAMES[1].to_string(), label, depth_rms, None));
    }
    for (k, (xs, unstable)) in drawn_values(entries).into_iter().take(6) {
        if !xs.is_empty() {
            let label = format!("drawn {}", plot::key_axis_label(k));
            data.push((k.clone(), label, xs, Some(unstable)));
        }
    }
    data
}

/// One histogram's curves: the runs per bin and, on the same bins, the runs that were not
/// stable (when there are any).
fn histogram_series(xs: &[f64], unstable: Option<&[f64]>) -> Vec<Series<'static>> {
    let bins = bins_of(xs);
    let mut series = vec![Series {
        label: "runs per bin",
        points: bins.map_or_else(Vec::new, |b| staircase(xs, b)),
        color: Quantity::Response.color(),
    }];
    if let (Some(u), Some(b)) = (unstable, bins) {
        if !u.is_empty() {
            series.push(Series {
                label: "not stable",
                points: staircase(u, b),
                color: Quantity::Unstable.color(),
            });
        }
    }
    series
}

/// Writes `summary.json` and, when asked, `histograms.png` and `histograms.svg` (key metrics,
/// then each numeric drawn value; each with its mean and the mean's Student-t 95 % interval
/// shaded) and returns the figure.
pub fn write(
    dir: &Path,
    summary: &Json,
    entries: &[Entry],
    plots: bool,
) -> Result<Option<Figure>, BatchError> {
    crate::atomic::write_json(&dir.join("summary.json"), summary)?;
    if !plots || entries.is_empty() {
        return Ok(None);
    }
    let data = histograms(entries);
    let titles: Vec<String> = data
        .iter()
        .map(|(k, _, xs, _)| format!("{k} ({} runs)", xs.len()))
        .collect();
    // the mean and its interval, as summary.json has them
    let stats: Vec<Option<MetricStats>> = data
        .iter()
        .map(|(_, _, xs, _)| MetricStats::of(xs.iter().copied()))
        .collect();
    let mean_labels: Vec<(String, String)> = stats
        .iter()
        .map(|s| match s {
            Some(s) => (
                format!("mean {}", short(s.mean)),
                match s.mean_ci95 {
                    Some([lo, hi]) => format!("95 % CI of the mean [{}, {}]", short(lo), short(hi)),
                    None => String::new(),
                },
            ),
            None => (String::new(), String::new()),
        })
        .collect();
    let panels: Vec<Panel> = data
        .iter()
        .zip(&titles)
        .zip(stats.iter().zip(&mean_labels))
        .map(
            |(((_, label, xs, unstable), title), (st, (mean_l, ci_l)))| Panel {
                title,
                x_label: label,
                y_label: "runs [count]",
                log_x: false,
                series: histogram_series(xs, unstable.as_deref()),
                markers: st
                    .iter()
                    .map(|s| Marker {
                        label: mean_l,
                        x: s.mean,
                        color: Quantity::Mean.color(),
                    })
                    .collect(),
                bands: st
                    .iter()
                    .filter_map(|s| s.mean_ci95)
                    .map(|[lo, hi]| Band {
                        label: ci_l,
                        x0: lo,
                        x1: hi,
                        color: Quantity::Mean.color(),
                        opacity: 0.25,
                    })
                    .collect(),
            },
        )
        .collect();
    Ok(Some(plot::draw(
        &dir.join("histograms.png"),
        &panels,
        900,
        260,
    )?))
}

/// Four significant digits, for legend labels.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_not_stable_runs_are_counted_on_the_bins_of_all_runs() {
        let all: Vec<f64> = (0..100).map(|i| f64::from(i) * 0.02 + 0.5).collect();
        // the loop breaks above 1.6 (a gain factor, say)
        let unstable: Vec<f64> = all.iter().copied().filter(|x| *x > 1.6).collect();
        let b = bins_of(&all).unwrap();
        let (h_all, h_bad) = (staircase(&all, b), staircase(&unstable, b));
        assert_eq!(h_all.len(), h_bad.len());
        let plateaus = |h: &[(f64, f64)]| -> Vec<(f64, f64)> {
            h.iter().skip(1).step_by(2).copied().collect()
        };
        let total: f64 = plateaus(&h_bad).iter().map(|p| p.1).sum();
        assert_eq!(total, unstable.len() as f64);
        for (a, u) in plateaus(&h_all).iter().zip(plateaus(&h_bad)) {
            assert_eq!(a.0, u.0, "the same bin edges");
            assert!(u.1 <= a.1);
            // bins wholly below the break hold no unstable run
            if a.0 + b.1 <= 1.6 {
                assert_eq!(u.1, 0.0, "bin at {}", a.0);
            }
        }
    }

    #[test]
    fn histogram_counts_every_value() {
        let xs: Vec<f64> = (0..100).map(|i| f64::from(i) * 0.1).collect();
        let h = histogram(&xs);
        // the outline's plateaus add up to the number of values
        let total: f64 = h.iter().skip(1).step_by(2).map(|p| p.1).sum();
        assert_eq!(total, 100.0);
        assert_eq!(h.first().unwrap().1, 0.0);
        assert!(histogram(&[]).is_empty());
        let same = histogram(&[2.0, 2.0, 2.0]);
        assert_eq!(same.iter().map(|p| p.1).fold(0.0, f64::max), 3.0);
    }
}
