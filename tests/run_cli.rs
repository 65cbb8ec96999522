//! `avsim run`: shipped scenarios, determinism, output contracts and bad input.

mod common;
use common::*;

#[test]
fn every_shipped_scenario_runs_and_writes_its_files() {
    let mut ran = 0;
    for entry in std::fs::read_dir(repo("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let out = out_dir(&format!("shipped_{name}"));
        let o = avsim(&[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        for f in [
            "timeseries.csv",
            "frames.csv",
            "summary.json",
            "angles.png",
            "tracking_error.png",
        ] {
            assert!(out.join(f).is_file(), "{name}: {f} missing");
        }
        image::open(out.join("angles.png")).expect("angles.png decodes");
        ran += 1;
    }
    assert!(ran >= 4, "expected the shipped scenarios, found {ran}");
}

#[test]
fn timeseries_and_summary_have_the_documented_fields() {
    let out = out_dir("contract");
    let s = run_json("scenarios/evi_d70_circle.toml", &out, &[]);
    for key in [
        "rms_error_deg",
        "max_error_deg",
        "final_error_deg",
        "overshoot_pct",
        "settling_time_s",
        "frames",
        "frames_dropped",
        "stable",
        "scenario",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    assert!(
        s["frames_dropped"].as_u64().unwrap() > 0,
        "single worker at 60 ms drops frames"
    );
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "pan_rad",
        "tilt_rad",
        "zoom",
        "target_pan_rad",
        "target_tilt_rad",
        "err_x_px",
        "err_y_px",
        "latency_s",
        "measurement_ok",
    ] {
        assert!(header.contains(&col), "timeseries.csv lacks {col}");
    }
    assert_eq!(s["scenario"]["outer"]["law"], "look_at");
}

#[test]
fn a_seeded_run_repeated_is_bit_identical() {
    // Pixel noise, lognormal latency and a random walk: every random source is seeded.
    let (a, b) = (out_dir("det_a"), out_dir("det_b"));
    for out in [&a, &b] {
        run_json("scenarios/reference.toml", out, &[]);
    }
    for f in ["timeseries.csv", "frames.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between two runs of the same seed");
    }
    // And a different seed does change the run.
    let c = out_dir("det_c");
    run_json("scenarios/reference.toml", &c, &["seed=43".into()]);
    assert_ne!(
        std::fs::read(a.join("timeseries.csv")).unwrap(),
        std::fs::read(c.join("timeseries.csv")).unwrap()
    );
}

#[test]
fn an_unstable_loop_is_a_result_not_a_crash() {
    let out = out_dir("unstable");
    let s = run_json(
        "scenarios/paper_step.toml",
        &out,
        &["latency.tau_s=1.6".into(), "duration_s=60".into()],
    );
    assert_eq!(s["stable"], false, "{}", s["stability"]);
    assert!(out.join("timeseries.csv").is_file());
}

/// Writes a broken copy of paper_step.toml; returns its path and the 1-based line changed.
fn broken(name: &str, from: &str, to: &str) -> (String, String) {
    let text = std::fs::read_to_string(repo("scenarios/paper_step.toml")).unwrap();
    let at = text
        .find(from)
        .unwrap_or_else(|| panic!("{from} not in the scenario"));
    let line = text[..at].matches('\n').count() + 1;
    let path = out_dir(&format!("bad_{name}")).join("scenario.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    (
        path.to_string_lossy().into_owned(),
        format!("scenario.toml:{line}"),
    )
}

fn expect_input_error(args: &[&str], must_contain: &[&str]) {
    let o = avsim(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for s in must_contain {
        assert!(err.contains(s), "{args:?}: `{s}` not in: {err}");
    }
}

/// An override of paper_step.toml that must be refused.
fn expect_set_error(set: &str, must_contain: &[&str]) {
    let out = out_dir("bad_set");
    let args = [
        "run",
        "scenarios/paper_step.toml",
        "--out",
        out.to_str().unwrap(),
        "--set",
        set,
    ];
    expect_input_error(&args, must_contain);
}

#[test]
fn bad_input_gets_exit_code_2_and_names_file_line_and_key() {
    let out = out_dir("bad_out");
    let out = out.to_str().unwrap();
    let (unknown, at) = broken("unknown", "tc_s = 0.2", "tc = 0.2");
    expect_input_error(
        &["run", &unknown, "--out", out],
        &[
            &at,
            "axes.pan.tc",
            "unknown field",
            "expected one of",
            "tc_s",
        ],
    );
    let (wrong_type, at) = broken("type", "kp = 1.0", "kp = \"one\"");
    expect_input_error(
        &["run", &wrong_type, "--out", out],
        &[&at, "outer.kp", "invalid type"],
    );
    let (tm0, at) = broken("tm0", "tm_s = 1.0", "tm_s = 0");
    expect_input_error(&["run", &tm0, "--out", out], &[&at, "axes.pan.tm_s", "> 0"]);
    let (neg_dt, at) = broken("dt", "dt_s = 0.001", "dt_s = -0.001");
    expect_input_error(&["run", &neg_dt, "--out", out], &[&at, "dt_s", "> 0"]);
    expect_set_error("dt_s=0.05", &["--set dt_s=0.05", "frame period"]);
    expect_input_error(
        &["run", "scenarios/does_not_exist.toml", "--out", out],
        &["does_not_exist.toml", "No such file"],
    );
    let (malformed, at) = broken("toml", "[outer]", "[outer");
    expect_input_error(
        &["run", &malformed, "--out", out],
        &[&format!("{at}:"), "malformed TOML"],
    );
    expect_set_error(
        "axes.pan.speed=3",
        &[
            "--set axes.pan.speed=3",
            "unknown field `speed`",
            "expected one of",
        ],
    );
    expect_set_error(
        "outer.law=fast",
        &["outer.law", "unknown law `fast`", "look_at"],
    );
    expect_set_error("nonsense", &["--set nonsense", "dotted.key=value"]);
}

#[test]
fn a_latency_trace_replays_a_run_bit_for_bit() {
    // Lognormal latency behind a single worker (frames dropped): the trace replays the
    // latency of every processed frame in order, so the whole run repeats exactly.
    let (a, b) = (out_dir("trace_a"), out_dir("trace_b"));
    run_json("scenarios/evi_d70_circle.toml", &a, &[]);
    let frames = a.join("frames.csv");
    run_json(
        "scenarios/evi_d70_circle.toml",
        &b,
        &[
            "latency.kind=trace".into(),
            format!("latency.path=\"{}\"", frames.display()),
        ],
    );
    assert!(
        std::fs::read(a.join("timeseries.csv")).unwrap()
            == std::fs::read(b.join("timeseries.csv")).unwrap(),
        "replayed run differs"
    );
    // A trace that is too short is bad input, found before anything is written.
    let short_dir = out_dir("trace_short");
    let short = short_dir.join("short.csv");
    std::fs::write(&short, "latency_s\n0.05\n0.06\n").unwrap();
    let out = short_dir.join("out");
    let o = avsim(&[
        "run",
        "scenarios/evi_d70_circle.toml",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "latency.kind=trace",
        "--set",
        &format!("latency.path=\"{}\"", short.display()),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("has 2 values"), "{}", stderr(&o));
    assert!(stderr(&o).contains("`latency.path`"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing is written for bad input");
}

#[test]
fn durations_and_steps_beyond_the_limit_are_refused_up_front() {
    for set in ["duration_s=1e9", "duration_s=1e15", "dt_s=1e-12"] {
        // The message names the --set that made the run too long, not the file's line.
        let blamed = format!("--set {set}");
        expect_set_error(set, &["physics steps", "at most 1e10", &blamed]);
    }
}

#[test]
fn a_batch_draw_beyond_the_step_limit_is_an_invalid_run_and_the_batch_goes_on() {
    // A duration drawn from N(5 s, 1e9 s): the mean passes the up-front probe, the draws do not
    // (negative ones are refused as such, positive ones exceed the step limit).
    let dir = out_dir("batch_step_limit");
    let scenario = dir.join("mc.toml");
    let text = std::fs::read_to_string(repo("scenarios/paper_step.toml")).unwrap()
        + "\n[monte_carlo]\nruns = 8\n\n[monte_carlo.vary.duration_s]\ndist = \"normal\"\n\
           mean = 5.0\nstd = 1e9\n";
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("batch");
    let o = avsim(&[
        "batch",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let runs = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = runs
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 8, "every run is recorded: {runs}");
    assert!(records.iter().all(|v| v["verdict"] == "invalid"), "{runs}");
    assert!(
        records
            .iter()
            .any(|v| v["error"].as_str().unwrap().contains("physics steps")),
        "{runs}"
    );
}

#[test]
fn a_failed_run_leaves_the_earlier_results_untouched() {
    let out = out_dir("atomic");
    let dir = out.join("run");
    let good = run_json("scenarios/paper_step.toml", &dir, &["duration_s=2".into()]);
    let before: Vec<(String, Vec<u8>)> = ["summary.json", "timeseries.csv", "frames.csv"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect();
    // A full disk: writes past 64 KiB fail (EFBIG; SIGXFSZ is ignored so the write returns it).
    let o = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 128; exec '{}' run scenarios/paper_step.toml --set \
             duration_s=20 --out '{}'",
            env!("CARGO_BIN_EXE_avsim"),
            dir.display()
        ))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("timeseries.csv") && err.contains("File too large"),
        "{err}"
    );
    assert!(
        !err.contains("Custom") && !err.contains("IoError"),
        "no debug dump: {err}"
    );
    assert!(
        err.contains("run.incomplete"),
        "says where the partial files are: {err}"
    );
    for (f, bytes) in &before {
        assert_eq!(&std::fs::read(dir.join(f)).unwrap(), bytes, "{f} changed");
    }
    assert_eq!(good["stable"], true);
    assert!(out.join("run.incomplete").join("frames.csv").is_file());
    let hidden: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "no staging directory is left behind");
}

#[test]
fn json_that_cannot_be_written_is_a_failure() {
    let out = out_dir("closed_stdout");
    for (redirect, says) in [(">&-", "closed"), (">/dev/full", "No space left")] {
        let o = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!(
                "exec '{}' run scenarios/paper_step.toml --set duration_s=1 --json --out '{}' \
                 {redirect}",
                env!("CARGO_BIN_EXE_avsim"),
                out.display()
            ))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{redirect}: {err}");
        assert!(
            err.contains("standard output") && err.contains(says),
            "{redirect}: {err}"
        );
    }
    // The run itself is complete: only printing its summary failed.
    assert!(out.join("summary.json").is_file());
}

/// A head whose cameras move apart plots each camera's angles and both gaze errors.
#[test]
fn a_two_camera_run_plots_each_camera() {
    let out = out_dir("run_two_camera_plots");
    run_json(
        "scenarios/vergence_head.toml",
        &out,
        &[
            "duration_s=0.4".into(),
            "camera.model=ideal".into(),
            "vision.stages=[]".into(),
        ],
    );
    let angles = std::fs::read_to_string(out.join("angles.svg")).unwrap();
    for title in [
        "Left camera pan",
        "Left camera tilt",
        "Right camera pan",
        "Right camera tilt",
    ] {
        assert!(angles.contains(title), "{title}");
    }
    let error = std::fs::read_to_string(out.join("tracking_error.svg")).unwrap();
    assert!(error.contains("left gaze error") && error.contains("right gaze error"));
}
