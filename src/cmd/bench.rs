//! `avsim bench batch SCENARIO [--runs N] [--threads 1,2]`: batch throughput at several
//! thread counts, and the speed-up over the first.
//!
//! Each measurement is a real batch (journal, summary; no histograms) in a fresh temporary
//! directory, removed afterwards. Thread counts are interleaved within each of `--repeat`
//! rounds and the fastest round of each count is kept, so that a passing burst of other load
//! on the machine does not decide the figure.

use super::finish_output;
use crate::failure::Failure;
use sim::batch::{self, BatchSpec};
use sim::scenario::ScenarioSource;
use std::io::Write;
use std::time::Instant;

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Monte Carlo batch throughput against the thread count.
    Batch(BatchArgs),
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

#[derive(clap::Args, Debug)]
pub struct BatchArgs {
    #[command(flatten)]
    pub scenario: super::ScenarioArgs,
    /// Runs per measurement (at most 1000000).
    #[arg(
        long,
        default_value_t = 100,
        value_parser = super::runs_arg,
        allow_negative_numbers = true
    )]
    pub runs: u64,
    /// Thread counts to measure, comma-separated (each at most 1024); the ratio is against
    /// the first.
    #[arg(long, value_delimiter = ',', default_value = "1,2", value_parser = super::threads_arg)]
    pub threads: Vec<usize>,
    /// Measurements per thread count; the fastest counts.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true)]
    pub repeat: u32,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn main(args: Args) -> Result<(), Failure> {
    match args.what {
        What::Batch(a) => batch_bench(a),
    }
}

fn batch_bench(args: BatchArgs) -> Result<(), Failure> {
    if args.threads.is_empty() || args.threads.contains(&0) || args.repeat == 0 {
        return Err(super::InputError(
            "--threads needs counts >= 1 and --repeat at least 1".into(),
        )
        .into());
    }
    let source = ScenarioSource::read(&args.scenario.scenario)?;
    let set = args.scenario.overrides()?;
    // Thread counts interleaved within each repeat, so that a burst of other load on the
    // machine hits every count alike; the fastest repeat of each count is kept.
    let mut best = vec![f64::INFINITY; args.threads.len()];
    for rep in 0..args.repeat {
        for (i, &threads) in args.threads.iter().enumerate() {
            let dir = std::env::temp_dir().join(format!(
                "avsim-bench-{}-{threads}-{rep}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            let spec = BatchSpec {
                source: source.clone(),
                set: set.clone(),
                runs: Some(args.runs),
                shard: Default::default(),
                threads: Some(threads),
                out: dir.clone(),
                plots: false,
            };
            let start = Instant::now();
            let r = batch::run(spec, &());
            let secs = start.elapsed().as_secs_f64();
            let _ = std::fs::remove_dir_all(&dir);
            r?;
            best[i] = best[i].min(secs);
        }
    }
    let rows: Vec<(usize, f64)> = args.threads.iter().copied().zip(best).collect();
    let base = rows[0];
    let figures: Vec<serde_json::Value> = rows
        .iter()
        .map(|(t, s)| {
            serde_json::json!({
                "threads": t,
                "runs": args.runs,
                "seconds": s,
                "runs_per_s": args.runs as f64 / s,
                "speedup": base.1 / s,
            })
        })
        .collect();
    let mut out = std::io::stdout().lock();
    if args.json {
        let v = serde_json::json!({ "scenario": args.scenario.scenario, "repeat": args.repeat,
            "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            "results": figures });
        return super::print_json(&v);
    }
    let mut lines = vec![format!(
        "batch of {} runs of {}, best of {}",
        args.runs,
        args.scenario.scenario.display(),
        args.repeat
    )];
    for (t, s) in &rows {
        lines.push(format!(
            "threads {t:>3}   {s:8.3} s   {:8.1} runs/s   speed-up {:.2}x",
            args.runs as f64 / s,
            base.1 / s
        ));
    }
    finish_output(writeln!(out, "{}", lines.join("\n")))
}
