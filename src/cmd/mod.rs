//! One module per subcommand.

pub mod analyze;
pub mod batch;
pub mod bench;
pub mod merge;
pub mod render;
pub mod run;
pub mod sweep;

use std::path::PathBuf;

/// A usage error found by the CLI itself (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// `--threads N`: a whole number in `1..=sim::batch::MAX_THREADS` (clap reports a bad one with
/// the flag, exit code 2, before anything runs).
pub fn threads_arg(text: &str) -> Result<usize, String> {
    let max = sim::batch::MAX_THREADS;
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be a whole number from 1 to {max} (the limit of worker threads)"
        )),
    }
}

/// `--runs N`: a whole number in `1..=sim::batch::MAX_RUNS`.
pub fn runs_arg(text: &str) -> Result<u64, String> {
    let max = sim::batch::MAX_RUNS;
    match text.trim().parse::<u64>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be a whole number, at least 1 and at most {max} (the limit of runs per batch)"
        )),
    }
}

/// Scenario file plus `--set` overrides, shared by every command that reads a scenario.
#[derive(clap::Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Override a scenario key, typed by the schema: `--set axes.pan.kc=0.8`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    pub fn overrides(&self) -> Result<Vec<sim::scenario::Override>, sim::scenario::ScenarioError> {
        self.set.iter().map(|s| s.parse()).collect()
    }

    pub fn load(&self) -> Result<sim::scenario::Scenario, sim::scenario::ScenarioError> {
        sim::scenario::Scenario::load(&self.scenario, &self.overrides()?)
    }
}

/// Ends a command's report: a closed pipe (`avsim run ... | head`) is not an error.
pub fn finish_output(result: std::io::Result<()>) -> Result<(), crate::Failure> {
    match result {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
