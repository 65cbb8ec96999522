//! `avsim batch` and `avsim merge` under bad input and faults: counts beyond their documented
//! limits, Monte Carlo parameters that overflow, a `--set` the Monte Carlo table would
//! override, a full disk (simulated with a file-size limit, RLIMIT_FSIZE) while `runs.jsonl`,
//! the summary or a merge is written, and SIGKILL at pseudo-random points of a batch and of a
//! merge. Each fault must lose nothing already written, say what was lost and how to go on,
//! and the retry must give the same bytes as a batch that never failed.

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const SMALL: &str = "tests/fixtures/batch_small.toml";

fn refused(args: &[&str], must_contain: &[&str]) -> String {
    let o = avsim(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for m in must_contain {
        assert!(e.contains(m), "{args:?}: `{m}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

fn ok(args: &[&str]) -> Output {
    let o = avsim(args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file below a directory (recursively) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(snapshot(&p));
        } else {
            out.insert(p.clone(), std::fs::read(&p).unwrap());
        }
    }
    out
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// No temporary file or staging directory left anywhere below `dir`.
fn no_litter(dir: &Path) {
    for p in snapshot(dir).keys() {
        let name = p.to_string_lossy();
        assert!(
            !name.ends_with(".tmp") && !name.contains(".merge-tmp"),
            "left over: {name}"
        );
    }
}

#[test]
fn counts_beyond_their_limits_exit_2_before_anything_is_written() {
    let dir = out_dir("faults_limits");
    let out = dir.join("b");
    refused(
        &["batch", SMALL, "--runs", "1000000000000", "--out", s(&out)],
        &["--runs", "at most 1000000", "limit of runs per batch"],
    );
    refused(
        &[
            "batch",
            SMALL,
            "--runs",
            "20",
            "--threads",
            "100000",
            "--out",
            s(&out),
        ],
        &["--threads", "from 1 to 1024", "limit of worker threads"],
    );
    refused(
        &["batch", SMALL, "--threads", "0", "--out", s(&out)],
        &["--threads", "from 1 to 1024"],
    );
    // the same limits on the other commands that take them
    refused(
        &[
            "sweep",
            SMALL,
            "--vary",
            "outer.kp=1,2",
            "--threads",
            "5000",
            "--out",
            s(&out),
        ],
        &["--threads", "limit of worker threads"],
    );
    refused(
        &["bench", "batch", SMALL, "--threads", "1,2000"],
        &["--threads", "limit of worker threads"],
    );
    // a run count from the file is bounded where it is written
    let text = read(&repo(SMALL)).replacen("runs = 200", "runs = 1000000000000", 1);
    let file = dir.join("many.toml");
    std::fs::write(&file, &text).unwrap();
    let line = 1 + text
        .lines()
        .position(|l| l.starts_with("runs = 1000000000000"))
        .unwrap();
    refused(
        &["batch", s(&file), "--out", s(&out)],
        &[
            &format!("many.toml:{line}: `monte_carlo.runs`"),
            "<= 1000000 (the limit of runs per batch)",
        ],
    );
    assert!(!out.exists(), "a refused batch wrote {}", out.display());
}

/// The small scenario with its `[monte_carlo.vary]` tables replaced by `vary` (TOML text).
fn with_vary(dir: &Path, name: &str, vary: &str) -> (PathBuf, String) {
    let text = read(&repo(SMALL));
    let head = &text[..text.find("[monte_carlo.vary.").unwrap()];
    let text = format!("{head}{vary}");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, &text).unwrap();
    (p, text)
}

fn line_of(text: &str, starts: &str) -> usize {
    1 + text.lines().position(|l| l.starts_with(starts)).unwrap()
}

#[test]
fn monte_carlo_parameters_that_overflow_are_refused_with_their_key_and_line() {
    let dir = out_dir("faults_overflow");
    let out = dir.join("b");
    // (1.8e308 itself is no TOML float: the parser refuses it as out of range)
    for (name, vary, line_start, needle) in [
        (
            "weights",
            "[monte_carlo.vary.\"outer.kp\"]\ndist = \"choice\"\nvalues = [0.5, 1.0]\nweights = [1.7e308, 1.7e308]\n",
            "weights = [1.7e308",
            "`monte_carlo.vary.\"outer.kp\".weights`: must sum to a finite number, got inf",
        ),
        (
            "uniform",
            "[monte_carlo.vary.\"axes.pan.km\"]\ndist = \"uniform\"\nmin = -1e308\nmax = 1e308\n",
            "max = 1e308",
            "`monte_carlo.vary.\"axes.pan.km\".max`: max - min must be a finite number",
        ),
        (
            "normal",
            "[monte_carlo.vary.\"axes.pan.km\"]\ndist = \"normal\"\nmean = 1.0\nstd = 1e308\n",
            "std = 1e308",
            "`monte_carlo.vary.\"axes.pan.km\".std`: is too large",
        ),
        (
            "lognormal",
            "[monte_carlo.vary.\"axes.pan.km\"]\ndist = \"lognormal\"\nmedian = 1.0\nsigma = 80.0\n",
            "sigma = 80",
            "`monte_carlo.vary.\"axes.pan.km\".sigma`: is too large for median 1",
        ),
    ] {
        let (file, text) = with_vary(&dir, name, vary);
        let at = format!("{name}.toml:{}:", line_of(&text, line_start));
        refused(&["batch", s(&file), "--out", s(&out)], &[&at, needle]);
    }
    // a large but finite sum is fine, and the draws follow the weights (one value has all)
    let (file, _) = with_vary(
        &dir,
        "big",
        "[monte_carlo.vary.\"outer.kp\"]\ndist = \"choice\"\nvalues = [0.5, 1.0]\nweights = [0, 1.7e308]\n",
    );
    ok(&[
        "batch",
        s(&file),
        "--runs",
        "6",
        "--no-plots",
        "--out",
        s(&out),
    ]);
    let journal = read(&out.join("runs.jsonl"));
    assert_eq!(journal.matches("\"outer.kp\":1.0").count(), 6, "{journal}");
}

#[test]
fn a_set_that_the_monte_carlo_table_overrides_is_refused_naming_both() {
    let dir = out_dir("faults_set_drawn");
    let out = dir.join("b");
    let text = read(&repo(SMALL));
    let kp_line = line_of(&text, "[monte_carlo.vary.\"outer.kp\"]");
    let pan_line = line_of(&text, "[monte_carlo.vary.\"object.trajectory.pan_deg\"]");
    refused(
        &[
            "batch",
            SMALL,
            "--runs",
            "5",
            "--set",
            "outer.kp=0.4",
            "--out",
            s(&out),
        ],
        &[
            "--set outer.kp=0.4",
            "drawn in every run by monte_carlo.vary.\"outer.kp\"",
            &format!("batch_small.toml:{kp_line})"),
            "would be ignored",
        ],
    );
    // a table given whole that holds a drawn key
    refused(
        &[
            "batch",
            SMALL,
            "--runs",
            "5",
            "--set",
            "object.trajectory={kind=\"static\",pan_deg=3,distance_m=5}",
            "--out",
            s(&out),
        ],
        &[
            "sets object.trajectory.pan_deg",
            &format!("batch_small.toml:{pan_line})"),
        ],
    );
    // ... but not one that leaves the drawn key alone, nor a key beside a drawn one
    ok(&[
        "batch",
        SMALL,
        "--runs",
        "3",
        "--no-plots",
        "--set",
        "object.trajectory.distance_m=4",
        "--set",
        "outer.law=paper",
        "--out",
        s(&out),
    ]);
    // the way the message offers: the draw made a one-value choice
    let fixed = dir.join("fixed");
    ok(&[
        "batch",
        SMALL,
        "--runs",
        "3",
        "--no-plots",
        "--set",
        "monte_carlo.vary.\"outer.kp\"={dist=\"choice\",values=[0.4]}",
        "--out",
        s(&fixed),
    ]);
    assert_eq!(
        read(&fixed.join("runs.jsonl"))
            .matches("\"outer.kp\":0.4")
            .count(),
        3
    );
}

/// `avsim ARGS` with a file-size limit of `kib` KiB (RLIMIT_FSIZE, SIGXFSZ ignored), so that
/// a write past it fails as on a full disk (EFBIG instead of ENOSPC).
fn avsim_fsize_limited(kib: u32, args: &[&str]) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {kib} && exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_avsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("bash runs")
}

fn failed_with(o: &Output, must_contain: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    for m in must_contain {
        assert!(e.contains(m), "`{m}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn a_full_disk_while_runs_jsonl_or_the_summary_is_written_loses_nothing_and_resumes() {
    let reference = out_dir("faults_disk_reference");
    ok(&[
        "batch",
        SMALL,
        "--runs",
        "40",
        "--no-plots",
        "--out",
        s(&reference),
    ]);
    let want = read(&reference.join("runs.jsonl"));

    // runs.jsonl reaches 16 KiB after ~20 of its 40 runs
    let dir = out_dir("faults_disk_journal");
    let args = [
        "batch",
        SMALL,
        "--runs",
        "40",
        "--no-plots",
        "--out",
        s(&dir),
    ];
    let o = avsim_fsize_limited(16, &args);
    let e = failed_with(
        &o,
        &[
            "runs.jsonl",
            "File too large",
            "the batch stopped",
            "finished runs in it are kept",
            "that were running when the write failed are lost",
            "run the same batch again: it resumes",
        ],
    );
    let kept: usize = e
        .find(" finished runs in it are kept")
        .and_then(|i| e[..i].rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no kept count in: {e}"));
    let partial = read(&dir.join("runs.jsonl"));
    assert!(partial.ends_with('\n'), "a torn line was left");
    assert_eq!(partial.lines().count(), kept, "{e}");
    assert!((1..40).contains(&kept), "{kept}");
    // every kept line is a run of the reference, byte for byte
    for l in partial.lines() {
        assert!(want.lines().any(|w| w == l), "not a reference run: {l}");
    }
    no_litter(&dir);
    let o = ok(&args);
    assert!(
        stdout(&o).contains(&format!("{kept} found finished, {} run now", 40 - kept)),
        "{}",
        stdout(&o)
    );
    assert_eq!(read(&dir.join("runs.jsonl")), want);
    assert_eq!(
        read(&dir.join("summary.json")),
        read(&reference.join("summary.json"))
    );

    // summary.json (~9 KiB) does not fit under 6 KiB, runs.jsonl of 4 runs (~3 KiB) does
    let small_ref = out_dir("faults_disk_summary_reference");
    ok(&[
        "batch",
        SMALL,
        "--runs",
        "4",
        "--no-plots",
        "--out",
        s(&small_ref),
    ]);
    let dir = out_dir("faults_disk_summary");
    let args = [
        "batch",
        SMALL,
        "--runs",
        "4",
        "--no-plots",
        "--out",
        s(&dir),
    ];
    let o = avsim_fsize_limited(6, &args);
    failed_with(
        &o,
        &[
            "summary.json",
            "File too large",
            "every run is kept in",
            "it runs nothing again",
        ],
    );
    assert!(!dir.join("summary.json").exists());
    no_litter(&dir);
    assert_eq!(
        read(&dir.join("runs.jsonl")),
        read(&small_ref.join("runs.jsonl"))
    );
    let o = ok(&args);
    assert!(
        stdout(&o).contains("4 found finished, 0 run now"),
        "{}",
        stdout(&o)
    );
    assert_eq!(
        read(&dir.join("summary.json")),
        read(&small_ref.join("summary.json"))
    );
}

/// Three shards of a 40-run batch and the whole batch in one piece.
fn shards(name: &str) -> (Vec<PathBuf>, PathBuf) {
    let whole = out_dir(&format!("{name}_whole"));
    ok(&[
        "batch",
        SMALL,
        "--runs",
        "40",
        "--no-plots",
        "--out",
        s(&whole),
    ]);
    let dirs: Vec<PathBuf> = (0..3)
        .map(|i| {
            let d = out_dir(&format!("{name}_shard{i}"));
            ok(&[
                "batch",
                SMALL,
                "--runs",
                "40",
                "--shard",
                &format!("{i}/3"),
                "--no-plots",
                "--out",
                s(&d),
            ]);
            d
        })
        .collect();
    (dirs, whole)
}

fn merge_args<'a>(dirs: &'a [PathBuf], out: &'a Path) -> Vec<&'a str> {
    let mut a = vec!["merge"];
    a.extend(dirs.iter().map(|d| s(d)));
    a.extend(["--out", s(out), "--no-plots"]);
    a
}

#[test]
fn a_full_disk_during_a_merge_changes_nothing_and_the_retry_succeeds() {
    let (dirs, whole) = shards("faults_merge_disk");
    let inputs: Vec<_> = dirs.iter().map(|d| snapshot(d)).collect();
    let parent = out_dir("faults_merge_disk_out");
    let out = parent.join("all");
    let args = merge_args(&dirs, &out);
    // the merged runs.jsonl (~30 KiB) does not fit under 16 KiB
    let o = avsim_fsize_limited(16, &args);
    failed_with(
        &o,
        &[
            "runs.jsonl",
            "File too large",
            "nothing was changed",
            "merge again",
        ],
    );
    assert!(!out.exists(), "a failed merge created {}", out.display());
    no_litter(&parent);
    let after: Vec<_> = dirs.iter().map(|d| snapshot(d)).collect();
    assert_eq!(inputs, after, "the inputs were changed");
    ok(&args);
    assert_eq!(
        read(&out.join("runs.jsonl")),
        read(&whole.join("runs.jsonl"))
    );
    // Merged again into the complete output, failing: the output is as it was.
    let before = snapshot(&out);
    let o = avsim_fsize_limited(16, &args);
    failed_with(&o, &["nothing was changed"]);
    assert_eq!(before, snapshot(&out));
    no_litter(&parent);
    ok(&args);
    assert_eq!(before, snapshot(&out));
}

/// Starts `avsim args` and SIGKILLs it once `ready()` holds (polled; no delay is measured),
/// unless it ends first. Before the kill it is frozen (SIGSTOP), so `check` sees what the
/// kill leaves while the process is known to be alive: the result is whether it was still
/// running when killed, and `check`'s.
fn kill_when<T>(
    args: &[&str],
    ready: impl FnMut() -> bool,
    check: impl FnOnce(bool) -> T,
) -> (bool, T) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_avsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let running = wait_until(&mut child, ready) && freeze(&child);
    let seen = check(running);
    let _ = child.kill(); // SIGKILL
    child.wait().unwrap();
    (running, seen)
}

#[test]
fn sigkill_at_chosen_points_of_a_batch_then_a_rerun_gives_the_same_bytes() {
    let reference = out_dir("faults_kill_batch_reference");
    let extra = ["--runs", "60", "--threads", "2", "--no-plots"];
    let mut args = vec!["batch", SMALL, "--out", s(&reference)];
    args.extend(extra);
    ok(&args);
    let dir = out_dir("faults_kill_batch");
    let mut args = vec!["batch", SMALL, "--out", s(&dir)];
    args.extend(extra);
    let journal = dir.join("runs.jsonl");
    // Kill points by the journal's length, each kill on what the previous ones left: at
    // start-up (before any run), after 1, 7, 18, 30, 44 and 59 runs, and once the journal
    // is complete (during the final sort and summary, or after the batch ended).
    let mut interrupted = 0;
    let mut seen = Vec::new();
    for n in [0, 1, 7, 18, 30, 44, 59, 60] {
        let (running, lines) = kill_when(&args, || lines_in(&journal) >= n, |_| lines_in(&journal));
        seen.push((n, running, lines));
        // Stopped with fewer than all 60 runs journalled: the kill cut the batch short.
        interrupted += usize::from(running && lines < 60);
    }
    eprintln!("kills at (journal lines, running, lines at the kill): {seen:?}");
    // The kill at start-up freezes a process that has only just been exec'd.
    assert!(interrupted > 0, "no kill cut a batch short: {seen:?}");
    let o = ok(&args);
    assert_eq!(
        read(&dir.join("runs.jsonl")),
        read(&reference.join("runs.jsonl")),
        "after kills at (journal lines, running, lines at the kill) {seen:?}: {}",
        stdout(&o)
    );
    assert_eq!(
        read(&dir.join("summary.json")),
        read(&reference.join("summary.json"))
    );
    no_litter(&dir);
}

#[test]
fn sigkill_at_chosen_points_of_a_merge_leaves_no_half_output_and_a_rerun_succeeds() {
    let (dirs, whole) = shards("faults_kill_merge");
    let want = read(&whole.join("runs.jsonl"));
    let parent = out_dir("faults_kill_merge_out");
    let out = parent.join("all");
    let staging = parent.join(".all.merge-tmp");
    // with histograms.png: every file of a merge is one more point to kill it at
    let mut args = merge_args(&dirs, &out);
    args.pop();
    // Kill points by what the merge has written so far: at start-up, once the staging
    // directory exists, once each of its files exists, and once `out` exists.
    let points: Vec<Box<dyn Fn() -> bool>> = vec![
        Box::new(|| true),
        Box::new(|| staging.exists()),
        Box::new(|| staging.join("runs.jsonl").exists()),
        Box::new(|| staging.join("batch.json").exists()),
        Box::new(|| staging.join("summary.json").exists()),
        Box::new(|| staging.join("histograms.png").exists()),
        Box::new(|| out.exists()),
    ];
    // into a new directory: after each kill `out` is absent or the complete merge
    let mut interrupted = 0;
    for (i, ready) in points.iter().enumerate() {
        let (running, out_absent) = kill_when(&args, ready, |_| !out.exists());
        interrupted += usize::from(running && out_absent);
        if out.exists() {
            assert_eq!(read(&out.join("runs.jsonl")), want, "killed at point {i}");
            assert!(out.join("summary.json").is_file(), "killed at point {i}");
            std::fs::remove_dir_all(&out).unwrap();
        }
    }
    eprintln!(
        "{interrupted} of {} kills hit a running merge",
        points.len()
    );
    // The kill at start-up freezes a process that has only just been exec'd.
    assert!(interrupted > 0, "no kill hit a running merge");
    // merged again into the complete output: every kill leaves one the next merge accepts
    ok(&args);
    let complete = snapshot(&out);
    for (i, ready) in points.iter().enumerate() {
        kill_when(&args, ready, |_| ());
        assert_eq!(read(&out.join("runs.jsonl")), want, "killed at point {i}");
    }
    ok(&args);
    assert_eq!(complete, snapshot(&out));
    no_litter(&parent);
}
