//! The analysis' delay margins of a scenario's loop, drawn on sweep plots and compared with
//! the simulated stability boundary.
//!
//! The linear model is the scenario's axis loop as `sim::analysis` builds it
//! ([`crate::scenario::Scenario::loop_model`]): the inner PI and the drive (PT1 or DC motor), the outer law
//! and gain, and the pixel-to-angle factor at the axis' initial zoom. What the linear model leaves out is said in [`DelayMargins::note`]:
//! output, rate and position limits, zoom moving during the run. The sampled-data margin
//! follows the scenario's processing mode: with a single worker it is the frame-drop-aware
//! limit of [`crate::analysis::timing`] (the simulator's timing at its `dt`).

use crate::analysis::jitter::jitter_limit;
use crate::analysis::margins::critical_delay;
use crate::analysis::sampled::{sampled_delay_margin, sampled_scan_limit};
use crate::analysis::timing::{processing_name, single_worker_delay_margin, Timing};
use crate::scenario::{self, AxisName, PixelToAngleKind, ProcessingKind, Scenario};
use serde::Serialize;

/// The standard normal's 99 % quantile: a lognormal's 1 %..99 % range is
/// `median * e^{-+ z sigma}`.
const LOGNORMAL_SPREAD_Z: f64 = 2.326_347_874_040_841;

/// The delay margins of one axis loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayMargins {
    pub axis: &'static str,
    /// Camera frame period the sampled view uses, s.
    pub frame_period_s: f64,
    /// Largest stable dead-time of the continuous loop with the exact delay `e^{-s tau}`, s
    /// (`None`: stable for every delay, or the analysis could not be done; see `note`).
    pub continuous_delay_margin_s: Option<f64>,
    /// Smallest dead-time at which the loop sampled at the frame rate (measurement held until
    /// the next arrives) is unstable, for the scenario's processing mode, s.
    pub sampled_delay_margin_s: Option<f64>,
    /// The processing mode `sampled_delay_margin_s` is for (`single_worker`, `pipelined`).
    pub processing: &'static str,
    /// The sampled-data margin with every frame processed (`pipelined`), s.
    pub pipelined_sampled_delay_margin_s: Option<f64>,
    /// For a lognormal latency: the largest median whose 1 %..99 % range the jitter margin
    /// covers (continuous loop, Kao-Lincoln: any delay varying inside that range keeps the
    /// loop stable; the 2 % outside it are not covered), s. `None` for other latencies.
    pub jitter_limit_s: Option<f64>,
    /// What the linear model leaves out of this scenario, or why a margin is missing.
    pub note: Option<String>,
}

/// Parts of the scenario the linear model leaves out.
fn caveats(scenario: &Scenario, axis: AxisName) -> Vec<String> {
    let a = scenario.axes.get(axis);
    let mut out = Vec::new();
    let limited = a.u_max.is_finite()
        || a.rate_max.is_finite()
        || matches!(&a.drive, scenario::Drive::DcMotor(m) if m.v_max.is_finite() || m.i_max_a.is_finite());
    if limited {
        out.push(format!(
            "{} axis limits are not in the linear model",
            axis.as_str()
        ));
    }
    if scenario.outer.zoom.mode != crate::scenario::ZoomModeKind::Off
        && scenario.outer.pixel_to_angle == PixelToAngleKind::Calibrated
    {
        out.push("the loop gain changes as the zoom moves; margins are at the initial zoom".into());
    }
    out
}

/// Delay margins of one axis of a scenario. Never fails: what cannot be computed is `None`
/// with the reason in `note`.
pub fn delay_margins(scenario: &Scenario, axis: AxisName) -> DelayMargins {
    let t = scenario.camera.frame_period_s();
    let mut notes = caveats(scenario, axis);
    let (mut continuous, mut sampled, mut pipelined, mut jitter) = (None, None, None, None);
    let processing = scenario.latency.processing;
    match scenario.loop_model(axis) {
        Ok(model) => {
            match model.open_loop().and_then(|g0| critical_delay(&g0)) {
                Ok(Some(c)) => continuous = Some(c),
                Ok(None) => notes
                    .push("no gain crossover: the continuous loop is stable for any delay".into()),
                Err(e) => notes.push(format!("continuous margin: {e}")),
            }
            if let scenario::LatencySource::Lognormal { sigma, .. } = scenario.latency.source {
                let z = LOGNORMAL_SPREAD_Z * sigma;
                match model
                    .open_loop()
                    .and_then(|g0| jitter_limit(&g0, (-z).exp(), z.exp()))
                {
                    Ok(v) => jitter = v,
                    Err(e) => notes.push(format!("jitter limit: {e}")),
                }
            }
            match sampled_delay_margin(&model, t) {
                Ok(v) => pipelined = v,
                Err(e) => notes.push(format!("pipelined sampled margin: {e}")),
            }
            let mode = match processing {
                ProcessingKind::Pipelined => sampled_delay_margin(&model, t),
                ProcessingKind::SingleWorker => {
                    single_worker_delay_margin(&model, t, Timing::Engine { dt: scenario.dt_s })
                }
            };
            match mode {
                Ok(Some(s)) => sampled = Some(s),
                Ok(None) => notes.push(match sampled_scan_limit(&model, t) {
                    Ok(l) => format!("the sampled loop is stable for every delay up to {l:.3} s (the scanned range)"),
                    Err(e) => format!("sampled margin: {e}"),
                }),
                Err(e) => notes.push(format!("sampled margin: {e}")),
            }
        }
        Err(e) => notes.push(format!("no linear model: {e}")),
    }
    DelayMargins {
        axis: axis.as_str(),
        frame_period_s: t,
        continuous_delay_margin_s: continuous,
        sampled_delay_margin_s: sampled,
        processing: processing_name(processing),
        pipelined_sampled_delay_margin_s: pipelined,
        jitter_limit_s: jitter,
        note: (!notes.is_empty()).then(|| notes.join("; ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::LoopModel;
    use crate::scenario::ScenarioSource;
    use std::path::Path;

    const PAPER: &str = r#"
duration_s = 1.0
[axes.pan]
kc = 0.5
tc_s = 0.2
km = 1.0
tm_s = 1.0
[axes.tilt]
kc = 0.5
tc_s = 0.2
km = 1.0
tm_s = 1.0
[axes.zoom]
kc = 0.5
tc_s = 0.2
km = 1.0
tm_s = 1.0
[outer]
law = "paper"
kp = 1.0
[latency]
kind = "fixed"
tau_s = 0.1
processing = "pipelined"
[object]
trajectory = { kind = "static", pan_deg = 10.0, distance_m = 5.0 }
"#;

    #[test]
    fn the_paper_scenario_is_the_paper_reference_model() {
        let s = ScenarioSource::parse(Path::new("paper.toml"), PAPER.into())
            .unwrap()
            .build(&[])
            .unwrap();
        assert_eq!(
            s.loop_model(AxisName::Pan).unwrap(),
            LoopModel::paper_reference()
        );
        let m = delay_margins(&s, AxisName::Pan);
        assert_eq!(m.note, None);
        let c = m.continuous_delay_margin_s.unwrap();
        let d = m.sampled_delay_margin_s.unwrap();
        // the zero-order hold costs about half a frame of delay (Astrom & Wittenmark)
        assert!(d < c && (c - d - 0.02).abs() < 0.01, "{c} {d}");
    }

    #[test]
    fn calibrated_pixel_gain_scales_with_zoom_and_limits_are_noted() {
        let text = PAPER
            .replace(
                "law = \"paper\"",
                "law = \"paper\"\npixel_to_angle = \"calibrated\"",
            )
            .replace("min = 1.0", "")
            .replace(
                "[axes.zoom]\nkc = 0.5",
                "[axes.zoom]\ninitial = 2.0\nkc = 0.5",
            )
            .replace("[axes.pan]\n", "[axes.pan]\nu_max = 3.0\n");
        let s = ScenarioSource::parse(Path::new("cal.toml"), text)
            .unwrap()
            .build(&[])
            .unwrap();
        assert_eq!(s.loop_model(AxisName::Pan).unwrap().error_scale, 2.0);
        let m = delay_margins(&s, AxisName::Pan);
        assert!(m.note.unwrap().contains("limits"));
        // twice the loop gain: a smaller margin than the reference
        let reference = delay_margins(
            &ScenarioSource::parse(Path::new("p.toml"), PAPER.into())
                .unwrap()
                .build(&[])
                .unwrap(),
            AxisName::Pan,
        );
        assert!(m.sampled_delay_margin_s.unwrap() < reference.sampled_delay_margin_s.unwrap());
    }
}
