//! `batch.json`: what a batch directory holds, so a resumed or merged batch is the same one.

use super::error::{io, BatchError};
use super::shard::Shard;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the directory layout in `batch.json`.
pub const FORMAT: u32 = 1;

/// `batch.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    pub scenario_name: String,
    /// Hash of the scenario with its `--set` overrides (and its `[monte_carlo]` table).
    pub scenario_hash: String,
    pub scenario_path: PathBuf,
    pub set: Vec<String>,
    pub seed: u64,
    /// Runs of the whole batch (all shards).
    pub runs: u64,
    pub shard: Shard,
    /// This directory's runs: `first_run..end_run`.
    pub first_run: u64,
    pub end_run: u64,
    /// Directories a merged batch was made from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<PathBuf>,
    pub avsim_version: String,
}

impl Manifest {
    /// Reads `dir/batch.json` if it exists.
    pub fn read(dir: &Path) -> Result<Option<Self>, BatchError> {
        let path = dir.join("batch.json");
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(&path)(e)),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| BatchError::Corrupt {
                path,
                line: e.line(),
                message: format!("is not a batch manifest: {e}"),
            })
    }

    /// Writes `dir/batch.json` atomically (no `batch.json.tmp` is left when it fails).
    pub fn write(&self, dir: &Path) -> Result<(), BatchError> {
        // (through a Value, as before: the same bytes as earlier versions wrote)
        let v = serde_json::to_value(self).unwrap_or_default();
        Ok(crate::atomic::write_json(&dir.join("batch.json"), &v)?)
    }

    /// Why `self` (found in `dir`) is not the batch `want`, if it is not.
    pub(super) fn mismatch(&self, want: &Manifest) -> Option<String> {
        if self.format != want.format {
            return Some(format!(
                "batch.json has format {}, this avsim writes {}",
                self.format, want.format
            ));
        }
        if self.scenario_hash != want.scenario_hash {
            return Some(format!(
                "it holds a batch of another scenario ({} hash {}, here {} hash {})",
                self.scenario_name, self.scenario_hash, want.scenario_name, want.scenario_hash
            ));
        }
        if self.runs != want.runs {
            return Some(format!(
                "it holds a batch of {} runs, not {}",
                self.runs, want.runs
            ));
        }
        if self.shard != want.shard {
            return Some(format!("it holds shard {}, not {}", self.shard, want.shard));
        }
        None
    }
}
