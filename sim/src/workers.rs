//! The worker threads of a sweep or a batch: the bound on their number and the one way their
//! pool is started; and the warmer that keeps a pool's other thread awake between the frames
//! of a run.

use crate::param::{Param, ParamError};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Most worker threads a batch or a sweep may be given (more than the cores only adds
/// threads that wait).
pub const MAX_THREADS: usize = 1024;

/// Refuses a thread count outside `1..=MAX_THREADS`.
pub fn check_threads(threads: Option<usize>) -> Result<(), ParamError> {
    match threads {
        Some(0) => Err(ParamError::new(Param::Threads, "must be at least 1")),
        Some(n) if n > MAX_THREADS => Err(ParamError::new(
            Param::Threads,
            format!("{n} is more than the limit of {MAX_THREADS} worker threads"),
        )),
        _ => Ok(()),
    }
}

/// The operating system refused the worker threads.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot start {} threads: {source}",
    threads.map_or("one per core".to_string(), |n| n.to_string())
)]
pub struct PoolError {
    /// The count asked for (`None`: one per core).
    pub threads: Option<usize>,
    #[source]
    pub source: rayon::ThreadPoolBuildError,
}

/// A pool of `threads` workers (`None`: rayon's default, one per core); the count is checked
/// with [`check_threads`] first.
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, PoolError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    b.build().map_err(|source| PoolError { threads, source })
}

/// Keeps another thread of the caller's rayon pool awake from the end of one frame to the start
/// of the next, so that the next frame's parallel work (the renderer's bands, the two eyes of a
/// stage) starts on a thread already running instead of waking a sleeping one: a wake costs the
/// waking thread several microseconds on a VM, and a 60 s rendered run woke ~1,300 times
/// (BENCHMARKS.md, issue 22). The thread spins for at most [`WARM_FOR`], then sleeps as before,
/// so a long gap costs at most that much of an otherwise idle core. Timing only: no result
/// changes.
#[derive(Debug, Default)]
pub struct PoolWarmer {
    /// Bumped by [`Self::cool`]: a spinning job stops when it no longer reads its own value.
    generation: Arc<AtomicU64>,
}

/// Longest a thread is kept spinning for the next frame. (In the 60 s `rendered_track` the
/// spin lasts 15 us at the median, 21 us at the 90th percentile: the loop's steps between two
/// frames.)
pub const WARM_FOR: Duration = Duration::from_micros(100);

impl PoolWarmer {
    /// Starts a job that spins on another thread of the caller's pool until [`Self::cool`] or
    /// [`WARM_FOR`]; nothing when the caller is not a pool thread or the pool has one thread.
    pub fn keep_warm(&self) {
        if rayon::current_thread_index().is_none() || rayon::current_num_threads() < 2 {
            return;
        }
        let generation = Arc::clone(&self.generation);
        let mine = generation.load(Relaxed);
        rayon::spawn(move || {
            let start = Instant::now();
            while generation.load(Relaxed) == mine && start.elapsed() < WARM_FOR {
                std::hint::spin_loop();
            }
        });
    }

    /// Lets the spinning job end (before the work it was kept for). A job not yet started
    /// ends as soon as it starts. (Only a caller that waits in a join of its own before
    /// cooling, e.g. at the end of a run, may run the job itself: for at most [`WARM_FOR`].)
    pub fn cool(&self) {
        self.generation.fetch_add(1, Relaxed);
    }
}

impl Drop for PoolWarmer {
    fn drop(&mut self) {
        self.cool();
    }
}
