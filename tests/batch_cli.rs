//! `avsim batch` and `avsim merge`: results independent of threads and shards, resume after
//! SIGKILL (with a torn last line), bad input refused with exit code 2 and nothing lost.

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const SMALL: &str = "tests/fixtures/batch_small.toml";

fn batch(out: &Path, extra: &[&str]) {
    let mut args = vec!["batch", SMALL, "--out", out.to_str().unwrap(), "--no-plots"];
    args.extend_from_slice(extra);
    let o = avsim(&args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
}

fn journal(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.jsonl")).expect("runs.jsonl")
}

/// Every file of a directory with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

#[test]
fn two_hundred_runs_are_identical_with_one_or_two_threads_and_four_shards_merged() {
    let one = out_dir("batch_threads_1");
    let two = out_dir("batch_threads_2");
    batch(&one, &["--threads", "1"]);
    batch(&two, &["--threads", "2"]);
    let reference = journal(&one);
    assert_eq!(reference, journal(&two), "1 vs 2 threads");

    // The journal is complete, in run order, and each line has the documented fields.
    let lines: Vec<serde_json::Value> = reference
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON object per line"))
        .collect();
    assert_eq!(lines.len(), 200);
    for (i, r) in lines.iter().enumerate() {
        assert_eq!(r["run"], i as u64);
        for key in ["seed", "values", "metrics", "stable", "verdict"] {
            assert!(!r[key].is_null(), "run {i} lacks {key}");
        }
        assert_eq!(r["values"].as_object().unwrap().len(), 5);
        assert!(r["metrics"]["rms_error_deg"].as_f64().unwrap() > 0.0);
    }
    // The draws differ between runs (and so do the seeds).
    assert_ne!(lines[0]["values"], lines[1]["values"]);
    assert_ne!(lines[0]["seed"], lines[1]["seed"]);

    let mut shards = Vec::new();
    for i in 0..4 {
        let d = out_dir(&format!("batch_shard_{i}"));
        batch(&d, &["--shard", &format!("{i}/4"), "--threads", "1"]);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("batch.json")).unwrap()).unwrap();
        assert_eq!(m["first_run"], 50 * i);
        assert_eq!(journal(&d).lines().count(), 50);
        shards.push(d);
    }
    let merged = out_dir("batch_merged");
    let mut args = vec!["merge"];
    let names: Vec<String> = shards.iter().map(|d| d.display().to_string()).collect();
    // shards given out of order: the merge orders runs itself
    for n in names.iter().rev() {
        args.push(n);
    }
    args.extend(["--out", merged.to_str().unwrap(), "--no-plots"]);
    let o = avsim(&args);
    assert!(o.status.success(), "merge: {}", stderr(&o));
    assert_eq!(reference, journal(&merged), "4 shards merged");
    assert_eq!(
        std::fs::read_to_string(one.join("summary.json")).unwrap(),
        std::fs::read_to_string(merged.join("summary.json")).unwrap(),
        "summary of the merged shards"
    );
}

#[test]
fn a_batch_killed_half_way_resumes_to_the_same_result() {
    // Killed at a point the test picks: once 20 runs are in the journal, the batch is frozen
    // (SIGSTOP), checked and SIGKILLed. No delay is measured, so a slow or busy machine only
    // makes the test wait longer. Eight simulated seconds per run and one thread keep the
    // batch long enough to be caught part-way; should it finish before it was frozen (the
    // test starved of CPU), it is tried again in a fresh directory.
    let extra = ["--set", "duration_s=8", "--threads", "1"];
    let reference = out_dir("batch_kill_reference");
    batch(&reference, &extra);

    let mut args = vec!["batch", SMALL, "--out", "", "--no-plots"];
    args.extend_from_slice(&extra);
    let mut attempt = 0;
    let (dir, done) = loop {
        attempt += 1;
        assert!(
            attempt <= 3,
            "the batch finished before it could be stopped, 3 times"
        );
        let dir = out_dir("batch_kill");
        let mut child = Command::new(env!("CARGO_BIN_EXE_avsim"))
            .args(["batch", SMALL, "--out", dir.to_str().unwrap(), "--no-plots"])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let journal_path = dir.join("runs.jsonl");
        wait_until(&mut child, || lines_in(&journal_path) >= 20);
        let frozen = freeze(&child);
        let done = lines_in(&journal_path);
        if frozen && done < 200 {
            // A second batch in the same directory while the first still runs (frozen, it
            // holds its lock) is refused.
            let dir_s = dir.to_str().unwrap().to_string();
            let mut second: Vec<&str> = args.clone();
            second[3] = &dir_s;
            refused(&second, &["another avsim batch is running"]);
        }
        child.kill().unwrap(); // SIGKILL (a stopped process too)
        child.wait().unwrap();
        if frozen && done < 200 {
            break (dir, done);
        }
    };
    let journal_path = dir.join("runs.jsonl");
    let dir_s = dir.to_str().unwrap().to_string();
    args[3] = &dir_s;
    assert!(
        (20..200).contains(&done),
        "killed part-way, not after {done} runs"
    );
    // A write cut short by the kill leaves a torn last line; make sure there is one.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&journal_path)
        .unwrap();
    std::io::Write::write_all(&mut f, b"{\"run\":199,\"seed\":12").unwrap();
    drop(f);

    let o = avsim(&args);
    assert!(o.status.success(), "resume: {}", stderr(&o));
    let report = stdout(&o);
    assert!(
        report.contains(&format!("{done} found finished")) && report.contains("torn"),
        "{report}"
    );
    assert_eq!(journal(&reference), journal(&dir));
    assert_eq!(
        std::fs::read_to_string(reference.join("summary.json")).unwrap(),
        std::fs::read_to_string(dir.join("summary.json")).unwrap()
    );
    // Started again when complete, it runs nothing and changes nothing.
    let before = snapshot(&dir);
    let o = avsim(&args);
    assert!(o.status.success());
    assert!(stdout(&o).contains("200 found finished, 0 run now"));
    assert_eq!(before, snapshot(&dir));
}

/// A copy of the small batch scenario with one text replaced.
fn variant(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo(SMALL)).unwrap();
    assert!(text.contains(from), "{from}");
    let dir = out_dir(&format!("batch_variant_{name}"));
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

fn refused(args: &[&str], must_contain: &[&str]) {
    let o = avsim(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    let e = stderr(&o);
    for m in must_contain {
        assert!(e.contains(m), "{args:?}: `{m}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn bad_input_gets_exit_code_2_and_leaves_the_directory_as_it_was() {
    let dir = out_dir("batch_bad_input");
    batch(&dir, &["--runs", "20"]);
    let before = snapshot(&dir);
    let out = dir.to_str().unwrap();

    let typo = variant(
        "typo",
        "[monte_carlo.vary.\"axes.pan.km\"]",
        "[monte_carlo.vary.\"axes.pan.kmm\"]",
    );
    refused(
        &[
            "batch",
            typo.to_str().unwrap(),
            "--runs",
            "20",
            "--out",
            out,
        ],
        &[
            "typo.toml:",
            "monte_carlo.vary.\"axes.pan.kmm\"",
            "unknown field `kmm`",
        ],
    );
    let bad_std = variant("bad_std", "std = 0.1", "std = -0.1");
    refused(
        &[
            "batch",
            bad_std.to_str().unwrap(),
            "--runs",
            "20",
            "--out",
            out,
        ],
        &[
            "monte_carlo.vary.\"axes.pan.km\".std",
            "must be a finite number >= 0",
        ],
    );
    let bad_dist = variant("bad_dist", "dist = \"normal\"", "dist = \"gauss\"");
    refused(
        &["batch", bad_dist.to_str().unwrap(), "--out", out],
        &["unknown variant `gauss`", "uniform", "choice"],
    );
    let bad_weights = variant("bad_weights", "weights = [1, 2, 1]", "weights = [1, 2]");
    refused(
        &["batch", bad_weights.to_str().unwrap(), "--out", out],
        &["weights", "2 weights for 3 values"],
    );
    let bad_value = variant("bad_value", "max = 0.3", "max = -0.3");
    refused(
        &["batch", bad_value.to_str().unwrap(), "--out", out],
        &["monte_carlo.vary.\"latency.tau_s\".max", "must be >= min"],
    );
    let reach = variant(
        "reach",
        "[monte_carlo.vary.\"latency.tau_s\"]\ndist = \"uniform\"\nmin = 0.05",
        "[monte_carlo.vary.\"latency.tau_s\"]\ndist = \"uniform\"\nmin = -0.05",
    );
    refused(
        &["batch", reach.to_str().unwrap(), "--out", out],
        &[
            "cannot be drawn",
            "latency.tau_s = -0.05",
            "must be a finite number > 0",
        ],
    );
    refused(
        &[
            "batch", SMALL, "--runs", "20", "--shard", "5/4", "--out", out,
        ],
        &["--shard 5/4", "out of range", "0-based"],
    );
    // Same directory, another batch: a different scenario (by --set) or run count.
    refused(
        &[
            "batch",
            SMALL,
            "--runs",
            "20",
            "--set",
            "axes.tilt.kc=0.6",
            "--out",
            out,
        ],
        &["another scenario", "nothing was changed"],
    );
    refused(
        &["batch", SMALL, "--runs", "30", "--out", out],
        &["batch of 20 runs, not 30"],
    );
    refused(
        &["batch", SMALL, "--out", out, "--runs", "0"],
        &["at least 1"],
    );

    // Merging shards of two different scenarios.
    let a = out_dir("batch_bad_merge_a");
    let b = out_dir("batch_bad_merge_b");
    batch(&a, &["--runs", "20", "--shard", "0/2"]);
    batch(&b, &["--runs", "20", "--shard", "1/2", "--set", "seed=6"]);
    refused(
        &[
            "merge",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            out,
        ],
        &["different scenarios", "hash"],
    );
    // Overlapping and missing shards are reported with their runs.
    refused(
        &[
            "merge",
            a.to_str().unwrap(),
            a.to_str().unwrap(),
            "--out",
            out,
        ],
        &["overlapping", "0-9"],
    );
    refused(
        &["merge", a.to_str().unwrap(), "--out", out],
        &["10 of 20 runs are in none", "10-19"],
    );
    assert_eq!(before, snapshot(&dir), "the batch directory was changed");
}

#[test]
fn the_shipped_monte_carlo_scenario_runs_as_a_batch() {
    let dir = out_dir("batch_shipped_motors");
    let o = avsim(&[
        "batch",
        "scenarios/monte_carlo_motors.toml",
        "--runs",
        "4",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["runs"]["valid"], 4);
    assert_eq!(s["intervals"]["mean"], "student_t");
    assert_eq!(s["intervals"]["fraction"], "wilson");
    let ci = &s["fractions"]["stable"]["ci95"];
    assert!(ci[0].as_f64().unwrap() <= ci[1].as_f64().unwrap());
    let kt = &s["values"]["axes.pan.dc_motor.kt_nm_a"];
    assert_eq!(kt["n"], 4);
    assert!(dir.join("histograms.png").is_file());
    image::open(dir.join("histograms.png")).expect("histograms.png decodes");
}

#[test]
fn the_batch_benchmark_reports_the_ratio() {
    let o = avsim(&[
        "bench", "batch", SMALL, "--runs", "6", "--repeat", "1", "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = v["results"].as_array().unwrap();
    assert_eq!(r.len(), 2);
    assert_eq!(
        (r[0]["threads"].as_u64(), r[1]["threads"].as_u64()),
        (Some(1), Some(2))
    );
    assert_eq!(r[0]["speedup"], 1.0);
    assert!(r[1]["speedup"].as_f64().unwrap() > 0.0);
}

/// One task of deploy/slurm/batch.sbatch as Slurm would start it.
fn slurm_task(out: &Path, task: u32, array_min: u32, array_count: u32) -> std::process::Output {
    Command::new("bash")
        .arg(repo("deploy/slurm/batch.sbatch"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .env("SLURM_ARRAY_TASK_MIN", array_min.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", array_count.to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("SCENARIO", SMALL)
        .env("RUNS", "24")
        .env("SHARDS", "4")
        .env("OUT", out)
        .env("AVSIM", env!("CARGO_BIN_EXE_avsim"))
        .output()
        .unwrap()
}

fn slurm_merge(out: &Path) -> std::process::Output {
    Command::new("bash")
        .arg(repo("deploy/slurm/merge.sbatch"))
        .env("OUT", out)
        .env("SHARDS", "4")
        .env("AVSIM", env!("CARGO_BIN_EXE_avsim"))
        .output()
        .unwrap()
}

#[test]
fn the_slurm_scripts_run_a_sharded_batch_that_merges_to_the_whole() {
    // The job array as Slurm would start it: task ID = shard index; tasks 0, 1 and 3 first.
    let out = out_dir("batch_slurm");
    for task in [0, 1, 3] {
        let o = slurm_task(&out, task, 0, 4);
        assert!(o.status.success(), "task {task}: {}", stderr(&o));
        assert!(
            stdout(&o).contains(&format!("shard {task}/4")),
            "{}",
            stdout(&o)
        );
    }
    // The merge (afterany: it runs after a failed task too) names the missing shard and the
    // command that resubmits it, and writes nothing.
    let o = slurm_merge(&out);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("1 of 4 shards are not complete: 2") && e.contains("submit.sh --array=2"),
        "{e}"
    );
    assert!(!out.join("all").exists());
    // Task 2 resubmitted alone (`--array=2`: MIN = 2, COUNT = 1) still runs shard 2/4.
    let o = slurm_task(&out, 2, 2, 1);
    assert!(o.status.success(), "task 2: {}", stderr(&o));
    assert!(
        stdout(&o).contains("12..18 of 24 (shard 2/4)"),
        "{}",
        stdout(&o)
    );
    let o = slurm_merge(&out);
    assert!(o.status.success(), "merge: {}", stderr(&o));
    let whole = out_dir("batch_slurm_whole");
    batch(&whole, &["--runs", "24"]);
    assert_eq!(journal(&whole), journal(&out.join("all")));
}

/// deploy/slurm/submit.sh --dry-run: the sbatch commands it would run, on stderr.
fn submit_dry(args: &[&str], shards: &str) -> std::process::Output {
    Command::new("bash")
        .arg(repo("deploy/slurm/submit.sh"))
        .arg("--dry-run")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("SCENARIO", SMALL)
        .env("RUNS", "24")
        .env("SHARDS", shards)
        .env("OUT", out_dir("batch_submit_dry"))
        .env_remove("CPUS")
        .output()
        .unwrap()
}

#[test]
fn submit_sh_passes_sbatch_options_the_shard_count_and_checks_the_array() {
    let o = submit_dry(&["--partition=long", "-c", "3", "--array=1,3"], "4");
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let lines: Vec<&str> = e.lines().filter(|l| l.starts_with("sbatch")).collect();
    assert_eq!(lines.len(), 2, "{e}");
    let (array, merge) = (lines[0], lines[1]);
    for needle in [
        "--array=1\\,3",
        "--cpus-per-task=3",
        "SHARDS=4",
        "RUNS=24",
        "--partition=long",
        "batch.sbatch",
    ] {
        assert!(array.contains(needle), "`{needle}` not in {array}");
    }
    for needle in [
        "--dependency=afterany:DRYRUN",
        "SHARDS=4",
        "--partition=long",
        "merge.sbatch",
    ] {
        assert!(merge.contains(needle), "`{needle}` not in {merge}");
    }
    assert!(!merge.contains("cpus-per-task"), "{merge}");
    // the whole array by default, CPUs 4 without a cluster to ask
    let o = submit_dry(&[], "16");
    let e = stderr(&o);
    assert!(
        e.contains("--array=0-15") && e.contains("--cpus-per-task=4"),
        "{e}"
    );
    // --merge-only: the merge alone, no dependency
    let o = submit_dry(&["--merge-only"], "4");
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert_eq!(e.lines().filter(|l| l.starts_with("sbatch")).count(), 1);
    assert!(
        e.contains("merge.sbatch") && !e.contains("dependency"),
        "{e}"
    );
    // tasks outside 0..SHARDS-1 are refused before anything is submitted
    for (args, needle) in [
        (vec!["--array=4"], "task 4 is not a shard of 4"),
        (vec!["--array", "1-9"], "task 9 is not a shard of 4"),
        (vec!["--array=x"], "is not an index"),
        (vec!["-c", "0"], "CPUS must be a whole number"),
    ] {
        let o = submit_dry(&args, "4");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("sbatch "), "{}", stderr(&o));
    }
}

/// A Monte Carlo batch over the two cameras' yaw calibration errors (evi_d70_pair.toml's
/// `[monte_carlo]`, ideal camera for speed): the depth error is in every run's metrics and in
/// the batch's statistics, and spreads with the drawn errors.
#[test]
fn pose_errors_drawn_by_a_batch_show_as_depth_error() {
    let out = out_dir("batch_pose_errors");
    let o = avsim(&[
        "batch",
        "scenarios/evi_d70_pair.toml",
        "--runs",
        "6",
        "--set",
        "camera.model=ideal",
        "--set",
        "vision.stages=[]",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rms: Vec<f64> = journal(&out)
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(
                v["values"]["cameras.right.pose_error.yaw_deg"].is_f64(),
                "{l}"
            );
            v["metrics"]["depth_error_rms_m"]
                .as_f64()
                .expect("depth error")
        })
        .collect();
    assert_eq!(rms.len(), 6);
    let spread = rms.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - rms.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.01, "{rms:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["metrics"]["depth_error_rms_m"]["n"], 6);
    assert!(out.join("histograms.png").exists());
}
