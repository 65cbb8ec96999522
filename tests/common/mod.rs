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
