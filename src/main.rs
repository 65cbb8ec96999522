//! `avsim`: the command line over the `sim` and `vision` crates. Argument parsing, files and
//! exit codes live here; no simulation logic does.
//!
//! Exit codes: 0 success, 1 run-time failure (I/O, numerical breakdown), 2 bad input
//! (scenario, flags, overrides).

mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "avsim",
    version,
    about = "Active stereo vision simulator: a pan-tilt-zoom \
stereo head whose image processing is the dead-time of its feedback loop"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario in closed loop and write time series, summary and plots.
    Run(cmd::run::Args),
    /// Sweep scenario keys over a grid (e.g. latency), with the stability boundary, the
    /// analysis' delay margins and the latency budget.
    Sweep(cmd::sweep::Args),
    /// Run a Monte Carlo batch (resumable, shardable) and summarize it.
    Batch(cmd::batch::Args),
    /// Combine the shards of one batch into one batch directory.
    Merge(cmd::merge::Args),
    /// Benchmarks.
    Bench(cmd::bench::Args),
    /// Run a scenario to time T and write the rendered stereo pair there, truth marked.
    Render(cmd::render::Args),
    /// Frequency-domain analysis of one axis loop: exact-delay, Pade and sampled-data
    /// margins, step responses, zoom x kp table.
    Analyze(cmd::analyze::Args),
}

/// An error with the exit code it should end the process with.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub error: anyhow::Error,
}

impl Failure {
    /// A run-time failure (exit code 1).
    pub fn runtime(error: anyhow::Error) -> Self {
        Failure { code: 1, error }
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error = e.into();
        let input = error
            .downcast_ref::<sim::SimError>()
            .is_some_and(sim::SimError::is_input_error)
            || error
                .downcast_ref::<sim::scenario::ScenarioError>()
                .is_some()
            || error.downcast_ref::<cmd::InputError>().is_some()
            || error
                .downcast_ref::<sim::sweep::SweepError>()
                .is_some_and(sim::sweep::SweepError::is_input_error)
            || error
                .downcast_ref::<sim::batch::BatchError>()
                .is_some_and(sim::batch::BatchError::is_input_error);
        // A library error about a request parameter names the parameter; say the flag.
        let param = error
            .downcast_ref::<sim::sweep::SweepError>()
            .and_then(sim::sweep::SweepError::param)
            .or_else(|| {
                error
                    .downcast_ref::<sim::batch::BatchError>()
                    .and_then(sim::batch::BatchError::param)
            });
        let error = match param {
            Some(p) => anyhow::anyhow!(p.shown_as(cmd::flag(p.param))),
            None => error,
        };
        Failure {
            code: if input { 2 } else { 1 },
            error,
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Run(args) => cmd::run::main(args),
        Command::Sweep(args) => cmd::sweep::main(args),
        Command::Batch(args) => cmd::batch::main(args),
        Command::Merge(args) => cmd::merge::main(args),
        Command::Bench(args) => cmd::bench::main(args),
        Command::Render(args) => cmd::render::main(args),
        Command::Analyze(args) => cmd::analyze::main(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
