//! The one way avsim writes a file: the bytes go to `NAME.tmp` beside it, which is then renamed
//! onto `NAME`. A reader sees the old file or the new one, never half of one; when the write
//! fails (a full disk) the temporary file is removed again, so `NAME` is as it was and nothing
//! is left over.
//!
//! Every file a command writes whole goes through [`write`]: the analysis files, plots,
//! `report.html`, `sweep.*`, a batch's `summary.json`, `batch.json` and sorted journal, and the
//! `render --at` snapshot. A run's directory is staged as a whole on top of this
//! ([`crate::output::staged`]). This module is a leaf: each caller maps [`WriteError`] into its own
//! error type.

use std::ffi::OsString;
use std::io;
use std::path::{Path, PathBuf};

/// An I/O error with the path it concerns (the temporary file when writing it failed, the
/// target when the rename did, the directory when creating it did).
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

fn at(path: &Path) -> impl FnOnce(io::Error) -> WriteError + '_ {
    move |source| WriteError {
        path: path.to_path_buf(),
        source,
    }
}

/// The temporary name `path` is written under: `NAME.tmp` in the same directory (so that the
/// rename stays on one file system).
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map_or_else(|| OsString::from("file"), OsString::from);
    name.push(".tmp");
    path.with_file_name(name)
}

/// Replaces `path` by `bytes` whole (temporary file, then rename).
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), WriteError> {
    let tmp = temp_path(path);
    if let Err(e) = std::fs::write(&tmp, bytes.as_ref()) {
        let _ = std::fs::remove_file(&tmp);
        return Err(at(&tmp)(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        at(path)(e)
    })
}

/// The text of a JSON file as avsim writes them: pretty-printed, ending in a newline.
pub fn json_text(value: &serde_json::Value) -> String {
    serde_json::to_string_pretty(value).unwrap_or_default() + "\n"
}

/// [`write`] of [`json_text`].
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), WriteError> {
    write(path, json_text(value))
}

/// Creates `dir` and its parents (nothing when it exists), with the path in the error.
pub fn create_dir_all(dir: &Path) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(at(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("avsim-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_file_is_replaced_whole_and_no_temporary_file_stays() {
        let d = scratch("replace");
        let p = d.join("a.json");
        write(&p, "old").unwrap();
        write_json(&p, &serde_json::json!({"x": 1})).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "{\n  \"x\": 1\n}\n");
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names, vec![OsString::from("a.json")]);
        assert_eq!(temp_path(&p), d.join("a.json.tmp"));
    }

    #[test]
    fn a_failed_write_names_the_path_and_changes_nothing() {
        let d = scratch("fail");
        // the target is a directory that holds a file: the rename onto it fails
        let p = d.join("taken");
        std::fs::create_dir_all(p.join("inside")).unwrap();
        let e = write(&p, "new").unwrap_err();
        assert_eq!(e.path, p);
        assert!(p.join("inside").is_dir());
        assert!(!temp_path(&p).exists());
        // a missing directory: writing the temporary file fails
        let q = d.join("missing").join("b.txt");
        let e = write(&q, "x").unwrap_err();
        assert_eq!(e.path, temp_path(&q));
        assert!(e.to_string().starts_with(&q.display().to_string()));
    }
}
