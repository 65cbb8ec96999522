//! `avsim analyze` end to end: the paper's margins from the shipped scenario, the delay
//! margin against the independent Python fixture, exit codes on bad input, output files.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn avsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_avsim"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run avsim")
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn paper_margins_and_delay_margin() {
    let out = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0.1",
        "--delay",
        "0.6",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["axis"], "pan");
    let p = j["points"].as_array().unwrap();
    assert_eq!(p.len(), 2);
    // the paper's printed figures, to their printed precision
    assert_eq!(num(&p[0]["delay_s"]), 0.1);
    assert_eq!(format!("{:.1}", num(&p[0]["gain_margin_db"])), "27.8");
    assert_eq!(format!("{:.1}", num(&p[0]["phase_margin_deg"])), "88.3");
    assert_eq!(format!("{:.2}", num(&p[1]["gain_margin_db"])), "3.74");
    assert_eq!(format!("{:.1}", num(&p[1]["phase_margin_deg"])), "38.7");
    for q in p {
        assert_eq!(q["stable"], true);
        assert!(num(&q["gain_crossover_rad_s"]) > 0.0);
        assert!(num(&q["phase_crossover_rad_s"]) > 0.0);
    }
    // delay margin vs the python-control/scipy fixture, to 1e-4 s
    let fx: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/fixtures/analysis/margins.json")).unwrap(),
    )
    .unwrap();
    let case = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "paper_tau0.1")
        .unwrap();
    let want = num(&case["critical_delay_s"]);
    let dm = num(&j["delay_margin_s"]);
    assert!(
        (dm - want).abs() < 1e-4,
        "delay margin {dm} vs fixture {want}"
    );
    assert!(dm > 0.6);
    // Pade and sampled limits are reported and ordered as expected
    let pade = num(&j["pade_critical_delay_s"]);
    let sampled = num(&j["sampled_delay_margin_s"]);
    assert!(
        pade >= dm && sampled < dm,
        "pade {pade}, sampled {sampled}, exact {dm}"
    );
    assert!(j["notes"].as_array().is_some());
}

#[test]
fn infinite_margins_are_null_with_a_note() {
    // no delay: the phase never reaches -180 deg, so the gain margin is infinite
    let out = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0",
        "--json",
    ]);
    assert!(out.status.success());
    let j: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["points"][0]["gain_margin_db"].is_null());
    assert!(j["points"][0]["phase_crossover_rad_s"].is_null());
    let notes = j["notes"].to_string();
    assert!(notes.contains("gain margin = null"), "{notes}");
}

#[test]
fn bad_input_exits_with_2() {
    for args in [
        &["--axis", "roll"][..],
        &["--delay", "-0.1"],
        &["--pade-order", "0"],
        &["--pade-order", "21"],
        &["--axis", "zoom"], // zoom control is off in this scenario: loop not covered
    ] {
        let mut a = vec!["analyze", "scenarios/paper_step.toml"];
        a.extend_from_slice(args);
        let out = avsim(&a);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.len() > 20,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn writes_plots_and_data() {
    let dir = std::env::temp_dir().join(format!("avsim-analyze-test-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let out = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0.3",
        "--out",
        d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "bode_tau0.3.png",
        "bode_tau0.3.csv",
        "step.png",
        "step.csv",
        "zoom_kp.csv",
        "zoom_kp.png",
        "analysis.json",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 100, "{f} is nearly empty");
    }
    let png = std::fs::read(dir.join("bode_tau0.3.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let csv = std::fs::read_to_string(dir.join("bode_tau0.3.csv")).unwrap();
    // the original columns first (a contract), the closed loop and jitter bound added after
    assert!(csv.starts_with(
        "w_rad_s,mag_db,phase_exact_deg,phase_pade_deg,closed_loop_db,jitter_bound_db\n"
    ));
    assert!(csv.lines().count() > 500);
    let _ = std::fs::remove_dir_all(&dir);
}

fn analyze_json(args: &[&str]) -> Value {
    let out = avsim(&[&["analyze"], args, &["--json"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `--camera` picks an independent camera's own axes: a right camera with a slower pan drive
/// has its own open loop, the left one keeps the shared axes'; the report names the camera.
#[test]
fn each_camera_of_an_independent_head_is_analysed_on_its_own_axes() {
    let pair = "scenarios/evi_d70_pair.toml";
    let slow = "cameras.right.axes.pan.tm_s=0.4";
    let left = analyze_json(&[pair, "--set", slow, "--camera", "left"]);
    let right = analyze_json(&[pair, "--set", slow, "--camera", "right"]);
    let shared = analyze_json(&[pair]);
    assert_eq!(
        (&left["camera"], &right["camera"]),
        (&"left".into(), &"right".into())
    );
    assert_eq!(left["open_loop_den"], shared["open_loop_den"]);
    assert_ne!(left["open_loop_den"], right["open_loop_den"]);
    // Tm enters the inner loop's s^2 coefficient.
    let lead = |j: &Value| num(&j["open_loop_den"][0]);
    assert!(lead(&right) > lead(&left), "{right} vs {left}");
    let notes = right["notes"].to_string();
    assert!(notes.contains("camera right: its own axes"), "{notes}");
}

/// A vergence head's vergence loop is the half-vergence angle through the pan axis model and
/// the scenario's law: the same linear loop as version (the two pans are alike), named
/// `vergence` in the report with what it ignores; heads without one refuse it (exit 2), as
/// they refuse a camera they do not have.
#[test]
fn a_vergence_heads_vergence_loop_has_its_own_report() {
    let head = "scenarios/vergence_head.toml";
    let version = analyze_json(&[head]);
    let vergence = analyze_json(&[head, "--axis", "vergence"]);
    assert_eq!(vergence["axis"], "vergence");
    assert_eq!(version["axis"], "pan");
    assert_eq!(vergence["open_loop_num"], version["open_loop_num"]);
    assert_eq!(vergence["open_loop_den"], version["open_loop_den"]);
    assert_eq!(vergence["delay_margin_s"], version["delay_margin_s"]);
    assert!(vergence["notes"].to_string().contains("half-vergence loop"));
    assert!(version["notes"].to_string().contains("the version loop"));
    for (scenario, flag, value, says) in [
        (
            "scenarios/evi_d70_pair.toml",
            "--axis",
            "vergence",
            "this head is independent",
        ),
        (
            "scenarios/paper_step.toml",
            "--axis",
            "vergence",
            "this head is shared",
        ),
        (
            head,
            "--camera",
            "middle",
            "--camera: unknown camera `middle`",
        ),
    ] {
        let out = avsim(&["analyze", scenario, flag, value]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{err}");
    }
}
