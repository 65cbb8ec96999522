//! `avsim merge DIR... --out DIR`: the shards of one batch combined into one batch directory.
//!
//! Refused, with nothing written, when the inputs are not all batches of the same scenario
//! (hash) and run count, when a run index appears in two inputs (overlap), or when some run
//! of `0..runs` is in none (missing: a shard not run or not finished); the message lists the
//! indices. Inputs are only read (a torn last line in one is ignored, and its run counts as
//! missing). The output is an ordinary complete batch directory (shard `0/1`) whose
//! `runs.jsonl` is byte-identical to that of the same batch run in one piece.
//!
//! The output is written in full into a sibling directory (`.NAME.merge-tmp`) and renamed into
//! place, so a merge that fails (a full disk) or is killed leaves `out` as it was, and merging
//! again succeeds; see `install` for an `out` that already holds the batch.

use super::error::{BatchError, MergeError};
use super::journal::{self, Entry};
use super::manifest::Manifest;
use super::report;
use super::shard::{ranges_text, Shard};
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

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BatchError + '_ {
    move |source| BatchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The merge written in full into a sibling of `out`, not yet in place.
struct Staged {
    dir: PathBuf,
    summary: serde_json::Value,
    figures: Option<crate::plot::Figure>,
}

/// The sibling directory a merge into `out` is written in first: `.NAME.merge-tmp`, on the
/// same file system so that it can be renamed into place.
fn staging_dir(out: &Path) -> Result<PathBuf, BatchError> {
    // (`.` or `x/..` have no name of their own until resolved)
    let out = out.canonicalize().unwrap_or_else(|_| out.to_path_buf());
    let name = out.file_name().ok_or_else(|| {
        BatchError::from(MergeError::NoDirectoryName {
            out: out.to_path_buf(),
        })
    })?;
    let mut staging = std::ffi::OsString::from(".");
    staging.push(name);
    staging.push(".merge-tmp");
    Ok(out.with_file_name(staging))
}

/// Writes the whole merge into the staging directory. Any failure (a full disk) removes it
/// again and leaves `out` untouched.
fn stage(
    out: &Path,
    manifest: &Manifest,
    entries: &mut [Entry],
    plots: bool,
) -> Result<Staged, BatchError> {
    let dir = staging_dir(out)?;
    let unfinished = |e: BatchError| BatchError::Unfinished {
        cause: crate::error_chain(&e),
        advice: format!(
            "nothing was changed: the inputs are as they were and {} was not touched; free \
             space (or fix the cause) and merge again",
            out.display()
        ),
    };
    // Left over by a merge that was killed: it was never in place, so it holds nothing of value.
    if dir.symlink_metadata().is_ok() {
        std::fs::remove_dir_all(&dir)
            .map_err(io(&dir))
            .map_err(unfinished)?;
    }
    type Written = (serde_json::Value, Option<crate::plot::Figure>);
    let mut write = || -> Result<Written, BatchError> {
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        journal::write_sorted(&dir.join("runs.jsonl"), entries)?;
        manifest.write(&dir)?;
        let summary = report::summary(manifest, entries);
        let figures = report::write(&dir, &summary, entries, plots)?;
        Ok((summary, figures))
    };
    match write() {
        Ok((summary, figures)) => Ok(Staged {
            dir,
            summary,
            figures,
        }),
        Err(e) => {
            let _ = std::fs::remove_dir_all(&dir);
            Err(unfinished(e))
        }
    }
}

/// Moves a staged merge into `out`. A new (or empty) `out` is the staging directory renamed:
/// all or nothing. An `out` that already holds this batch (a merge made again) gets the files
/// one rename each, `batch.json` first, so that a merge killed part-way leaves a directory the
/// next merge accepts and replaces.
fn install(staged: &Staged, out: &Path) -> Result<(), BatchError> {
    let empty = match std::fs::read_dir(out) {
        Ok(mut d) => d.next().is_none(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(io(out)(e)),
    };
    if empty && std::fs::rename(&staged.dir, out).is_ok() {
        return Ok(());
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut names: Vec<std::ffi::OsString> = std::fs::read_dir(&staged.dir)
        .map_err(io(&staged.dir))?
        .map(|e| e.map(|e| e.file_name()))
        .collect::<Result<_, _>>()
        .map_err(io(&staged.dir))?;
    names.sort_by_key(|n| (n != "batch.json", n.clone()));
    for n in names {
        let to = out.join(&n);
        std::fs::rename(staged.dir.join(&n), &to).map_err(io(&to))?;
    }
    std::fs::remove_dir(&staged.dir).map_err(io(&staged.dir))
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
        return Err(MergeError::NoInputs.into());
    };
    let manifests = read_manifests(inputs, out)?;
    let reference = &manifests[0];
    check_same_batch(inputs, &manifests, first_dir)?;
    let runs = reference.runs;
    let mut entries = collect_entries(inputs, &manifests, runs)?;
    let manifest = Manifest {
        shard: Shard::default(),
        first_run: 0,
        end_run: runs,
        merged_from: inputs.to_vec(),
        ..reference.clone()
    };
    check_output(out, &manifest)?;
    let staging = stage(out, &manifest, &mut entries, plots)?;
    install(&staging, out)?;
    let (summary, figures) = (staging.summary, staging.figures);
    Ok(MergeReport {
        figures: figures.into_iter().collect(),
        manifest,
        inputs: inputs.len(),
        summary,
    })
}

/// Each input's `batch.json`; an input that is the output, or not a batch directory, is
/// refused.
fn read_manifests(inputs: &[PathBuf], out: &Path) -> Result<Vec<Manifest>, BatchError> {
    let mut manifests = Vec::with_capacity(inputs.len());
    for dir in inputs {
        if same_dir(dir, out) {
            return Err(MergeError::OutputIsInput {
                out: out.to_path_buf(),
            }
            .into());
        }
        let m = Manifest::read(dir)?.ok_or_else(|| {
            BatchError::from(MergeError::NotABatch {
                dir: dir.to_path_buf(),
            })
        })?;
        manifests.push(m);
    }
    Ok(manifests)
}

/// The inputs are shards of one batch: the same scenario and the same run count as the
/// first.
fn check_same_batch(
    inputs: &[PathBuf],
    manifests: &[Manifest],
    first_dir: &Path,
) -> Result<(), BatchError> {
    let reference = &manifests[0];
    for (dir, m) in inputs.iter().zip(manifests).skip(1) {
        if m.scenario_hash != reference.scenario_hash {
            return Err(MergeError::DifferentScenarios {
                dir: dir.to_path_buf(),
                scenario: (m.scenario_name.clone(), m.scenario_hash.clone()),
                first: first_dir.to_path_buf(),
                first_scenario: (
                    reference.scenario_name.clone(),
                    reference.scenario_hash.clone(),
                ),
            }
            .into());
        }
        if m.runs != reference.runs {
            return Err(MergeError::DifferentRuns {
                dir: dir.to_path_buf(),
                runs: m.runs,
                first: first_dir.to_path_buf(),
                first_runs: reference.runs,
            }
            .into());
        }
    }
    Ok(())
}

/// The journal entries of every run, each from the one input that holds it: shards that
/// overlap, or runs in none of them, are refused.
fn collect_entries(
    inputs: &[PathBuf],
    manifests: &[Manifest],
    runs: u64,
) -> Result<Vec<Entry>, BatchError> {
    // run -> input index
    let mut owner: BTreeMap<u64, usize> = BTreeMap::new();
    let mut overlaps: BTreeMap<(usize, usize), Vec<u64>> = BTreeMap::new();
    let mut entries: Vec<Entry> = Vec::new();
    for (i, (dir, m)) in inputs.iter().zip(manifests).enumerate() {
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
        return Err(MergeError::Overlapping { overlaps: lines }.into());
    }
    let missing: Vec<u64> = (0..runs).filter(|r| !owner.contains_key(r)).collect();
    if !missing.is_empty() {
        return Err(MergeError::MissingRuns { runs, missing }.into());
    }
    Ok(entries)
}

/// The output directory holds no other batch (it may hold this one, merged before).
fn check_output(out: &Path, manifest: &Manifest) -> Result<(), BatchError> {
    let runs = manifest.runs;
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
    Ok(())
}
