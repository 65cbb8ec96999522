//! Shards: `--shard I/N` runs the I-th of N disjoint, contiguous slices of the run indices.
//!
//! Indices are **0-based**: `0/4` .. `3/4`. Shard `I` of `N` over `R` runs holds the runs
//! `floor(I R / N) .. floor((I + 1) R / N)` (end excluded), so the slices cover `0..R` once
//! and differ in size by at most one run.
//!
//! `--shard auto/N` (or `auto` under Slurm) takes the index from the scheduler:
//! * Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` (0-based already), with `N` the Job's
//!   `completions`;
//! * Slurm job array: `SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN` (so `--array=0-3` and
//!   `--array=1-4` both give 0..3), with `N` defaulting to `SLURM_ARRAY_TASK_COUNT`.
//!
//! An array with a step (`--array=0-9:2`) or holes is not a 0..N range: give `--shard I/N`
//! explicitly there.

pub use super::error::ranges_text;
use super::error::BatchError;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// One slice of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based.
    pub index: u64,
    pub count: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Self { index: 0, count: 1 }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The run indices of this shard out of `runs`.
    pub fn range(&self, runs: u64) -> Range<u64> {
        let at = |i: u64| ((u128::from(i) * u128::from(runs)) / u128::from(self.count)) as u64;
        at(self.index)..at(self.index + 1)
    }

    /// Parses `I/N`, `auto/N` or `auto`; `env` looks up an environment variable (the CLI
    /// passes `std::env::var`, tests a map).
    pub fn parse(text: &str, env: impl Fn(&str) -> Option<String>) -> Result<Self, BatchError> {
        let bad = |message: String| -> BatchError {
            crate::param::ParamError::given(crate::param::Param::Shard, text, message).into()
        };
        let num = |what: &str, s: &str| -> Result<u64, BatchError> {
            s.trim()
                .parse::<u64>()
                .map_err(|_| bad(format!("{what} `{}` is not a whole number >= 0", s.trim())))
        };
        let (index_text, count_text) = match text.split_once('/') {
            Some((i, n)) => (i.trim(), Some(n.trim())),
            None => (text.trim(), None),
        };
        let count = match count_text {
            Some(n) => Some(num("the shard count", n)?),
            None => None,
        };
        let (index, count) = if index_text == "auto" {
            if let Some(i) = env("JOB_COMPLETION_INDEX") {
                let count = count.ok_or_else(|| {
                    bad("under Kubernetes give the count: auto/N, N = completions".into())
                })?;
                (num("JOB_COMPLETION_INDEX", &i)?, count)
            } else if let Some(i) = env("SLURM_ARRAY_TASK_ID") {
                let id = num("SLURM_ARRAY_TASK_ID", &i)?;
                let min = match env("SLURM_ARRAY_TASK_MIN") {
                    Some(m) => num("SLURM_ARRAY_TASK_MIN", &m)?,
                    None => 0,
                };
                let count = match (count, env("SLURM_ARRAY_TASK_COUNT")) {
                    (Some(n), _) => n,
                    (None, Some(n)) => num("SLURM_ARRAY_TASK_COUNT", &n)?,
                    (None, None) => {
                        return Err(bad(
                            "SLURM_ARRAY_TASK_COUNT is not set; give the count: auto/N".into(),
                        ))
                    }
                };
                let index = id.checked_sub(min).ok_or_else(|| {
                    bad(format!(
                        "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                    ))
                })?;
                (index, count)
            } else {
                return Err(bad(
                    "`auto` needs JOB_COMPLETION_INDEX (Kubernetes Indexed Job) or \
                     SLURM_ARRAY_TASK_ID (Slurm job array) in the environment"
                        .into(),
                ));
            }
        } else {
            let count = count.ok_or_else(|| bad("expected I/N, e.g. 0/4 (0-based)".into()))?;
            (num("the shard index", index_text)?, count)
        };
        if count == 0 {
            return Err(bad("the shard count must be at least 1".into()));
        }
        if index >= count {
            return Err(bad(format!(
                "shard index {index} is out of range for {count} shards: indices are 0-based, \
                 0..={}",
                count - 1
            )));
        }
        Ok(Self { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn parse(text: &str, env: &[(&str, &str)]) -> Result<Shard, BatchError> {
        let env: HashMap<String, String> = env
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Shard::parse(text, |k| env.get(k).cloned())
    }

    #[test]
    fn slices_cover_every_run_once() {
        for runs in [0u64, 1, 7, 200, 1001] {
            for count in [1u64, 3, 4, 7] {
                let mut seen = Vec::new();
                for index in 0..count {
                    let r = Shard { index, count }.range(runs);
                    assert!(r.end - r.start <= runs / count + 1);
                    seen.extend(r);
                }
                assert_eq!(seen, (0..runs).collect::<Vec<_>>());
            }
        }
        assert_eq!(Shard { index: 1, count: 4 }.range(200), 50..100);
    }

    #[test]
    fn explicit_and_scheduler_indices() {
        assert_eq!(parse("2/4", &[]).unwrap(), Shard { index: 2, count: 4 });
        assert_eq!(
            parse("auto/8", &[("JOB_COMPLETION_INDEX", "5")]).unwrap(),
            Shard { index: 5, count: 8 }
        );
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(parse("auto", &slurm).unwrap(), Shard { index: 3, count: 4 });
        assert_eq!(
            parse("auto/4", &[("SLURM_ARRAY_TASK_ID", "0")]).unwrap(),
            Shard { index: 0, count: 4 }
        );
    }

    #[test]
    fn bad_shards_say_why() {
        let e = parse("5/4", &[]).unwrap_err().to_string();
        assert!(e.contains("5/4") && e.contains("0-based"), "{e}");
        for (text, env, needle) in [
            ("4/4", vec![], "out of range"),
            ("0/0", vec![], "at least 1"),
            ("x/4", vec![], "not a whole number"),
            ("3", vec![], "I/N"),
            ("auto/4", vec![], "JOB_COMPLETION_INDEX"),
            ("auto", vec![("JOB_COMPLETION_INDEX", "1")], "completions"),
            (
                "auto",
                vec![("SLURM_ARRAY_TASK_ID", "1")],
                "SLURM_ARRAY_TASK_COUNT",
            ),
            (
                "auto/4",
                vec![("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "1")],
                "below",
            ),
        ] {
            let e = parse(text, &env).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
            assert!(parse(text, &env).unwrap_err().is_input_error());
        }
    }

    #[test]
    fn run_lists_compress() {
        assert_eq!(ranges_text(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
        assert_eq!(ranges_text(&[]), "");
    }
}
