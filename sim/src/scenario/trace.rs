//! Latency traces: the `latency_s` column of a CSV (e.g. an earlier run's `frames.csv`) or a
//! file of bare numbers, read with bounds so that no file can exhaust memory.

use std::path::{Path, PathBuf};

/// Why a latency trace cannot be used. Messages read after the key they belong to
/// (`latency.path`, `--latency`).
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("cannot read latency trace {}: {source}", path.display())]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Reading failed, or the file passed a size bound (the message says which).
    #[error("latency trace {} {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// A line is not CSV the reader can follow.
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        path: PathBuf,
        line: u64,
        message: String,
    },
    #[error("latency trace {} is empty", path.display())]
    Empty { path: PathBuf },
    #[error("{}: no `latency_s` column{}", path.display(), if *.header { " in the header" } else { "" })]
    NoColumn { path: PathBuf, header: bool },
    #[error("{}:{line}: `{cell}` is not a number", path.display())]
    NotANumber {
        path: PathBuf,
        line: u64,
        cell: String,
    },
    #[error(
        "{}:{line}: latency must be a finite number >= 0, got {}",
        path.display(),
        crate::fmt::short(*value)
    )]
    OutOfRange {
        path: PathBuf,
        line: u64,
        value: f64,
    },
    #[error("latency trace {} has more than {MAX_TRACE_VALUES} values, the limit", path.display())]
    TooMany { path: PathBuf },
    #[error("latency trace {} has no values", path.display())]
    NoValues { path: PathBuf },
}

/// Largest latency trace file, bytes (a `frames.csv` of a million frames is ~150 MB).
pub const MAX_TRACE_BYTES: u64 = 256 * 1024 * 1024;

/// Longest line of a latency trace, bytes (a `frames.csv` row is ~200).
pub const MAX_TRACE_LINE_BYTES: usize = 64 * 1024;

/// Most values a latency trace may hold (80 MB of numbers).
pub const MAX_TRACE_VALUES: usize = 10_000_000;

/// A reader that fails, instead of growing a buffer without end, when the file passes
/// [`MAX_TRACE_BYTES`] or a line passes [`MAX_TRACE_LINE_BYTES`] (`/dev/zero`, a binary file).
struct Bounded<R> {
    inner: R,
    total: u64,
    line: usize,
    lines: usize,
}

impl<R: std::io::Read> std::io::Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.total += n as u64;
        if self.total > MAX_TRACE_BYTES {
            return Err(std::io::Error::other(format!(
                "is larger than {MAX_TRACE_BYTES} bytes, the limit for a latency trace"
            )));
        }
        for b in &buf[..n] {
            if *b == b'\n' {
                self.line = 0;
                self.lines += 1;
            } else {
                self.line += 1;
                if self.line > MAX_TRACE_LINE_BYTES {
                    return Err(std::io::Error::other(format!(
                        "line {} is longer than {MAX_TRACE_LINE_BYTES} bytes, the limit for \
                         a latency trace (is it a CSV?)",
                        self.lines + 1
                    )));
                }
            }
        }
        Ok(n)
    }
}

/// Reads the `latency_s` column of a CSV (e.g. `frames.csv` of an earlier run); rows with an
/// empty `latency_s` (dropped frames) are skipped. A file of bare numbers, one per line, is
/// accepted too. The file is streamed with bounds: at most [`MAX_TRACE_BYTES`] bytes, lines of
/// at most [`MAX_TRACE_LINE_BYTES`] and [`MAX_TRACE_VALUES`] values. Errors are messages for the
/// scenario error that names `latency.path`.
pub fn read_trace(path: &Path) -> Result<Vec<f64>, TraceError> {
    let file = std::fs::File::open(path).map_err(|source| TraceError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    read_trace_from(file, path)
}

/// [`read_trace`] from any reader; `path` names it in messages.
pub fn read_trace_from(input: impl std::io::Read, path: &Path) -> Result<Vec<f64>, TraceError> {
    let path_buf = || path.to_path_buf();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(Bounded {
            inner: input,
            total: 0,
            line: 0,
            lines: 0,
        });
    let csv_error = |e: csv::Error| match e.kind() {
        csv::ErrorKind::Io(io) => TraceError::Read {
            path: path_buf(),
            message: io.to_string(),
        },
        _ => TraceError::Csv {
            path: path_buf(),
            line: e.position().map_or(0, |p| p.line()),
            message: e.to_string(),
        },
    };
    let mut records = reader.records();
    let first = loop {
        match records.next() {
            None => return Err(TraceError::Empty { path: path_buf() }),
            Some(r) => {
                let r = r.map_err(csv_error)?;
                if !r.iter().all(str::is_empty) {
                    break r;
                }
            }
        }
    };
    let (column, mut values) = match first.iter().position(|h| h == "latency_s") {
        Some(c) => (c, Vec::new()),
        None if first.len() == 1 => match first[0].parse::<f64>() {
            Ok(v) => (0, vec![check_latency(v, path, line_of(&first))?]),
            Err(_) => {
                return Err(TraceError::NoColumn {
                    path: path_buf(),
                    header: false,
                })
            }
        },
        None => {
            return Err(TraceError::NoColumn {
                path: path_buf(),
                header: true,
            })
        }
    };
    for r in records {
        let r = r.map_err(csv_error)?;
        let cell = r.get(column).unwrap_or("");
        if cell.is_empty() {
            continue;
        }
        let line = line_of(&r);
        let v: f64 = cell.parse().map_err(|_| TraceError::NotANumber {
            path: path_buf(),
            line,
            cell: cell.to_string(),
        })?;
        if values.len() == MAX_TRACE_VALUES {
            return Err(TraceError::TooMany { path: path_buf() });
        }
        values.push(check_latency(v, path, line)?);
    }
    if values.is_empty() {
        return Err(TraceError::NoValues { path: path_buf() });
    }
    Ok(values)
}

fn line_of(r: &csv::StringRecord) -> u64 {
    r.position().map_or(0, |p| p.line())
}

fn check_latency(value: f64, path: &Path, line: u64) -> Result<f64, TraceError> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(TraceError::OutOfRange {
            path: path.to_path_buf(),
            line,
            value,
        })
    }
}
