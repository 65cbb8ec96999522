//! Helpers shared by the CLI tests: run the built `avsim` binary and read what it wrote.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn avsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_avsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the avsim binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A fresh, empty directory under the target dir for one test's outputs.
pub fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create test output dir");
    dir
}

pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// Runs a scenario with overrides and returns the parsed summary.json.
pub fn run_json(scenario: &str, out: &Path, sets: &[String]) -> serde_json::Value {
    let mut args = vec!["run", scenario, "--out", out.to_str().unwrap(), "--json"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = avsim(&args);
    assert!(o.status.success(), "avsim {args:?} failed: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("--json prints JSON")
}

/// Lines (newlines) in a file so far; 0 while it does not exist.
pub fn lines_in(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|c| **c == b'\n').count())
        .unwrap_or(0)
}

/// Freezes a child with SIGSTOP and waits until the kernel shows it stopped (`T` in
/// `/proc/PID/stat`) or ended (`Z`, or gone). `true`: it is stopped, so what it wrote can be
/// read at rest and it still holds whatever it held (locks, half-written files). No wall
/// clock: the state is polled until it is one or the other.
pub fn freeze(child: &std::process::Child) -> bool {
    let pid = child.id();
    // SAFETY: a plain kill(2) on our own child's pid; it is not reaped before `wait`, so the
    // pid cannot have been reused.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGSTOP) };
    loop {
        let stat = match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            Ok(s) => s,
            Err(_) => return false,
        };
        // `pid (comm) STATE ...`: the state follows the last `)`.
        let state = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next());
        match state {
            Some('T') | Some('t') => return true,
            Some('Z') | Some('X') | None => return false,
            _ => std::thread::yield_now(),
        }
    }
}

/// Polls until `ready()` holds or the child ended by itself (no wall clock: a slow machine
/// only makes it wait longer). `true`: `ready()` held while the child was running.
pub fn wait_until(child: &mut std::process::Child, mut ready: impl FnMut() -> bool) -> bool {
    loop {
        if ready() {
            return true;
        }
        if child.try_wait().expect("try_wait").is_some() {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
}
