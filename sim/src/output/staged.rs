//! Output directories that change only when complete: files are written into a sibling
//! staging directory (`.NAME.partial-PID`) and moved into place by [`StagedDir::commit`].
//!
//! When the target does not exist or holds nothing but earlier outputs, the whole directory
//! is swapped (the old one is moved aside, the new one renamed in, the old one removed); a
//! target that also holds files of the user's is updated file by file (each rename atomic)
//! and the user's files stay. A run that fails leaves the target as it was and its partial
//! files in `NAME.incomplete` ([`StagedDir::abandon`]); a run that is killed leaves the hidden
//! staging directory, which the next run into the same target removes.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// A staging directory for one target.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    staging: PathBuf,
    /// File names an earlier run of the same kind may have left in the target (replaced or
    /// removed on commit).
    known: &'static [&'static str],
    done: bool,
}

/// An I/O error with the path it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct StagedError {
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

fn at(path: &Path) -> impl FnOnce(io::Error) -> StagedError + '_ {
    move |source| StagedError {
        path: path.to_path_buf(),
        source,
    }
}

impl StagedDir {
    /// Creates the staging directory beside `target` (creating `target`'s parents).
    pub fn create(target: &Path, known: &'static [&'static str]) -> Result<Self, StagedError> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| n != "..")
            .ok_or_else(|| StagedError {
                path: target.to_path_buf(),
                source: io::Error::new(
                    io::ErrorKind::InvalidInput,
                    "an output directory needs a name of its own (not `.`, `..` or `/`)",
                ),
            })?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(at(&parent))?;
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        // Leftovers of killed runs into the same target.
        if let Ok(entries) = fs::read_dir(&parent) {
            let prefix = format!(".{name}.partial-");
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = fs::remove_dir_all(e.path());
                }
            }
        }
        fs::create_dir(&staging).map_err(at(&staging))?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            known,
            done: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The directory the results go to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Moves the staged files into the target.
    pub fn commit(mut self) -> Result<(), StagedError> {
        self.done = true;
        let foreign = match fs::read_dir(&self.target) {
            Ok(entries) => entries
                .flatten()
                .any(|e| !self.known.iter().any(|k| e.file_name() == *k)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return fs::rename(&self.staging, &self.target).map_err(at(&self.target));
            }
            Err(e) => return Err(at(&self.target)(e)),
        };
        if foreign {
            return self.commit_file_by_file();
        }
        let old = self
            .staging
            .with_extension(format!("old-{}", std::process::id()));
        fs::rename(&self.target, &old).map_err(at(&self.target))?;
        if let Err(e) = fs::rename(&self.staging, &self.target) {
            let _ = fs::rename(&old, &self.target);
            return Err(at(&self.target)(e));
        }
        let _ = fs::remove_dir_all(&old);
        Ok(())
    }

    fn commit_file_by_file(&self) -> Result<(), StagedError> {
        let staged: Vec<_> = fs::read_dir(&self.staging)
            .map_err(at(&self.staging))?
            .flatten()
            .map(|e| e.file_name())
            .collect();
        for name in &staged {
            let to = self.target.join(name);
            fs::rename(self.staging.join(name), &to).map_err(at(&to))?;
        }
        for stale in self.known {
            if !staged.iter().any(|n| n == stale) {
                let _ = fs::remove_file(self.target.join(stale));
            }
        }
        fs::remove_dir(&self.staging).map_err(at(&self.staging))
    }

    /// Keeps what was written under `TARGET.incomplete` (replacing an older one) and returns
    /// that path; the target is left as it was.
    pub fn abandon(mut self) -> Option<PathBuf> {
        self.done = true;
        self.keep_incomplete()
    }

    fn keep_incomplete(&self) -> Option<PathBuf> {
        let mut name = self.target.file_name()?.to_os_string();
        name.push(".incomplete");
        let kept = self.target.with_file_name(name);
        let _ = fs::remove_dir_all(&kept);
        match fs::rename(&self.staging, &kept) {
            Ok(()) => Some(kept),
            Err(_) => {
                let _ = fs::remove_dir_all(&self.staging);
                None
            }
        }
    }
}

impl Drop for StagedDir {
    /// A writer dropped without a commit (an error on the way) keeps its partial files.
    fn drop(&mut self) {
        if !self.done {
            self.keep_incomplete();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("avsim-staged-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn commit_swaps_in_the_new_files_and_abandon_keeps_the_old_ones() {
        let root = scratch("swap");
        let target = root.join("out");
        let s = StagedDir::create(&target, &["a.txt", "b.txt"]).unwrap();
        fs::write(s.path().join("a.txt"), "1").unwrap();
        fs::write(s.path().join("b.txt"), "1").unwrap();
        s.commit().unwrap();
        let s = StagedDir::create(&target, &["a.txt", "b.txt"]).unwrap();
        fs::write(s.path().join("a.txt"), "2").unwrap();
        let kept = s.abandon().unwrap();
        assert_eq!(fs::read_to_string(target.join("a.txt")).unwrap(), "1");
        assert_eq!(fs::read_to_string(kept.join("a.txt")).unwrap(), "2");
        let s = StagedDir::create(&target, &["a.txt", "b.txt"]).unwrap();
        fs::write(s.path().join("a.txt"), "3").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(target.join("a.txt")).unwrap(), "3");
        assert!(!target.join("b.txt").exists(), "a stale output is removed");
        let leftovers: Vec<_> = fs::read_dir(&root)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    #[test]
    fn a_users_own_files_in_the_target_stay() {
        let root = scratch("foreign");
        let target = root.join("out");
        fs::create_dir_all(&target).unwrap();
        fs::write(target.join("notes.md"), "mine").unwrap();
        fs::write(target.join("a.txt"), "old").unwrap();
        let s = StagedDir::create(&target, &["a.txt"]).unwrap();
        fs::write(s.path().join("a.txt"), "new").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(target.join("notes.md")).unwrap(), "mine");
        assert_eq!(fs::read_to_string(target.join("a.txt")).unwrap(), "new");
        assert!(StagedDir::create(Path::new("."), &[]).is_err());
    }
}
