//! Monte Carlo batches: N runs of one scenario with values drawn from its `[monte_carlo]`
//! table ([`monte_carlo`]), run in parallel, each finished run appended to `runs.jsonl`
//! ([`journal`]), resumable after a kill, sliceable into shards for a cluster ([`shard`]) and
//! merged back ([`merge`]); `summary.json` and histograms at the end ([`report`]).
//!
//! A batch directory holds:
//! * `batch.json`: the manifest (scenario name and hash, `--set` overrides, run count, shard
//!   and its run range). A batch started again in the same directory must match it, so a
//!   resume or a merge never mixes runs of different scenarios;
//! * `runs.jsonl`: one line per finished run (see [`journal::RunRecord`]), in run order once
//!   the batch is complete;
//! * `summary.json` and `histograms.png` once the batch is complete;
//! * `batch.lock`: an empty file a running batch holds an advisory lock on, so that a second
//!   batch cannot append to the same journal at the same time.
//!
//! Results depend only on the scenario (with `--set`), the run count and the run indices: a
//! run's draws and seed come from the scenario seed and its index ([`monte_carlo`]), runs
//! share no state, and files are written in run order. So `--threads 1`, `--threads 8`, four
//! shards merged, and a batch killed and resumed all give the same `runs.jsonl`, byte for byte.
//!
//! Nothing is written until the input is checked: a bad scenario, shard or directory leaves
//! the directory as it was.

pub mod error;
pub mod journal;
pub mod manifest;
pub mod merge;
pub mod monte_carlo;
pub mod report;
pub mod shard;
pub mod stats;

use crate::evaluate::evaluate;
use crate::param::{Param, ParamError};
use crate::scenario::{Override, Scenario, ScenarioError, ScenarioSource};
use crate::workers::check_threads;
use error::io;
pub use error::{BatchError, MergeError};
use journal::{Journal, RunRecord};
pub use manifest::{Manifest, FORMAT};
use monte_carlo::{run_seed, MonteCarlo};
use rayon::prelude::*;
use shard::Shard;
use std::path::{Path, PathBuf};
use toml_edit::Value;

pub use crate::scenario::monte_carlo::MAX_RUNS;

/// Most physics steps one batch process may take: its runs (this shard's) times the base
/// scenario's `duration_s / dt_s`. A batch of many long runs should fail at once, not run
/// for years; a larger study is shards on several machines.
pub const MAX_BATCH_STEPS: u64 = 1_000_000_000_000;

/// `runs` runs of `steps` physics steps each, at most [`MAX_BATCH_STEPS`] in all.
fn check_steps(runs: u64, steps: u64) -> Result<(), BatchError> {
    let total = u128::from(runs) * u128::from(steps);
    if total <= u128::from(MAX_BATCH_STEPS) {
        return Ok(());
    }
    Err(ParamError::new(
        Param::Runs,
        format!(
            "{runs} runs of {steps:e} physics steps each (the scenario's duration_s / dt_s) \
             would take {:e} steps, more than the limit of {:e} per batch process: fewer \
             runs, more shards, a shorter duration_s or a larger dt_s",
            total as f64, MAX_BATCH_STEPS as f64
        ),
    )
    .into())
}

/// What to run.
#[derive(Debug, Clone)]
pub struct BatchSpec {
    pub source: ScenarioSource,
    /// `--set` overrides, applied before the drawn values.
    pub set: Vec<Override>,
    /// Total runs (`None`: the scenario's `monte_carlo.runs`).
    pub runs: Option<u64>,
    pub shard: Shard,
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    pub out: PathBuf,
    /// Write `histograms.png`.
    pub plots: bool,
}

/// Receives progress; called from worker threads.
pub trait Progress: Sync {
    /// `total` runs in this shard, `done` of them already finished before this start.
    fn start(&self, _total: u64, _done: u64) {}
    fn advance(&self) {}
    fn finish(&self) {}
}

/// No progress reporting.
impl Progress for () {}

/// What a finished batch reports.
#[derive(Debug, Clone)]
pub struct BatchReport {
    pub manifest: Manifest,
    /// Runs found finished in `runs.jsonl` when the batch started.
    pub resumed: u64,
    /// Runs made by this call.
    pub ran: u64,
    /// A torn last line was cut off `runs.jsonl`.
    pub cut_torn_line: bool,
    pub summary: serde_json::Value,
    /// The histograms drawn (`histograms.png` with its SVG), for `report.html`.
    pub figures: Vec<crate::plot::Figure>,
}

/// A batch checked and ready to run: nothing has been written yet.
pub struct Plan {
    pub spec: BatchSpec,
    pub base: Scenario,
    pub mc: MonteCarlo,
    pub manifest: Manifest,
}

impl Plan {
    /// Checks the scenario, the run count and the output directory, writing nothing.
    pub fn new(spec: BatchSpec) -> Result<Self, BatchError> {
        let base = spec.source.build(&spec.set)?;
        // A source the build cannot make (e.g. a renderer not in this build) fails every run:
        // say so now.
        crate::make_source(&base)?;
        let mc = base.monte_carlo.clone().unwrap_or(MonteCarlo {
            runs: None,
            vary_seed: true,
            vary: Vec::new(),
        });
        let runs = spec.runs.or(mc.runs).ok_or_else(|| {
            ParamError::new(
                Param::Runs,
                format!(
                    "not given, and {} has no monte_carlo.runs",
                    spec.source.path().display()
                ),
            )
        })?;
        if runs == 0 {
            return Err(ParamError::new(Param::Runs, "must be at least 1").into());
        }
        if runs > MAX_RUNS {
            return Err(ParamError::new(
                Param::Runs,
                format!(
                    "{runs} is more than the limit of {MAX_RUNS} runs per batch (a larger \
                     study is several batches, e.g. with different seeds)"
                ),
            )
            .into());
        }
        check_threads(spec.threads)?;
        check_set_not_drawn(&spec, &mc)?;
        let range = spec.shard.range(runs);
        check_steps(range.end - range.start, base.steps())?;
        let manifest = Manifest {
            format: FORMAT,
            scenario_name: base.name.clone(),
            scenario_hash: base.hash.clone(),
            scenario_path: spec.source.path().to_path_buf(),
            set: spec.set.iter().map(|o| o.text.clone()).collect(),
            seed: base.seed,
            runs,
            shard: spec.shard,
            first_run: range.start,
            end_run: range.end,
            merged_from: Vec::new(),
            avsim_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        check_dir(&spec.out, &manifest)?;
        Ok(Self {
            spec,
            base,
            mc,
            manifest,
        })
    }

    /// The record of run `run`.
    pub fn run_one(&self, run: u64) -> RunRecord {
        let seed = if self.mc.vary_seed {
            run_seed(self.base.seed, run)
        } else {
            self.base.seed
        };
        let draws = self.mc.draw(self.base.seed, run);
        let mut overrides = self.spec.set.clone();
        overrides.extend(draws.iter().map(|(k, v)| Override::new(k, v.clone())));
        if self.mc.vary_seed {
            // run_seed is below 2^63, so it is a valid TOML integer
            overrides.push(Override::new("seed", Value::from(seed as i64)));
        }
        let values = draws
            .iter()
            .map(|(k, v)| (k.clone(), crate::sweep::vary::to_json(v)))
            .collect();
        let (stable, verdict, metrics, error) = match self.spec.source.build_with(&overrides, false)
        {
            // drawn values the scenario does not accept (e.g. a normal's tail below 0)
            Err(e) => (false, "invalid".to_string(), None, Some(e.to_string())),
            Ok(s) => match evaluate(&s) {
                Ok(p) => (
                    p.stable,
                    p.verdict_name().to_string(),
                    Some(p.metrics),
                    None,
                ),
                Err(e) => (false, "error".to_string(), None, Some(e.to_string())),
            },
        };
        RunRecord {
            run,
            seed,
            values,
            stable,
            verdict,
            metrics,
            error,
        }
    }
}

/// The steps of a dotted key (`monte_carlo.vary."axes.pan.km"` has three), unquoted.
fn key_steps(key: &str) -> Vec<String> {
    let mut steps = Vec::new();
    let (mut current, mut quoted) = (String::new(), false);
    for ch in key.chars() {
        match ch {
            '"' => quoted = !quoted,
            '.' if !quoted => steps.push(std::mem::take(&mut current).trim().to_string()),
            c => current.push(c),
        }
    }
    steps.push(current.trim().to_string());
    steps
}

/// Whether the inline value `v` (a table given whole) holds the key `path` below it.
fn holds(v: &Value, path: &[String]) -> bool {
    let Some((first, rest)) = path.split_first() else {
        return true;
    };
    let (name, index) = match first.split_once('[') {
        Some((n, i)) => (n, i.trim_end_matches(']').trim().parse::<usize>().ok()),
        None => (first.as_str(), None),
    };
    let Some(item) = v.as_inline_table().and_then(|t| t.get(name.trim())) else {
        return false;
    };
    match index {
        None => holds(item, rest),
        Some(i) => item
            .as_array()
            .and_then(|a| a.get(i))
            .is_some_and(|x| holds(x, rest)),
    }
}

/// Refuses an override that the Monte Carlo table replaces in every run (`--set outer.kp=0.4`
/// while `[monte_carlo.vary."outer.kp"]` draws it): it would be ignored, silently. Caught: the
/// same key, a key below a drawn one, and a table given whole that holds a drawn key.
fn check_set_not_drawn(spec: &BatchSpec, mc: &MonteCarlo) -> Result<(), BatchError> {
    for o in &spec.set {
        let set = key_steps(&o.key);
        for (key, _) in &mc.vary {
            let drawn = key_steps(key);
            let n = set.len().min(drawn.len());
            if set[..n] != drawn[..n] || (set.len() < drawn.len() && !holds(&o.value, &drawn[n..]))
            {
                continue;
            }
            let table_key = format!("monte_carlo.vary.\"{key}\"");
            let at = match spec.source.invalid(&[], &table_key, String::new()) {
                ScenarioError::Invalid { origin, .. } => origin.to_string(),
                other => other.to_string(),
            };
            let what = if set.len() > drawn.len() {
                "is inside a key".to_string()
            } else if set.len() < drawn.len() {
                format!("sets {key}, which is")
            } else {
                "is".to_string()
            };
            // (located at the override itself: its key is the error's key)
            return Err(spec
                .source
                .invalid(
                    std::slice::from_ref(o),
                    &o.key,
                    format!(
                    "{what} drawn in every run by {table_key} ({at}), so this value would be \
                     ignored; leave the override out, or fix the value for the whole batch \
                     with a one-value choice: {table_key} = {{ dist = \"choice\", values = [...] }}"
                    ),
                )
                .into());
        }
    }
    Ok(())
}

/// Refuses a directory that holds another batch or files that are not a batch's.
fn check_dir(dir: &Path, want: &Manifest) -> Result<(), BatchError> {
    match Manifest::read(dir)? {
        Some(found) => {
            if let Some(message) = found.mismatch(want) {
                return Err(BatchError::Mismatch {
                    dir: dir.to_path_buf(),
                    message,
                });
            }
        }
        None => {
            if dir.join("runs.jsonl").exists() {
                return Err(BatchError::Mismatch {
                    dir: dir.to_path_buf(),
                    message: "it has a runs.jsonl but no batch.json, so the runs cannot be \
                              checked against this scenario"
                        .into(),
                });
            }
        }
    }
    Ok(())
}

/// Takes `dir/batch.lock` for this process: two batches appending to one journal (a
/// scheduler's retry started while the first attempt still runs, a command typed twice) would
/// run the same runs twice. The lock is the operating system's advisory file lock, so it goes
/// with the process, also when the process is killed; the empty file stays.
fn lock(dir: &Path) -> Result<std::fs::File, BatchError> {
    let path = dir.join("batch.lock");
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(BatchError::Mismatch {
            dir: dir.to_path_buf(),
            message: "another avsim batch is running in it (batch.lock is held)".into(),
        }),
        Err(std::fs::TryLockError::Error(e)) => Err(io(&path)(e)),
    }
}

/// Runs (or resumes) a batch.
pub fn run(spec: BatchSpec, progress: &dyn Progress) -> Result<BatchReport, BatchError> {
    let plan = Plan::new(spec)?;
    run_plan(&plan, progress)
}

/// Runs a checked plan.
pub fn run_plan(plan: &Plan, progress: &dyn Progress) -> Result<BatchReport, BatchError> {
    let dir = &plan.spec.out;
    let m = &plan.manifest;
    let range = m.first_run..m.end_run;
    let journal_path = dir.join("runs.jsonl");
    // Read (and check) what is there before writing anything.
    journal::read(&journal_path, Some(&range))?;
    // the thread count was checked by `Plan::new`
    let pool = crate::workers::pool(plan.spec.threads)?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let _lock = lock(dir)?;
    // Under the lock: what another process may have added before it let go.
    check_dir(dir, m)?;
    let found = journal::read(&journal_path, Some(&range))?;
    if Manifest::read(dir)?.is_none() {
        m.write(dir)?;
    }
    journal::truncate_torn(&journal_path, &found)?;
    let done: std::collections::HashSet<u64> = found.entries.iter().map(|e| e.record.run).collect();
    let todo: Vec<u64> = range.clone().filter(|r| !done.contains(r)).collect();
    progress.start(range.end - range.start, done.len() as u64);
    let journal = Journal::open(&journal_path, found.entries.len() as u64)?;
    let ran = pool.install(|| {
        todo.par_iter().try_for_each(|run| {
            let record = plan.run_one(*run);
            journal.append(&record)?;
            progress.advance();
            Ok::<(), BatchError>(())
        })
    });
    progress.finish();
    if let Some(f) = journal.failure() {
        return Err(BatchError::RunsLost {
            path: journal_path,
            cause: f.cause,
            kept: f.kept,
            lost: f.lost,
        });
    }
    ran?;
    drop(journal);
    // Every run is in the journal now: what fails from here on costs no run.
    let finish = |e: BatchError| BatchError::Unfinished {
        cause: crate::error_chain(&e),
        advice: format!(
            "every run is kept in {}; free space (or fix the cause) and run the same batch \
             again: it runs nothing again and writes the sorted runs.jsonl and the summary",
            journal_path.display()
        ),
    };
    let mut entries = journal::read(&journal_path, Some(&range))?.entries;
    journal::write_sorted(&journal_path, &mut entries).map_err(finish)?;
    let summary = report::summary(m, &entries);
    let figures = report::write(dir, &summary, &entries, plan.spec.plots).map_err(finish)?;
    Ok(BatchReport {
        figures: figures.into_iter().collect(),
        manifest: m.clone(),
        resumed: done.len() as u64,
        ran: todo.len() as u64,
        cut_torn_line: found.torn_bytes > 0,
        summary,
    })
}
