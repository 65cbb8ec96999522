//! `runs.jsonl`: one JSON object per finished run, appended and flushed as each run ends, so a
//! killed batch loses at most the runs that were still running.
//!
//! A line is written with one `write` of the whole line including its `\n`, so after a kill
//! the file holds complete lines, except possibly a torn last one (a write cut short). On
//! resume that last fragment is cut off (the file is truncated to its last `\n`) and its run
//! is done again; any *complete* line that is not a run record means the file was edited or
//! belongs to something else, and the batch refuses to touch it. At the end of a batch the
//! file is rewritten in run order (to a temporary file, then renamed), so its content does
//! not depend on the order in which threads finished, on resumes or on sharding.
//!
//! The data survives a killed process (it is in the kernel once `write` returns); it is not
//! `fsync`ed per run, so a power loss may lose the last runs, which a resume redoes.

use super::error::BatchError;
use crate::evaluate::RunMetrics;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run index, 0-based.
    pub run: u64,
    /// The run's scenario `seed`.
    pub seed: u64,
    /// The drawn values by key.
    pub values: BTreeMap<String, serde_json::Value>,
    pub stable: bool,
    /// The verdict (`settled`, `tracking`, `growing_oscillation`, `limit_cycle`,
    /// `lost_target`, `diverged`), or `invalid` (the drawn values make no valid scenario) or
    /// `error` (the run failed, e.g. a numerical breakdown).
    pub verdict: String,
    /// `null` for `invalid` and `error` runs.
    pub metrics: Option<RunMetrics>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl RunRecord {
    /// The record as its line, without the `\n`.
    pub fn line(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// A record read back, with its line exactly as it is in the file.
#[derive(Debug, Clone)]
pub struct Entry {
    pub record: RunRecord,
    pub line: String,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BatchError + '_ {
    move |source| BatchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What [`read`] found.
#[derive(Debug)]
pub struct Contents {
    pub entries: Vec<Entry>,
    /// Byte length of the complete lines (where a torn tail starts).
    pub complete_len: u64,
    /// Bytes after the last `\n` (a torn last line), 0 if none.
    pub torn_bytes: u64,
}

/// Reads a journal, keeping complete lines. Every complete line must be a run record inside
/// `range` with no run twice.
pub fn read(path: &Path, range: Option<&Range<u64>>) -> Result<Contents, BatchError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(io(path)(e)),
    };
    let complete_len = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    let corrupt = |line: usize, message: String| BatchError::Corrupt {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut entries = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, raw) in bytes[..complete_len].split(|b| *b == b'\n').enumerate() {
        // (the split after the final '\n' yields one empty piece)
        if raw.is_empty() {
            continue;
        }
        let line = std::str::from_utf8(raw)
            .map_err(|_| corrupt(i + 1, "is not UTF-8".into()))?
            .to_string();
        let record: RunRecord = serde_json::from_str(&line)
            .map_err(|e| corrupt(i + 1, format!("is not a run record: {e}")))?;
        if let Some(r) = range {
            if !r.contains(&record.run) {
                return Err(corrupt(
                    i + 1,
                    format!(
                        "holds run {} outside this shard's runs {}..{}",
                        record.run, r.start, r.end
                    ),
                ));
            }
        }
        if !seen.insert(record.run) {
            return Err(corrupt(
                i + 1,
                format!("holds run {} a second time", record.run),
            ));
        }
        entries.push(Entry { record, line });
    }
    Ok(Contents {
        entries,
        complete_len: complete_len as u64,
        torn_bytes: (bytes.len() - complete_len) as u64,
    })
}

/// Cuts a torn last line off.
pub fn truncate_torn(path: &Path, contents: &Contents) -> Result<(), BatchError> {
    if contents.torn_bytes > 0 {
        let f = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io(path))?;
        f.set_len(contents.complete_len).map_err(io(path))?;
        f.sync_data().map_err(io(path))?;
    }
    Ok(())
}

/// An open journal that threads append to.
///
/// When an append fails (a full disk, an I/O error) the bytes of that line that did reach the
/// file are cut off again (best effort; a resume cuts a torn tail anyway) and the journal stops
/// taking lines: a later append might succeed after space was freed and would glue a line to
/// a torn one. [`Journal::failure`] then says what is kept and what is lost.
pub struct Journal {
    path: PathBuf,
    state: Mutex<State>,
}

struct State {
    file: File,
    /// Length of the complete lines.
    len: u64,
    /// Complete lines in the file.
    lines: u64,
    /// The first failed append: its error, as text.
    failed: Option<String>,
    /// Runs whose line did not reach the file (the failed one and every one after it).
    lost: Vec<u64>,
}

/// Why a journal stopped taking lines: what [`Journal::failure`] reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The error of the first failed append.
    pub cause: String,
    /// Complete lines (runs) in the file.
    pub kept: u64,
    /// Runs that were not written, sorted.
    pub lost: Vec<u64>,
}

impl Journal {
    /// Opens (creating) a journal for appending; `lines`: the complete lines it holds (as
    /// [`read`] found them, a torn tail already cut).
    pub fn open(path: &Path, lines: u64) -> Result<Self, BatchError> {
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io(path))?;
        let len = file.metadata().map_err(io(path))?.len();
        Ok(Self {
            path: path.to_path_buf(),
            state: Mutex::new(State {
                file,
                len,
                lines,
                failed: None,
                lost: Vec::new(),
            }),
        })
    }

    /// Appends one record as one write. After a failed append every later one fails too,
    /// writing nothing.
    pub fn append(&self, record: &RunRecord) -> Result<(), BatchError> {
        let mut line = record.line();
        line.push('\n');
        let mut st = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if st.failed.is_some() {
            st.lost.push(record.run);
            return Err(self.stopped(&st));
        }
        let written = st
            .file
            .write_all(line.as_bytes())
            .and_then(|()| st.file.flush());
        match written {
            Ok(()) => {
                st.len += line.len() as u64;
                st.lines += 1;
                Ok(())
            }
            Err(e) => {
                // cut what reached the file of this line (set_len needs no space)
                let _ = st.file.set_len(st.len);
                st.failed = Some(e.to_string());
                st.lost.push(record.run);
                Err(self.stopped(&st))
            }
        }
    }

    fn stopped(&self, st: &State) -> BatchError {
        BatchError::Io {
            path: self.path.clone(),
            source: std::io::Error::other(st.failed.clone().unwrap_or_default()),
        }
    }

    /// Why the journal stopped taking lines, if it did.
    pub fn failure(&self) -> Option<Failure> {
        let st = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let cause = st.failed.clone()?;
        let mut lost = st.lost.clone();
        lost.sort_unstable();
        Some(Failure {
            cause,
            kept: st.lines,
            lost,
        })
    }
}

/// Writes `entries` sorted by run as the whole journal (temporary file, then rename), unless
/// the file already holds exactly that. When the write fails the temporary file is removed and
/// `path` is as it was.
pub fn write_sorted(path: &Path, entries: &mut [Entry]) -> Result<(), BatchError> {
    entries.sort_by_key(|e| e.record.run);
    let mut text = String::with_capacity(entries.iter().map(|e| e.line.len() + 1).sum());
    for e in entries.iter() {
        text.push_str(&e.line);
        text.push('\n');
    }
    if std::fs::read(path).is_ok_and(|b| b == text.as_bytes()) {
        return Ok(());
    }
    Ok(crate::atomic::write(path, text)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(run: u64) -> RunRecord {
        RunRecord {
            run,
            seed: run * 3,
            values: BTreeMap::from([("axes.pan.km".to_string(), serde_json::json!(1.5))]),
            stable: true,
            verdict: "settled".into(),
            metrics: None,
            error: None,
        }
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("avsim-journal-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn torn_tail_is_found_and_cut() {
        let d = dir("torn");
        let p = d.join("runs.jsonl");
        let j = Journal::open(&p, 0).unwrap();
        j.append(&record(2)).unwrap();
        j.append(&record(0)).unwrap();
        drop(j);
        let whole = std::fs::read(&p).unwrap().len() as u64;
        let mut f = OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"{\"run\":1,\"se").unwrap();
        drop(f);
        let c = read(&p, Some(&(0..3))).unwrap();
        assert_eq!(c.entries.len(), 2);
        assert_eq!((c.complete_len, c.torn_bytes), (whole, 12));
        truncate_torn(&p, &c).unwrap();
        assert_eq!(std::fs::read(&p).unwrap().len() as u64, whole);
        let mut e = read(&p, None).unwrap().entries;
        write_sorted(&p, &mut e).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let runs: Vec<u64> = text
            .lines()
            .map(|l| serde_json::from_str::<RunRecord>(l).unwrap().run)
            .collect();
        assert_eq!(runs, vec![0, 2]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn foreign_duplicate_or_out_of_range_lines_are_refused() {
        let d = dir("bad");
        let p = d.join("runs.jsonl");
        let l = record(1).line();
        for (text, range, needle) in [
            (
                format!("{l}\nnot json\n"),
                None,
                "runs.jsonl:2: is not a run record",
            ),
            (
                format!("{l}\n{l}\n"),
                None,
                "runs.jsonl:2: holds run 1 a second time",
            ),
            (
                format!("{l}\n"),
                Some(2..4),
                "runs.jsonl:1: holds run 1 outside",
            ),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = read(&p, range.as_ref()).unwrap_err();
            assert!(e.to_string().contains(needle), "{e}");
            assert!(e.is_input_error());
        }
        assert!(read(&d.join("missing.jsonl"), None)
            .unwrap()
            .entries
            .is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }
}
