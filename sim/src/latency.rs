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

/// Largest latency trace file, bytes (a `frames.csv` of a million frames is ~150 MB).
pub const MAX_TRACE_BYTES: u64 = 256 * 1024 * 1024;

/// Longest line of a latency trace, bytes (a `frames.csv` row is ~200).
pub const MAX_TRACE_LINE_BYTES: usize = 64 * 1024;

/// Most values a latency trace may hold (80 MB of numbers).
pub const MAX_TRACE_VALUES: usize = 10_000_000;

/// A reader that fails, instead of growing a buffer without end, when the file passes
/// [`MAX_TRACE_BYTES`] or a line passes [`MAX_TRACE_LINE_BYTES`] (`/dev/zero`, a binary file).
struct Bounded<R> {
    inner: R,
    total: u64,
    line: usize,
    lines: usize,
}

impl<R: std::io::Read> std::io::Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.total += n as u64;
        if self.total > MAX_TRACE_BYTES {
            return Err(std::io::Error::other(format!(
                "is larger than {MAX_TRACE_BYTES} bytes, the limit for a latency trace"
            )));
        }
        for b in &buf[..n] {
            if *b == b'\n' {
                self.line = 0;
                self.lines += 1;
            } else {
                self.line += 1;
                if self.line > MAX_TRACE_LINE_BYTES {
                    return Err(std::io::Error::other(format!(
                        "line {} is longer than {MAX_TRACE_LINE_BYTES} bytes, the limit for \
                         a latency trace (is it a CSV?)",
                        self.lines + 1
                    )));
                }
            }
        }
        Ok(n)
    }
}

/// Reads the `latency_s` column of a CSV (e.g. `frames.csv` of an earlier run); rows with an
/// empty `latency_s` (dropped frames) are skipped. A file of bare numbers, one per line, is
/// accepted too. The file is streamed with bounds: at most [`MAX_TRACE_BYTES`] bytes, lines of
/// at most [`MAX_TRACE_LINE_BYTES`] and [`MAX_TRACE_VALUES`] values. Errors are messages for the
/// scenario error that names `latency.path`.
pub fn read_trace(path: &Path) -> Result<Vec<f64>, String> {
    let file = std::fs::File::open(path)
        .map_err(|e| format!("cannot read latency trace {}: {e}", path.display()))?;
    read_trace_from(file, path)
}

/// [`read_trace`] from any reader; `path` names it in messages.
pub fn read_trace_from(input: impl std::io::Read, path: &Path) -> Result<Vec<f64>, String> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(Bounded {
            inner: input,
            total: 0,
            line: 0,
            lines: 0,
        });
    let csv_error = |e: csv::Error| match e.kind() {
        csv::ErrorKind::Io(io) => format!("latency trace {shown} {io}"),
        _ => match e.position() {
            Some(p) => format!("{shown}:{}: {e}", p.line()),
            None => format!("{shown}: {e}"),
        },
    };
    let mut records = reader.records();
    let first = loop {
        match records.next() {
            None => return Err(format!("latency trace {shown} is empty")),
            Some(r) => {
                let r = r.map_err(csv_error)?;
                if !r.iter().all(str::is_empty) {
                    break r;
                }
            }
        }
    };
    let (column, mut values) = match first.iter().position(|h| h == "latency_s") {
        Some(c) => (c, Vec::new()),
        None if first.len() == 1 => match first[0].parse::<f64>() {
            Ok(v) => (0, vec![check_latency(v, &shown, line_of(&first))?]),
            Err(_) => return Err(format!("{shown}: no `latency_s` column")),
        },
        None => return Err(format!("{shown}: no `latency_s` column in the header")),
    };
    for r in records {
        let r = r.map_err(csv_error)?;
        let cell = r.get(column).unwrap_or("");
        if cell.is_empty() {
            continue;
        }
        let line = line_of(&r);
        let v: f64 = cell
            .parse()
            .map_err(|_| format!("{shown}:{line}: `{cell}` is not a number"))?;
        if values.len() == MAX_TRACE_VALUES {
            return Err(format!(
                "latency trace {shown} has more than {MAX_TRACE_VALUES} values, the limit"
            ));
        }
        values.push(check_latency(v, &shown, line)?);
    }
    if values.is_empty() {
        return Err(format!("latency trace {shown} has no values"));
    }
    Ok(values)
}

fn line_of(r: &csv::StringRecord) -> u64 {
    r.position().map_or(0, |p| p.line())
}

fn check_latency(v: f64, shown: &impl std::fmt::Display, line: u64) -> Result<f64, String> {
    if v >= 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "{shown}:{line}: latency must be a finite number >= 0, got {v}"
        ))
    }
}

/// Step of frame `k`'s capture: the first physics step at or after `k / frame_rate` (the
/// loop's rule, `engine::run`).
pub fn frame_step(k: u64, frame_period_s: f64, dt_s: f64) -> u64 {
    ((k as f64 * frame_period_s) / dt_s - 1e-9).ceil() as u64
}

/// How many latency values a run of `steps` physics steps draws from a trace: one per
/// processed frame. Pipelined, every frame captured at a step `<= steps` is processed. With a
/// single worker a frame captured while the previous one is in flight is dropped and draws
/// none; which frames those are depends only on the trace, `dt_s` and the frame period, so
/// the worker's schedule is replayed here (the same busy rule as `delay::DelayLine`: busy
/// while `step < arrival step`). A run that stops early (divergence) draws fewer. Returns
/// `Ok(needed)` when the trace is long enough, `Err(needed_at_least)` when it runs out, the
/// count at which it ran out plus one.
pub fn trace_values_needed(
    values_s: &[f64],
    steps: u64,
    dt_s: f64,
    frame_period_s: f64,
    processing: crate::scenario::ProcessingKind,
) -> Result<u64, u64> {
    use crate::scenario::ProcessingKind;
    // Frames captured at steps 0..=steps.
    let frames = {
        let guess = ((steps as f64 * dt_s) / frame_period_s).floor().max(0.0) as u64;
        let mut f = guess.saturating_sub(2);
        while f > 0 && frame_step(f - 1, frame_period_s, dt_s) > steps {
            f -= 1;
        }
        while frame_step(f, frame_period_s, dt_s) <= steps {
            f += 1;
        }
        f
    };
    match processing {
        ProcessingKind::Pipelined => {
            if frames <= values_s.len() as u64 {
                Ok(frames)
            } else {
                Err(frames)
            }
        }
        ProcessingKind::SingleWorker => {
            let (mut k, mut used) = (0u64, 0u64);
            while k < frames {
                let Some(tau) = values_s.get(used as usize) else {
                    return Err(used + 1);
                };
                used += 1;
                let capture = frame_step(k, frame_period_s, dt_s);
                let arrival = capture.saturating_add(crate::delay::latency_steps(*tau, dt_s));
                // The next processed frame is the first one captured at or after `arrival`.
                k += 1;
                if frame_step(k, frame_period_s, dt_s) < arrival {
                    let guess = ((arrival as f64 * dt_s) / frame_period_s).floor() as u64;
                    k = k.max(guess.saturating_sub(2).min(frames));
                    while k < frames && frame_step(k, frame_period_s, dt_s) < arrival {
                        k += 1;
                    }
                }
            }
            Ok(used)
        }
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
