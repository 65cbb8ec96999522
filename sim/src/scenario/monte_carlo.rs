//! The `[monte_carlo]` table of a scenario, validated: the distributions `avsim batch` draws
//! each run's values from (the draws themselves: [`crate::batch::monte_carlo`]).
//!
//! ```toml
//! [monte_carlo]
//! runs = 200            # default for `avsim batch --runs`
//! vary_seed = true      # each run gets its own `seed` (default)
//!
//! [monte_carlo.vary."axes.pan.km"]
//! dist = "normal"       # mean, std
//! mean = 1.0
//! std = 0.1
//!
//! [monte_carlo.vary."latency.tau_s"]
//! dist = "lognormal"    # median, sigma (std of the log)
//! median = 0.1
//! sigma = 0.3
//!
//! [monte_carlo.vary."object.trajectory.radius_m"]
//! dist = "uniform"      # min, max
//! min = 0.5
//! max = 1.5
//!
//! [monte_carlo.vary."outer.law"]
//! dist = "choice"       # values, optional weights
//! values = ["paper", "look_at"]
//! weights = [3, 1]
//! ```
//!
//! Keys are the dotted paths of `--set`; a value is applied exactly as `--set key=value` would
//! be, after the command line's own `--set` overrides. `uniform`, `normal` and `lognormal`
//! draw floats; a key that takes an integer or a word needs `choice`.

use toml_edit::Value;

/// Most runs one batch may have (all its shards together). A merge, and the summary of a
/// batch in one piece, hold every run's record in memory (about 1.5 KB each, estimated from a
/// run's ~0.8 KB line), so the limit keeps that near 1.5 GB; a larger study is several
/// batches (e.g. with different `seed`s).
pub const MAX_RUNS: u64 = 1_000_000;

/// One validated distribution.
#[derive(Debug, Clone)]
pub enum Distribution {
    Uniform {
        min: f64,
        max: f64,
    },
    Normal {
        mean: f64,
        std: f64,
    },
    Lognormal {
        median: f64,
        sigma: f64,
    },
    /// `cumulative[i]` is the sum of the first `i + 1` weights.
    Choice {
        values: Vec<Value>,
        cumulative: Vec<f64>,
    },
}

/// The validated `[monte_carlo]` table.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// Default run count.
    pub runs: Option<u64>,
    pub vary_seed: bool,
    /// Distributions by key, in key order.
    pub vary: Vec<(String, Distribution)>,
}
