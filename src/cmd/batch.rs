//! `avsim batch SCENARIO --runs N [--threads K] [--shard I/N] --out DIR`

use super::finish_output;
use crate::failure::Failure;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sim::batch::shard::Shard;
use sim::batch::{self, BatchSpec, Progress};
use sim::scenario::ScenarioSource;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: super::ScenarioArgs,
    /// Runs of the whole batch (all shards), at most 1000000 [default: monte_carlo.runs of
    /// the scenario].
    #[arg(long, value_parser = super::runs_arg, allow_negative_numbers = true)]
    pub runs: Option<u64>,
    /// Worker threads, at most 1024 [default: one per core]. Results do not depend on it.
    #[arg(long, value_parser = super::threads_arg, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// Run the I-th of N slices of the run indices, 0-based (`0/4` .. `3/4`); `auto/N` or
    /// `auto` take I from JOB_COMPLETION_INDEX (Kubernetes) or SLURM_ARRAY_TASK_ID (Slurm).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Batch directory: created, or resumed if it holds this batch's unfinished runs.
    #[arg(long, value_parser = super::out_dir_arg, default_value = "out/batch")]
    pub out: PathBuf,
    /// Do not draw histograms.png.
    #[arg(long)]
    pub no_plots: bool,
    /// Print summary.json on stdout instead of a short report.
    #[arg(long)]
    pub json: bool,
}

/// A progress bar with ETA on a terminal; draws nothing when stderr is not a TTY.
pub struct Bar(ProgressBar);

impl Bar {
    pub fn new(what: &str) -> Self {
        let bar = ProgressBar::with_draw_target(
            Some(0),
            if std::io::stderr().is_terminal() {
                ProgressDrawTarget::stderr()
            } else {
                ProgressDrawTarget::hidden()
            },
        );
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} runs ({per_sec}, eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar.set_prefix(what.to_string());
        Self(bar)
    }
}

impl Progress for Bar {
    fn start(&self, total: u64, done: u64) {
        self.0.set_length(total);
        self.0.set_position(done);
        // the runs found finished say nothing about the rate
        self.0.reset_eta();
    }
    fn advance(&self) {
        self.0.inc(1);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// Parses `--shard` with the scheduler's environment.
pub fn shard(text: Option<&str>) -> Result<Shard, sim::batch::BatchError> {
    match text {
        None => Ok(Shard::default()),
        Some(t) => Shard::parse(t, |k| std::env::var(k).ok()),
    }
}

pub fn main(args: Args) -> Result<(), Failure> {
    let shard = shard(args.shard.as_deref())?;
    let source = ScenarioSource::read(&args.scenario.scenario)?;
    let set = args.scenario.overrides()?;
    let spec = BatchSpec {
        source: source.clone(),
        set: set.clone(),
        runs: args.runs,
        shard,
        threads: args.threads,
        out: args.out.clone(),
        plots: !args.no_plots,
    };
    let bar = Bar::new("batch");
    let r = batch::run(spec, &bar)?;
    sim::result_dirs::write_batch_report(&args.out, &source, &set, &r, &super::invocation())?;
    if args.json {
        return super::print_json(&r.summary);
    }
    let mut out = std::io::stdout().lock();
    let m = &r.manifest;
    let mut lines = vec![
        format!(
            "scenario        {} (hash {})",
            m.scenario_name, m.scenario_hash
        ),
        format!(
            "runs            {}..{} of {} (shard {}): {} found finished, {} run now{}",
            m.first_run,
            m.end_run,
            m.runs,
            m.shard,
            r.resumed,
            r.ran,
            if r.cut_torn_line {
                "; a torn last line was cut"
            } else {
                ""
            }
        ),
    ];
    lines.extend(super::merge::summary_lines(&r.summary));
    lines.push(format!("wrote           {}", args.out.display()));
    finish_output(writeln!(out, "{}", lines.join("\n")))
}
