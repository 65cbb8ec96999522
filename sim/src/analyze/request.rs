//! An analysis request checked whole before any work, the one set of pre-checks the CLI, the
//! Python package and [`super::analyze`] share: the axis, the Pade order, the delays
//! given (or the scenario's own), the latency values, and the loop's gains and time constants
//! ([`crate::analysis::inputs`]). A refused request says which input it was refused for
//! ([`RequestInput`]), so that each front end words the message with its own flag or argument.

use crate::analysis::error::{AnalysisError, Refusal};
use crate::analysis::inputs::{check_analysis_delay, check_latency_samples, check_loop_inputs};
use crate::analysis::pade::check_order;
use crate::analysis::random::{LatencyDistribution, MAX_LATENCY_SAMPLES};
use crate::model::{short, AxisName, LatencySource};
use crate::scenario::Scenario;

/// What to analyse.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyzeOptions {
    /// Axis.
    pub axis: AxisName,
    /// Delays, s; empty = the scenario's latency.
    pub delays: Vec<f64>,
    /// Order of the Pade approximant compared with the exact delay (default 3, as the paper).
    pub pade_order: usize,
    /// A latency distribution to analyse instead of the scenario's (e.g. a run's
    /// `frames.csv`), with the name of where it came from.
    pub latency: Option<(LatencyDistribution, String)>,
}

/// The delays a scenario implies when none are given, with a note on how they were chosen.
pub fn scenario_delays(sc: &Scenario) -> Result<(Vec<f64>, Option<String>), AnalysisError> {
    Ok(match &sc.latency.source {
        LatencySource::Fixed { tau_s } => (vec![*tau_s], None),
        LatencySource::Lognormal { median_s, .. } => (
            vec![*median_s],
            Some("lognormal latency: analysed at its median".into()),
        ),
        LatencySource::Uniform { min_s, max_s } => (
            vec![*min_s, *max_s],
            Some("uniform latency: analysed at both ends of its range".into()),
        ),
        LatencySource::Trace { values_s, .. } => {
            let max = values_s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !max.is_finite() {
                return Err(AnalysisError::InvalidInput(Refusal::EmptyLatencyTrace));
            }
            (
                vec![max],
                Some("latency trace: analysed at its largest value".into()),
            )
        }
        LatencySource::Measured => {
            return Err(AnalysisError::InvalidInput(Refusal::MeasuredLatency))
        }
    })
}

/// The input a request was refused for.
#[derive(Debug, Clone, PartialEq)]
pub enum RequestInput {
    /// The axis named.
    Axis,
    /// The camera named (`--camera`).
    Camera,
    /// The Pade order.
    PadeOrder,
    /// The delay at `index` of the delays given.
    Delay { index: usize, value: f64 },
    /// The latency distribution given to analyse.
    Latency,
    /// The scenario's latency, when no delay is given: it implies no delay.
    ScenarioLatency,
    /// A delay the scenario's latency implies, when no delay is given.
    ScenarioDelay { value: f64 },
    /// The scenario's loop (its gains and time constants; the error names the key).
    Scenario,
}

/// A request refused before any work: which input, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {error}", describe(input))]
pub struct RequestError {
    pub input: RequestInput,
    #[source]
    pub error: AnalysisError,
}

fn describe(input: &RequestInput) -> String {
    match input {
        RequestInput::Axis => "axis".into(),
        RequestInput::Camera => "camera".into(),
        RequestInput::PadeOrder => "pade_order".into(),
        RequestInput::Delay { index, value } => format!("delays[{index}] = {}", short(*value)),
        RequestInput::Latency => "latency".into(),
        RequestInput::ScenarioLatency => "the scenario's latency".into(),
        RequestInput::ScenarioDelay { value } => {
            format!(
                "the scenario's latency ([latency]), delay {} s",
                short(*value)
            )
        }
        RequestInput::Scenario => "the scenario".into(),
    }
}

impl RequestError {
    /// Whether the user's input caused it (rather than a numerical failure).
    pub fn is_input_error(&self) -> bool {
        self.error.is_input_error()
    }

    /// The kind of the analysis error it carries.
    pub fn kind(&self) -> crate::model::ErrorKind {
        self.error.kind()
    }
}

fn refused(input: RequestInput) -> impl FnOnce(AnalysisError) -> RequestError {
    move |error| RequestError { input, error }
}

/// A checked request: what to analyse on which scenario, and the delays analysed (the given
/// ones, or the scenario's own with a note on how they were chosen).
#[derive(Debug, Clone)]
pub struct AnalyzeRequest<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) options: AnalyzeOptions,
    pub(super) delays: Vec<f64>,
    pub(super) delay_note: Option<String>,
    /// Which of the head's loops it is, when the head has more than one kind.
    pub(super) head_loop: Option<HeadLoopLabel>,
}

/// How a report names a loop of a two-camera head, with what its model leaves out.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct HeadLoopLabel {
    /// The camera, for a head with two.
    pub camera: Option<&'static str>,
    /// The loop's name where it is not the analysed axis' (`vergence`).
    pub axis: Option<&'static str>,
    pub notes: Vec<String>,
}

impl<'a> AnalyzeRequest<'a> {
    /// Checks a request as a front end receives it: the axis by name, the Pade order, the
    /// delays (empty: the scenario's own), a latency distribution with the name of where it
    /// came from (a run's `frames.csv`, a list of values).
    pub fn new(
        scenario: &'a Scenario,
        axis: &str,
        delays: Vec<f64>,
        pade_order: usize,
        latency: Option<(LatencyDistribution, String)>,
    ) -> Result<Self, RequestError> {
        let axis = axis
            .parse::<AxisName>()
            .map_err(|e| refused(RequestInput::Axis)(e.into()))?;
        Self::checked(
            scenario,
            AnalyzeOptions {
                axis,
                delays,
                pade_order,
                latency,
            },
        )
    }

    /// Checks typed options (the axis already parsed).
    pub fn checked(scenario: &'a Scenario, options: AnalyzeOptions) -> Result<Self, RequestError> {
        check_order(options.pade_order).map_err(refused(RequestInput::PadeOrder))?;
        for (index, &value) in options.delays.iter().enumerate() {
            check_analysis_delay(value).map_err(refused(RequestInput::Delay { index, value }))?;
        }
        if let Some((latency, _)) = &options.latency {
            check_latency(latency).map_err(refused(RequestInput::Latency))?;
        }
        let (delays, delay_note) = if options.delays.is_empty() {
            let (own, note) =
                scenario_delays(scenario).map_err(refused(RequestInput::ScenarioLatency))?;
            for &value in &own {
                check_analysis_delay(value)
                    .map_err(refused(RequestInput::ScenarioDelay { value }))?;
            }
            (own, note)
        } else {
            (options.delays.clone(), None)
        };
        check_loop_inputs(&scenario.axes, &scenario.outer, options.axis)
            .map_err(refused(RequestInput::Scenario))?;
        Ok(Self {
            scenario,
            options,
            delays,
            delay_note,
            head_loop: None,
        })
    }

    /// The scenario analysed.
    pub fn scenario(&self) -> &'a Scenario {
        self.scenario
    }

    /// What is analysed, as given.
    pub fn options(&self) -> &AnalyzeOptions {
        &self.options
    }

    /// The axis analysed.
    pub fn axis(&self) -> AxisName {
        self.options.axis
    }

    /// The delays analysed: the given ones, or the scenario's own.
    pub fn delays(&self) -> &[f64] {
        &self.delays
    }
}

/// A latency distribution to analyse: samples not too many, not empty and each within the
/// analysis' delay range; a parametric one valid.
fn check_latency(latency: &LatencyDistribution) -> Result<(), AnalysisError> {
    match latency {
        LatencyDistribution::Samples(v) if v.len() > MAX_LATENCY_SAMPLES => {
            Err(AnalysisError::InvalidInput(Refusal::TooManyLatencyValues {
                count: v.len(),
                most: MAX_LATENCY_SAMPLES,
            }))
        }
        LatencyDistribution::Samples(v) => check_latency_samples(v),
        d => d.validate(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(name: &str) -> Scenario {
        let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        Scenario::load(std::path::Path::new(&path), &[]).unwrap()
    }

    #[test]
    fn each_input_is_named_when_refused() {
        let sc = scenario("paper_step.toml");
        let input = |axis: &str, delays: Vec<f64>, order: usize, latency: Option<Vec<f64>>| {
            AnalyzeRequest::new(
                &sc,
                axis,
                delays,
                order,
                latency.map(|v| (LatencyDistribution::Samples(v), "test".into())),
            )
            .unwrap_err()
            .input
        };
        assert_eq!(input("roll", vec![], 3, None), RequestInput::Axis);
        assert_eq!(input("pan", vec![], 21, None), RequestInput::PadeOrder);
        assert_eq!(
            input("pan", vec![0.1, -1.0], 3, None),
            RequestInput::Delay {
                index: 1,
                value: -1.0
            }
        );
        assert_eq!(
            input("pan", vec![0.1], 3, Some(vec![])),
            RequestInput::Latency
        );
        let e = AnalyzeRequest::new(&sc, "pan", vec![-1.0], 3, None).unwrap_err();
        assert!(e.is_input_error());
        assert!(e.to_string().starts_with("delays[0] = -1: "), "{e}");
        let r = AnalyzeRequest::new(&sc, "pan", vec![], 3, None).unwrap();
        assert_eq!(r.delays(), &[0.1]);
        assert_eq!(r.axis(), AxisName::Pan);
    }
}
