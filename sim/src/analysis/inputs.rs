//! The analysis' input ranges, checked once before any work by [`super::request`] (for the
//! CLI, Python and [`crate::analyze::analyze`] alike). Inside them every figure is computed, or is `null` with
//! a note where it is not representable in floating point; outside them the request is
//! refused (exit 2) with the key and the range named.
//!
//! Why these ranges: with gains of 0 or 1e-6..1e6 in magnitude and time constants in [1e-6, 1e6] s the open
//! loop's coefficients stay within about 1e-30..1e30, so its companion matrices, Pade
//! products and `|G0(jw)|` on the searched frequency range are far from overflow; a delay
//! up to 1e4 s keeps `w tau` and the frame counts of the sampled views precise.

use super::error::{check_delay, AnalysisError, Refusal, Result};
use crate::model::{short, Axes, AxisName, Drive, LinearLaw, Outer, ZoomModeKind};

/// Largest delay the analysis takes, s: far above any vision latency, and below where the
/// exact-delay phase `w tau` and the frame counts of the sampled views stop being
/// representable with useful precision. Checked before any work starts.
pub const MAX_ANALYSIS_DELAY_S: f64 = 1e4;

/// Checks a delay against [`MAX_ANALYSIS_DELAY_S`] (and that it is finite and >= 0).
pub fn check_analysis_delay(tau: f64) -> Result<f64> {
    check_delay(tau)?;
    if tau > MAX_ANALYSIS_DELAY_S {
        return Err(AnalysisError::InvalidInput(Refusal::DelayAboveLimit {
            tau_s: tau,
            limit_s: MAX_ANALYSIS_DELAY_S,
        }));
    }
    Ok(tau)
}

/// Largest magnitude of an outer gain (`outer.kp`, `outer.ki_per_s`, `outer.zoom.kp`,
/// `outer.params.model_gain_factor`) and of an axis' `kc` and `km` the analysis takes.
pub const MAX_ANALYSIS_GAIN: f64 = 1e6;

/// Smallest magnitude of a nonzero gain: below it the loop's coefficients span more than
/// the root finders resolve (`outer.kp = 1e-300` leaves the characteristic polynomial's
/// roots undetermined).
pub const MIN_ANALYSIS_GAIN: f64 = 1e-6;

/// Range of an axis' `tc_s` and `tm_s` the analysis takes, s.
pub const ANALYSIS_TIME_CONSTANT_S: (f64, f64) = (1e-6, 1e6);

fn out_of_range(key: impl Into<String>, value: f64, range: String) -> AnalysisError {
    AnalysisError::OutOfRange {
        key: key.into(),
        value: short(value),
        range,
    }
}

/// A gain: 0, or `MIN_ANALYSIS_GAIN <= |v| <= MAX_ANALYSIS_GAIN`.
fn gain(key: &str, v: f64) -> Result<()> {
    if v == 0.0 || (MIN_ANALYSIS_GAIN..=MAX_ANALYSIS_GAIN).contains(&v.abs()) {
        Ok(())
    } else {
        Err(out_of_range(
            key,
            v,
            format!(
                "0 or {} <= |{key}| <= {}",
                short(MIN_ANALYSIS_GAIN),
                short(MAX_ANALYSIS_GAIN)
            ),
        ))
    }
}

/// A time constant within [`ANALYSIS_TIME_CONSTANT_S`].
fn time_constant(key: &str, v: f64) -> Result<()> {
    let (lo, hi) = ANALYSIS_TIME_CONSTANT_S;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(out_of_range(
            key,
            v,
            format!("[{}, {}] s", short(lo), short(hi)),
        ))
    }
}

/// A delay: finite, `>= 0` and at most [`MAX_ANALYSIS_DELAY_S`].
pub fn check_delay_key(key: &str, v: f64) -> Result<()> {
    if (0.0..=MAX_ANALYSIS_DELAY_S).contains(&v) {
        Ok(())
    } else {
        Err(out_of_range(
            key,
            v,
            format!("[0, {}] s", short(MAX_ANALYSIS_DELAY_S)),
        ))
    }
}

/// Latency values to analyse (a `--latency` file, Python `latency=`): not empty, each a
/// delay within the analysis' range (the first bad one named by its position, from 1).
pub fn check_latency_samples(v: &[f64]) -> Result<()> {
    if v.is_empty() {
        return Err(AnalysisError::InvalidInput(Refusal::NoLatencyValues));
    }
    for (i, &t) in v.iter().enumerate() {
        check_delay_key(&format!("latency value {} of {}", i + 1, v.len()), t)?;
    }
    Ok(())
}

/// The gains and time constants of the loop analysed on `axis`, by their scenario keys.
pub fn check_loop_inputs(axes: &Axes, outer: &Outer, axis: AxisName) -> Result<()> {
    let a = axes.get(axis);
    let name = axis.as_str();
    gain(&format!("axes.{name}.kc"), a.kc)?;
    time_constant(&format!("axes.{name}.tc_s"), a.tc_s)?;
    if let Drive::Pt1 { km, tm_s } = a.drive {
        gain(&format!("axes.{name}.km"), km)?;
        time_constant(&format!("axes.{name}.tm_s"), tm_s)?;
    }
    if axis == AxisName::Zoom {
        if outer.zoom.mode != ZoomModeKind::Off {
            gain("outer.zoom.kp", outer.zoom.kp)?;
        }
        return Ok(());
    }
    // the law's linear form, as the model will read it; a law without one is refused later
    match outer.linear[(axis == AxisName::Tilt) as usize] {
        Some(LinearLaw::Paper { kp } | LinearLaw::LookAt { kp }) => gain("outer.kp", kp),
        Some(LinearLaw::Pi { kp, ki_per_s }) => {
            gain("outer.kp", kp)?;
            gain("outer.ki_per_s", ki_per_s)
        }
        Some(LinearLaw::Smith {
            kp,
            ki_per_s,
            model_gain_factor,
            assumed_delay_s,
        }) => {
            gain("outer.kp", kp)?;
            gain("outer.ki_per_s", ki_per_s)?;
            gain("outer.params.model_gain_factor", model_gain_factor)?;
            match assumed_delay_s {
                Some(d) => check_delay_key("outer.params.assumed_delay_s", d),
                None => Ok(()),
            }
        }
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::random::LatencyDistribution;
    use crate::analyze::{analyze, AnalyzeOptions};
    use crate::scenario::Override;
    use crate::scenario::Scenario;
    use toml_edit::Value;

    fn scenario(name: &str, sets: &[(&str, Value)]) -> Scenario {
        let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        let o: Vec<Override> = sets
            .iter()
            .map(|(k, v)| Override::new(k, v.clone()))
            .collect();
        Scenario::load(std::path::Path::new(&path), &o).unwrap()
    }

    fn opts(latency: Option<Vec<f64>>) -> AnalyzeOptions {
        AnalyzeOptions {
            axis: AxisName::Pan,
            delays: vec![0.1],
            pade_order: 3,
            latency: latency.map(|v| (LatencyDistribution::Samples(v), "test".into())),
        }
    }

    #[test]
    fn gains_outside_the_range_are_refused_by_key_before_any_work() {
        for (key, v) in [
            ("outer.kp", 1e300),
            ("outer.kp", 1e-300),
            ("axes.pan.kc", 2e6),
        ] {
            let sc = scenario("paper_step.toml", &[(key, Value::from(v))]);
            let e = analyze(&sc, &opts(None)).unwrap_err();
            assert!(e.is_input_error());
            let m = e.to_string();
            assert!(
                m.contains(key) && m.contains("1e6") && !m.contains("--"),
                "{m}"
            );
        }
        let sc = scenario(
            "paper_step.toml",
            &[
                ("outer.law", Value::from("pi")),
                ("outer.ki_per_s", Value::from(1e308)),
            ],
        );
        let m = analyze(&sc, &opts(None)).unwrap_err().to_string();
        assert!(m.contains("outer.ki_per_s"), "{m}");
        // the range's ends are answered
        for v in [1e-6, 1e6] {
            let sc = scenario("paper_step.toml", &[("outer.kp", Value::from(v))]);
            analyze(&sc, &opts(None)).unwrap();
        }
    }

    #[test]
    fn latency_values_are_refused_when_empty_or_out_of_range() {
        let sc = scenario("paper_jitter.toml", &[]);
        let e = analyze(&sc, &opts(Some(Vec::new()))).unwrap_err();
        assert!(
            e.is_input_error() && e.to_string().contains("no latency values"),
            "{e}"
        );
        for bad in [10001.0, 1e300, -1.0, f64::NAN] {
            let e = analyze(&sc, &opts(Some(vec![0.3, bad]))).unwrap_err();
            let m = e.to_string();
            assert!(
                m.contains("latency value 2 of 2") && m.contains("[0, 10000] s"),
                "{m}"
            );
        }
        analyze(&sc, &opts(Some(vec![0.3, 1e4]))).unwrap();
    }
}
