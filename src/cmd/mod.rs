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

/// The command line of this process, for the reports' "Reproduce" section.
pub fn invocation() -> sim::report::Invocation {
    sim::report::Invocation::from_argv(
        std::env::args_os().map(|a| a.to_string_lossy().into_owned()),
        std::env::current_dir().ok(),
    )
}

/// Ends a command's report: a closed pipe (`avsim run ... | head`) is not an error.
pub fn finish_output(result: std::io::Result<()>) -> Result<(), crate::Failure> {
    match result {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
