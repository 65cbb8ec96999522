//! Messages a person reads (issue 24): a numerical breakdown in words, `--json` results that
//! cannot be written, `--out` that names no directory, array values in `--vary`, negative
//! numbers after a space, extreme numbers in exponent form, and a snapshot too large to
//! render, each refused or reported the way the README says.

mod common;
use common::*;

#[test]
fn a_numerical_breakdown_names_the_axis_time_and_values_in_words() {
    let out = out_dir("msg_breakdown");
    let o = avsim(&[
        "run",
        "scenarios/evi_d70_circle_predict.toml",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "outer.predictor.accel_sigma_deg_s2=1e160",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("numerical breakdown at t = "), "{err}");
    assert!(
        err.contains(" axis: position ") && err.contains("setpoint"),
        "{err}"
    );
    for debug in ["AxisState", "Setpoints", " { ", "position:"] {
        assert!(!err.contains(debug), "a Debug dump ({debug}): {err}");
    }
}

/// `avsim ARGS` with stdout redirected by the shell (`>&-`, `>/dev/full`).
fn with_stdout(args: &str, redirect: &str) -> std::process::Output {
    std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "exec '{}' {args} {redirect}",
            env!("CARGO_BIN_EXE_avsim")
        ))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

#[test]
fn every_command_fails_naming_stdout_when_its_json_cannot_be_written() {
    let base = out_dir("msg_json");
    let o = |name: &str| base.join(name).display().to_string();
    let commands = [
        format!(
            "sweep scenarios/paper_step.toml --set duration_s=0.5 --vary outer.kp=0.5,1 \
             --out '{}' --json",
            o("sweep")
        ),
        "analyze scenarios/paper_step.toml --json".to_string(),
        format!(
            "batch tests/fixtures/batch_small.toml --runs 2 --no-plots --out '{}' --json",
            o("batch")
        ),
        format!(
            "run scenarios/paper_step.toml --set duration_s=0.5 --out '{}' --json",
            o("run")
        ),
    ];
    for args in &commands {
        for (redirect, says) in [(">&-", "closed"), (">/dev/full", "No space left")] {
            let out = with_stdout(args, redirect);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{args} {redirect}: {err}");
            assert!(
                err.contains("standard output") && err.contains(says),
                "{args} {redirect}: {err}"
            );
        }
    }
}

#[test]
fn an_out_that_names_no_directory_is_a_bad_flag() {
    for dir in [".", "..", "/", "./", "out/..", ""] {
        for cmd in [
            vec!["run", "scenarios/paper_step.toml"],
            vec!["sweep", "scenarios/paper_step.toml", "--vary", "outer.kp=1"],
            vec!["batch", "tests/fixtures/batch_small.toml", "--runs", "1"],
            vec!["render", "scenarios/paper_step.toml", "--at", "0.1"],
            vec!["analyze", "scenarios/paper_step.toml"],
            vec!["merge", "a", "b"],
        ] {
            let mut args = cmd.clone();
            args.extend(["--out", dir]);
            let o = avsim(&args);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains("--out"), "{args:?}: {err}");
        }
    }
    let o = avsim(&["run", "scenarios/paper_step.toml", "--out", "."]);
    assert!(
        stderr(&o).contains("current, parent or root directory"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn array_values_can_be_swept() {
    let out = out_dir("msg_vary_array");
    let o = avsim(&[
        "sweep",
        "scenarios/paper_step.toml",
        "--set",
        "duration_s=0.5",
        "--vary",
        "head.position_m=[0,0,1],[0,0,2]",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let points = v["points"].as_array().expect("points");
    assert_eq!(points.len(), 2, "{v}");
    let text = serde_json::to_string(points).unwrap();
    assert!(
        text.contains("[0,0,1]") && text.contains("[0,0,2]"),
        "{text}"
    );
}

#[test]
fn negative_numbers_after_a_space_are_values() {
    let out = out_dir("msg_negative");
    for args in [
        vec![
            "sweep",
            "scenarios/paper_step.toml",
            "--critical",
            "--growth-threshold",
            "-0.5",
            "--set",
            "duration_s=0.5",
        ],
        vec![
            "sweep",
            "scenarios/paper_step.toml",
            "--critical",
            "--tol",
            "-0.01",
        ],
        vec!["render", "scenarios/paper_step.toml", "--at", "-0.1"],
        vec!["analyze", "scenarios/paper_step.toml", "--delay", "-0.1"],
        vec!["batch", "tests/fixtures/batch_small.toml", "--runs", "-3"],
    ] {
        let mut args = args.clone();
        args.extend(["--out", out.to_str().unwrap()]);
        let o = avsim(&args);
        let err = stderr(&o);
        assert!(
            !err.contains("unexpected argument"),
            "{args:?}: the number was taken for a flag: {err}"
        );
        // A value the command refuses says why, with the flag or what it is.
        if !o.status.success() {
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        }
    }
}

#[test]
fn extreme_numbers_in_messages_are_in_exponent_form() {
    for (set, want) in [
        ("axes.pan.kc=-1e300", "-1e300"),
        ("camera.frame_rate_hz=-1e-300", "-1e-300"),
    ] {
        let o = avsim(&["run", "scenarios/paper_step.toml", "--set", set]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(want), "{set}: {err}");
        assert!(
            !err.contains("0000000000"),
            "{set}: digits spelled out: {err}"
        );
    }
    for args in [
        ["render", "scenarios/paper_step.toml", "--at", "1e300"],
        ["analyze", "scenarios/paper_step.toml", "--delay", "-1e300"],
        ["analyze", "scenarios/paper_step.toml", "--delay", "1e300"],
    ] {
        let o = avsim(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("1e300"), "{args:?}: {err}");
        assert!(!err.contains("0000000000"), "{args:?}: {err}");
    }
}

#[test]
fn a_snapshot_too_large_to_render_is_refused_before_anything_is_allocated() {
    let out = out_dir("msg_render_big");
    let start = std::time::Instant::now();
    let o = avsim(&[
        "render",
        "scenarios/rendered_track.toml",
        "--at",
        "0.1",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "camera.width_px=16384",
        "--set",
        "camera.height_px=16384",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("camera.width_px") && err.contains("camera.height_px") && err.contains("GiB"),
        "{err}"
    );
    // Refused up front: no 5 GB of buffers (seconds on any machine, not minutes).
    assert!(start.elapsed().as_secs() < 30, "{:?}", start.elapsed());
    assert!(!out.join("left.png").exists());
}
