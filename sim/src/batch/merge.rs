//! `avsim merge DIR... --out DIR`: the shards of one batch combined into one batch directory.
//!
//! Refused, with nothing written, when the inputs are not all batches of the same scenario
//! (hash) and run count, when a run index appears in two inputs (overlap), or when some run
//! of `0..runs` is in none (missing: a shard not run or not finished); the message lists the
//! indices. Inputs are only read (a torn last line in one is ignored, and its run counts as
//! missing). The output is an ordinary complete batch directory (shard `0/1`) whose
//! `runs.jsonl` is byte-identical to that of the same batch run in one piece.

use super::journal::{self, Entry};
use super::shard::{ranges_text, Shard};
use super::{report, BatchError, Manifest};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a merge did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    pub manifest: Manifest,
    pub inputs: usize,
    pub summary: serde_json::Value,
    /// The histograms drawn, for `report.html`.
    pub figures: Vec<crate::plot::Figure>,
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Merges batch directories into `out`.
pub fn merge(inputs: &[PathBuf], out: &Path, plots: bool) -> Result<MergeReport, BatchError> {
    let Some(first_dir) = inputs.first() else {
        return Err(BatchError::Merge("no input directories given".into()));
    };
    let mut manifests = Vec::with_capacity(inputs.len());
    for dir in inputs {
        if same_dir(dir, out) {
            return Err(BatchError::Merge(format!(
                "--out {} is one of the inputs; merge into a new directory",
                out.display()
            )));
        }
        let m = Manifest::read(dir)?.ok_or_else(|| {
            BatchError::Merge(format!(
                "{} has no batch.json: not a batch directory",
                dir.display()
            ))
        })?;
        manifests.push(m);
    }
    let reference = &manifests[0];
    for (dir, m) in inputs.iter().zip(&manifests).skip(1) {
        if m.scenario_hash != reference.scenario_hash {
            return Err(BatchError::Merge(format!(
                "{} is a batch of scenario {} (hash {}), {} of {} (hash {}): shards of \
                 different scenarios cannot be merged",
                dir.display(),
                m.scenario_name,
                m.scenario_hash,
                first_dir.display(),
                reference.scenario_name,
                reference.scenario_hash
            )));
        }
        if m.runs != reference.runs {
            return Err(BatchError::Merge(format!(
                "{} is a batch of {} runs, {} of {}",
                dir.display(),
                m.runs,
                first_dir.display(),
                reference.runs
            )));
        }
    }
    let runs = reference.runs;
    // run -> input index
    let mut owner: BTreeMap<u64, usize> = BTreeMap::new();
    let mut overlaps: BTreeMap<(usize, usize), Vec<u64>> = BTreeMap::new();
    let mut entries: Vec<Entry> = Vec::new();
    for (i, (dir, m)) in inputs.iter().zip(&manifests).enumerate() {
        let range = m.first_run..m.end_run;
        let found = journal::read(&dir.join("runs.jsonl"), Some(&range))?;
        for e in found.entries {
            match owner.get(&e.record.run) {
                Some(j) => overlaps.entry((*j, i)).or_default().push(e.record.run),
                None => {
                    owner.insert(e.record.run, i);
                    entries.push(e);
                }
            }
        }
    }
    if !overlaps.is_empty() {
        let lines: Vec<String> = overlaps
            .iter()
            .map(|((a, b), r)| {
                let mut r = r.clone();
                r.sort_unstable();
                format!(
                    "{} and {} both hold runs {}",
                    inputs[*a].display(),
                    inputs[*b].display(),
                    ranges_text(&r)
                )
            })
            .collect();
        return Err(BatchError::Merge(format!(
            "overlapping shards: {}",
            lines.join("; ")
        )));
    }
    let missing: Vec<u64> = (0..runs).filter(|r| !owner.contains_key(r)).collect();
    if !missing.is_empty() {
        return Err(BatchError::Merge(format!(
            "{} of {runs} runs are in none of the inputs: {} (run or finish the shards that \
             hold them, then merge again)",
            missing.len(),
            ranges_text(&missing)
        )));
    }
    let manifest = Manifest {
        shard: Shard::default(),
        first_run: 0,
        end_run: runs,
        merged_from: inputs.to_vec(),
        ..reference.clone()
    };
    // The output directory must not hold another batch.
    if let Some(existing) = Manifest::read(out)? {
        if existing.scenario_hash != manifest.scenario_hash || existing.runs != runs {
            return Err(BatchError::Mismatch {
                dir: out.to_path_buf(),
                message: format!(
                    "it holds a batch of {} (hash {}, {} runs)",
                    existing.scenario_name, existing.scenario_hash, existing.runs
                ),
            });
        }
    } else if out.join("runs.jsonl").exists() {
        return Err(BatchError::Mismatch {
            dir: out.to_path_buf(),
            message: "it has a runs.jsonl but no batch.json".into(),
        });
    }
    std::fs::create_dir_all(out).map_err(|source| BatchError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    journal::write_sorted(&out.join("runs.jsonl"), &mut entries)?;
    manifest.write(out)?;
    let summary = report::summary(&manifest, &entries);
    let figures = report::write(out, &summary, &entries, plots)?;
    Ok(MergeReport {
        figures: figures.into_iter().collect(),
        manifest,
        inputs: inputs.len(),
        summary,
    })
}
