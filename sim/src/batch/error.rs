//! What stops a batch, and whether the input caused it.

use crate::model::ErrorKind;
use crate::param::ParamError;
use crate::scenario::ScenarioError;
use crate::SimError;
use std::path::{Path, PathBuf};

/// Errors of a batch or a merge.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The worker threads would not start.
    #[error(transparent)]
    Pool(#[from] crate::workers::PoolError),
    #[error(transparent)]
    Param(#[from] crate::param::ParamError),
    /// The directory holds a batch that is not this one.
    #[error("{}: {message}; nothing was changed (use another output directory, or remove this one to start over)", dir.display())]
    Mismatch { dir: PathBuf, message: String },
    #[error("{}:{line}: {message}; nothing was changed (move the file away to start over)", path.display())]
    Corrupt {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("merge: {0}")]
    Merge(Box<MergeError>),
    /// Appending to `runs.jsonl` failed (disk full, I/O error): the batch stopped.
    #[error(
        "{}: {cause}: the batch stopped; the {kept} finished runs in it are kept, {} \
         that were running when the write failed are lost ({}); free space (or fix the \
         cause) and run the same batch again: it resumes, running only the runs not in the file",
        path.display(),
        runs_text(lost.len()),
        ranges_text(lost)
    )]
    RunsLost {
        path: PathBuf,
        cause: String,
        /// Runs in the file (complete lines).
        kept: u64,
        /// Runs that finished or were running but are not in the file, sorted.
        lost: Vec<u64>,
    },
    /// A write after the runs, or of a merge, failed; `advice` says what is kept and how to
    /// go on.
    #[error("{cause}; {advice}")]
    Unfinished { cause: String, advice: String },
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Why shards cannot be merged (each is the inputs' fault).
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("no input directories given")]
    NoInputs,
    #[error("cannot merge into {}: give the merged batch a directory of its own", out.display())]
    NoDirectoryName { out: PathBuf },
    #[error("the output {} is one of the inputs; merge into a new directory", out.display())]
    OutputIsInput { out: PathBuf },
    #[error("{} has no batch.json: not a batch directory", dir.display())]
    NotABatch { dir: PathBuf },
    #[error(
        "{} is a batch of scenario {} (hash {}), {} of {} (hash {}): shards of different \
         scenarios cannot be merged",
        dir.display(),
        scenario.0,
        scenario.1,
        first.display(),
        first_scenario.0,
        first_scenario.1
    )]
    DifferentScenarios {
        dir: PathBuf,
        /// Name and hash.
        scenario: (String, String),
        first: PathBuf,
        first_scenario: (String, String),
    },
    #[error("{} is a batch of {runs} runs, {} of {first_runs}", dir.display(), first.display())]
    DifferentRuns {
        dir: PathBuf,
        runs: u64,
        first: PathBuf,
        first_runs: u64,
    },
    /// Pairs of inputs that hold the same runs, each said in words.
    #[error("overlapping shards: {}", overlaps.join("; "))]
    Overlapping { overlaps: Vec<String> },
    #[error(
        "{} of {runs} runs are in none of the inputs: {} (run or finish the shards that hold \
         them, then merge again)",
        missing.len(),
        ranges_text(missing)
    )]
    MissingRuns { runs: u64, missing: Vec<u64> },
}

impl From<MergeError> for BatchError {
    fn from(e: MergeError) -> Self {
        BatchError::Merge(Box::new(e))
    }
}

impl BatchError {
    /// The request parameter the error is about, if it is one.
    pub fn param(&self) -> Option<&ParamError> {
        match self {
            BatchError::Param(p) => Some(p),
            _ => None,
        }
    }

    /// Whether the error is the user's input (exit code 2).
    pub fn is_input_error(&self) -> bool {
        self.kind() == ErrorKind::Input
    }

    /// The input's fault or the run's; a run's error says for itself.
    pub fn kind(&self) -> ErrorKind {
        match self {
            BatchError::Scenario(_)
            | BatchError::Param(_)
            | BatchError::Mismatch { .. }
            | BatchError::Corrupt { .. }
            | BatchError::Merge(_) => ErrorKind::Input,
            BatchError::Sim(e) => e.kind(),
            BatchError::Io { .. }
            | BatchError::Pool(_)
            | BatchError::RunsLost { .. }
            | BatchError::Unfinished { .. } => ErrorKind::Runtime,
        }
    }
}

fn runs_text(n: usize) -> String {
    if n == 1 {
        "1 run".into()
    } else {
        format!("{n} runs")
    }
}

impl From<crate::atomic::WriteError> for BatchError {
    fn from(e: crate::atomic::WriteError) -> Self {
        BatchError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

/// `0-4, 7, 9-11`: a sorted list of run indices, compressed for messages.
pub fn ranges_text(runs: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < runs.len() {
        let start = runs[i];
        let mut end = start;
        while i + 1 < runs.len() && runs[i + 1] == end + 1 {
            i += 1;
            end = runs[i];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    if parts.len() > 20 {
        let n = parts.len();
        parts.truncate(20);
        parts.push(format!("... ({} more ranges)", n - 20));
    }
    parts.join(", ")
}

pub(super) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BatchError + '_ {
    move |source| BatchError::Io {
        path: path.to_path_buf(),
        source,
    }
}
