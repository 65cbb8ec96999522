//! The worker threads of a sweep or a batch: the bound on their number and the one way their
//! pool is started.

use crate::param::{Param, ParamError};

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
