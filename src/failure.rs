//! How a command fails: the error, its kind (the input's fault or the run's), and the one
//! place that turns a kind into the process' exit code. Library errors answer their kind
//! themselves (`kind()`); this module only finds which library error an `anyhow::Error`
//! holds, and words a request parameter with the flag that gives it.

use sim::param::Param;
use sim::ErrorKind;

/// A usage error found by the CLI itself (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// An error with the kind that decides the exit code.
#[derive(Debug)]
pub struct Failure {
    pub kind: ErrorKind,
    pub error: anyhow::Error,
}

/// The exit code of a failure of `kind`: bad input 2, a run-time failure 1 (0 is success).
pub fn exit_code(kind: ErrorKind) -> u8 {
    match kind {
        ErrorKind::Input => 2,
        ErrorKind::Runtime => 1,
    }
}

impl Failure {
    /// A run-time failure (exit code 1).
    pub fn runtime(error: anyhow::Error) -> Self {
        Failure {
            kind: ErrorKind::Runtime,
            error,
        }
    }

    /// The process' exit code.
    pub fn code(&self) -> u8 {
        exit_code(self.kind)
    }
}

/// The flag that gives a library request's parameter.
pub fn flag(param: Param) -> &'static str {
    match param {
        Param::Threads => "--threads",
        Param::Runs => "--runs",
        Param::Vary => "--vary",
        Param::Critical => "--critical",
        Param::CriticalTolerance => "--tol",
        Param::CriticalMax => "--critical-max",
        Param::GrowthThreshold => "--growth-threshold",
        Param::Shard => "--shard",
    }
}

/// The kind of the library error `error` holds; any other error (I/O, a formatting failure)
/// is the run's.
fn kind_of(error: &anyhow::Error) -> ErrorKind {
    if let Some(e) = error.downcast_ref::<sim::SimError>() {
        e.kind()
    } else if let Some(e) = error.downcast_ref::<sim::sweep::SweepError>() {
        e.kind()
    } else if let Some(e) = error.downcast_ref::<sim::batch::BatchError>() {
        e.kind()
    } else if let Some(e) = error.downcast_ref::<sim::analysis::AnalysisError>() {
        e.kind()
    } else if error
        .downcast_ref::<sim::scenario::ScenarioError>()
        .is_some()
        || error.downcast_ref::<sim::param::ParamError>().is_some()
        || error.downcast_ref::<InputError>().is_some()
    {
        ErrorKind::Input
    } else {
        ErrorKind::Runtime
    }
}

/// The scenario error `error` is, or wraps directly (a run's, a sweep's, a batch's).
fn scenario_error_in(error: &anyhow::Error) -> Option<&sim::scenario::ScenarioError> {
    use sim::{batch::BatchError, sweep::SweepError, SimError};
    if let Some(e) = error.downcast_ref::<sim::scenario::ScenarioError>() {
        return Some(e);
    }
    match (
        error.downcast_ref::<SimError>(),
        error.downcast_ref::<SweepError>(),
        error.downcast_ref::<BatchError>(),
    ) {
        (Some(SimError::Scenario(e)), _, _)
        | (_, Some(SweepError::Scenario(e)), _)
        | (_, Some(SweepError::Sim(SimError::Scenario(e))), _)
        | (_, _, Some(BatchError::Scenario(e)))
        | (_, _, Some(BatchError::Sim(SimError::Scenario(e)))) => Some(e),
        _ => None,
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error = e.into();
        let kind = kind_of(&error);
        // A library error about a request parameter names the parameter; say the flag.
        let param = error
            .downcast_ref::<sim::sweep::SweepError>()
            .and_then(sim::sweep::SweepError::param)
            .or_else(|| {
                error
                    .downcast_ref::<sim::batch::BatchError>()
                    .and_then(sim::batch::BatchError::param)
            })
            .or_else(|| error.downcast_ref::<sim::param::ParamError>());
        let scenario = scenario_error_in(&error);
        let error = match (param, scenario) {
            (Some(p), _) => anyhow::anyhow!(p.shown_as(flag(p.param))),
            // the library names an override `override KEY=V`; the CLI's flag is --set
            (None, Some(e)) if e.names_an_override() => anyhow::anyhow!(e.worded("--set")),
            (None, _) => error,
        };
        Failure { kind, error }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_has_its_exit_code() {
        assert_eq!(exit_code(ErrorKind::Input), 2);
        assert_eq!(exit_code(ErrorKind::Runtime), 1);
    }

    #[test]
    fn library_errors_map_by_their_kind() {
        let input = sim::SimError::TooManyInFlight {
            max: 4096,
            frame: 7,
            latency_s: 1e3,
        };
        assert_eq!(Failure::from(input).code(), 2);
        let breakdown = sim::SimError::NumericalBreakdown {
            t_s: 0.1,
            state: "pan position NaN".into(),
        };
        assert_eq!(Failure::from(breakdown).code(), 1);
        let numerical = sim::analysis::AnalysisError::Numerical(
            sim::analysis::Breakdown::EigenvaluesNotConverged,
        );
        assert_eq!(Failure::from(numerical).code(), 1);
        let refused = sim::analysis::AnalysisError::PadeOrder(0);
        assert_eq!(Failure::from(refused).code(), 2);
        let io = std::io::Error::other("disk full");
        assert_eq!(Failure::from(io).code(), 1);
        assert_eq!(Failure::from(InputError("bad".into())).code(), 2);
        // a wrapped run-time error inside a sweep stays the run's
        let sweep = sim::sweep::SweepError::Sim(sim::SimError::Observer("disk full".into()));
        assert_eq!(Failure::from(sweep).code(), 1);
    }

    #[test]
    fn an_override_is_named_by_the_flag_that_gave_it() {
        let e = sim::scenario::ScenarioError::BadOverride {
            text: "dt_s".into(),
            message: "expected KEY=VALUE".into(),
        };
        assert!(e.to_string().starts_with("override dt_s"), "{e}");
        let f = Failure::from(sim::SimError::from(e));
        assert_eq!(f.code(), 2);
        assert!(
            f.error.to_string().starts_with("--set dt_s: "),
            "{}",
            f.error
        );
    }

    #[test]
    fn a_parameter_error_names_its_flag() {
        let e = sim::param::ParamError::new(Param::Threads, "must be at least 1");
        let f = Failure::from(sim::batch::BatchError::from(e));
        assert_eq!(f.code(), 2);
        assert!(f.error.to_string().contains("--threads"), "{}", f.error);
    }
}
