//! One module per subcommand.

pub mod analyze;
pub mod batch;
pub mod bench;
pub mod merge;
pub mod render;
pub mod run;
pub mod sweep;

use std::path::PathBuf;

pub use crate::failure::InputError;

/// `--threads N`: a whole number in `1..=sim::workers::MAX_THREADS` (clap reports a bad one with
/// the flag, exit code 2, before anything runs).
pub fn threads_arg(text: &str) -> Result<usize, String> {
    let max = sim::workers::MAX_THREADS;
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be a whole number from 1 to {max} (the limit of worker threads)"
        )),
    }
}

/// `--out DIR`: a directory the command can create or replace, so not `.`, `..`, `/` or
/// another path that ends in one of them (clap reports it with the flag, exit code 2).
pub fn out_dir_arg(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    if path.file_name().is_none() {
        return Err(format!(
            "must name a directory to create or replace, not `{text}` (the current, parent \
             or root directory); give a new or result directory such as out/run"
        ));
    }
    Ok(path)
}

/// `--runs N`: a whole number in `1..=sim::batch::MAX_RUNS`.
pub fn runs_arg(text: &str) -> Result<u64, String> {
    let max = sim::batch::MAX_RUNS;
    match text.trim().parse::<u64>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be a whole number, at least 1 and at most {max} (the limit of runs per batch)"
        )),
    }
}

/// Scenario file plus `--set` overrides, shared by every command that reads a scenario.
#[derive(clap::Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Override a scenario key, typed by the schema: `--set axes.pan.kc=0.8`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    pub fn overrides(&self) -> Result<Vec<sim::scenario::Override>, sim::scenario::ScenarioError> {
        self.set.iter().map(|s| s.parse()).collect()
    }

    pub fn load(&self) -> Result<sim::scenario::Scenario, sim::scenario::ScenarioError> {
        sim::scenario::Scenario::load(&self.scenario, &self.overrides()?)
    }
}

/// The command line of this process, for the reports' "Reproduce" section.
pub fn invocation() -> sim::report::Invocation {
    sim::report::Invocation::from_argv(
        std::env::args_os().map(|a| a.to_string_lossy().into_owned()),
        std::env::current_dir().ok(),
    )
}

/// Ends a command's report: a closed pipe (`avsim run ... | head`) is not an error.
pub fn finish_output(result: std::io::Result<()>) -> Result<(), crate::failure::Failure> {
    match result {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// Prints a command's JSON on standard output. Unlike a text report, JSON that cannot be
/// written (stdout closed or a broken pipe) is a failure: a script would lose its result.
pub fn print_json(value: &impl serde::Serialize) -> Result<(), crate::failure::Failure> {
    use std::io::Write;
    let text = serde_json::to_string_pretty(value)? + "\n";
    if stdout_was_closed() {
        return Err(crate::failure::Failure::runtime(anyhow::anyhow!(
            "cannot write the JSON result: standard output is closed"
        )));
    }
    // Rust's stdout quietly drops writes to a closed descriptor; a duplicate of it does not.
    let stdout = std::io::stdout();
    let written = std::os::fd::AsFd::as_fd(&stdout)
        .try_clone_to_owned()
        .map(std::fs::File::from)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|()| f.flush()));
    written.map_err(|e| {
        crate::failure::Failure::runtime(anyhow::anyhow!(
            "cannot write the JSON result to standard output: {e}"
        ))
    })
}

/// Whether the process started with standard output closed. Rust's runtime then puts
/// `/dev/null` there, opened read-write (a shell's `>/dev/null` opens it write-only), so that
/// writes vanish instead of landing in the next file opened.
fn stdout_was_closed() -> bool {
    use std::os::fd::AsRawFd;
    use std::os::unix::fs::MetadataExt;
    let stdout = std::io::stdout();
    let fd = stdout.as_raw_fd();
    let Ok(file) = std::os::fd::AsFd::as_fd(&stdout).try_clone_to_owned() else {
        return true;
    };
    let (Ok(out), Ok(null)) = (
        std::fs::File::from(file).metadata(),
        std::fs::metadata("/dev/null"),
    ) else {
        return false;
    };
    // SAFETY: F_GETFL on a descriptor this process owns only reads its flags.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    out.rdev() == null.rdev() && flags >= 0 && flags & libc::O_ACCMODE == libc::O_RDWR
}

/// Prints a text report on standard output (a closed pipe, as with `| head`, is fine).
pub fn print_report(text: &str) -> Result<(), crate::failure::Failure> {
    use std::io::Write;
    finish_output(std::io::stdout().lock().write_all(text.as_bytes()))
}

/// The error of a run that stopped, with where its partial files went.
pub fn abandoned(kept: Option<PathBuf>, e: sim::SimError) -> crate::failure::Failure {
    let mut failure = crate::failure::Failure::from(e);
    if let Some(kept) = kept {
        failure.error = failure.error.context(format!(
            "the run stopped; earlier results in the output directory are untouched, the \
             partial files are in {}",
            kept.display()
        ));
    }
    failure
}

/// A progress bar on a terminal for runs long enough to need one (nothing otherwise).
pub struct Progress(Option<indicatif::ProgressBar>, u64);

impl Progress {
    /// Steps from which a run shows progress (about a second of work).
    const MIN_STEPS: u64 = 2_000_000;
    /// The same for a run whose steps are slow (rendered frames, an animation).
    const MIN_SLOW_STEPS: u64 = 20_000;

    /// A bar for a run of `steps` physics steps, `slow` when its frames are drawn (a rendered
    /// camera or an animation): such a run shows progress from far fewer steps.
    pub fn for_run(steps: u64, slow: bool) -> Self {
        use std::io::IsTerminal;
        let min = if slow {
            Self::MIN_SLOW_STEPS
        } else {
            Self::MIN_STEPS
        };
        let every = if slow { 1 << 10 } else { 1 << 16 };
        if steps < min || !std::io::stderr().is_terminal() {
            return Self(None, every);
        }
        let bar = indicatif::ProgressBar::new(steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% {human_pos}/{human_len} steps, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Self(Some(bar), every)
    }

    /// The run is at step `n`.
    pub fn at(&mut self, n: u64) {
        if let Some(bar) = &self.0 {
            if n.is_multiple_of(self.1) {
                bar.set_position(n);
            }
        }
    }

    pub fn done(&mut self) {
        if let Some(bar) = self.0.take() {
            bar.finish_and_clear();
        }
    }
}
