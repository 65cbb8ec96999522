//! Issue #25: every analysis input is either answered (figures that are not representable
//! `null`, with a note) or refused up front with exit 2 naming its key or flag and the
//! range, quickly and never with a root finder's words.

mod common;
use common::*;
use std::time::{Duration, Instant};

/// Runs `avsim analyze ARGS --json`, within 60 s.
fn analyze(args: &[&str]) -> (std::process::Output, Duration) {
    let mut a = vec!["analyze"];
    a.extend(args);
    a.push("--json");
    let t0 = Instant::now();
    let o = avsim(&a);
    let took = t0.elapsed();
    assert!(took.as_secs() < 60, "{args:?} took {took:?}");
    (o, took)
}

fn answered(args: &[&str]) -> serde_json::Value {
    let (o, _) = analyze(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("--json prints JSON")
}

fn notes(v: &serde_json::Value) -> Vec<String> {
    v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect()
}

/// Exit 2 within 10 s, the message naming every one of `words`.
fn refused(args: &[&str], words: &[&str]) {
    let (o, took) = analyze(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(took.as_secs() < 10, "{args:?} took {took:?}");
    for w in words {
        assert!(e.contains(w), "{args:?}: `{w}` not in {e}");
    }
    assert!(!e.contains("panicked") && !e.contains("sign change"), "{e}");
}

#[test]
fn negligible_delays_answer_with_the_margins_of_no_delay_and_a_note() {
    for d in ["1e-100", "1e-300"] {
        let v = answered(&["scenarios/paper_step.toml", "--delay", d]);
        let p = &v["points"][0];
        assert!(
            (p["delay_margin_s"].as_f64().unwrap() - 0.98966).abs() < 1e-4,
            "{d}: {p}"
        );
        assert!((p["phase_margin_deg"].as_f64().unwrap() - 98.21).abs() < 0.01);
        assert_eq!(p["stable"], true);
        let n = notes(&v);
        assert!(
            n.iter()
                .any(|n| n.contains(&format!("delay {d} s")) && n.contains("not representable")),
            "{d}: {n:?}"
        );
    }
    // 1e-300 s at order 3: tau^3 underflows, so the Pade point is null, noted
    let v = answered(&["scenarios/paper_step.toml", "--delay", "1e-300"]);
    assert!(v["points"][0]["pade"].is_null());
    assert!(notes(&v).iter().any(|n| n.contains("pade = null")));
    // the scenario's own tiny latency, and a Smith predictor's tiny model delay
    answered(&[
        "scenarios/paper_jitter.toml",
        "--set",
        "latency.tau_s=1e-300",
    ]);
    let v = answered(&[
        "scenarios/paper_smith.toml",
        "--set",
        "outer.params.assumed_delay_s=1e-300",
    ]);
    assert!(v["delay_margin_s"].is_null() || v["delay_margin_s"].is_number());
    // a negligible model delay is the plain loop's: stable up to its delay margin
    let interval = &v["smith"]["fixed_model_delay"]["stable_interval_s"];
    assert_eq!(interval[0].as_f64(), Some(0.0), "{:?}", notes(&v));
    assert!(
        (interval[1].as_f64().unwrap() - 0.98966).abs() < 1e-4,
        "{interval}"
    );
    assert!(notes(&v)
        .iter()
        .any(|n| n.contains("assumed_delay_s = 1e-300 s")));
}

#[test]
fn high_pade_orders_at_long_delays_answer() {
    for (r, d) in [("18", "500"), ("19", "800"), ("20", "600"), ("20", "10000")] {
        let v = answered(&["scenarios/paper_step.toml", "--pade-order", r, "--delay", d]);
        let p = &v["points"][0];
        assert_eq!(p["stable"], false, "{r} {d}");
        assert!(p["pade"].is_object() || p["pade"].is_null());
    }
}

#[test]
fn gains_beyond_the_range_are_refused_naming_the_key() {
    let cases: [(&str, &[&str], &str); 4] = [
        ("scenarios/paper_step.toml", &["outer.kp=1e300"], "outer.kp"),
        (
            "scenarios/paper_step.toml",
            &["outer.law=pi", "outer.ki_per_s=1e308"],
            "outer.ki_per_s",
        ),
        (
            "scenarios/paper_smith.toml",
            &["outer.params.model_gain_factor=1e300"],
            "outer.params.model_gain_factor",
        ),
        (
            "scenarios/evi_d70_circle.toml",
            &["outer.zoom.kp=1e300"],
            "outer.zoom.kp",
        ),
    ];
    for (file, sets, key) in cases {
        let mut a = vec![file];
        for s in sets {
            a.extend(["--set", s]);
        }
        if key == "outer.zoom.kp" {
            a.extend(["--axis", "zoom"]);
        }
        refused(&a, &[key, "1e6", file.trim_start_matches("scenarios/")]);
    }
    refused(
        &["scenarios/paper_step.toml", "--set", "axes.pan.tm_s=1e-9"],
        &["axes.pan.tm_s", "1e-6"],
    );
    // at the edge of the range the analysis answers
    answered(&["scenarios/paper_step.toml", "--set", "outer.kp=1e6"]);
    answered(&[
        "scenarios/paper_step.toml",
        "--set",
        "outer.law=pi",
        "--set",
        "outer.ki_per_s=1e6",
    ]);
}

#[test]
fn latency_file_values_are_bounded_like_delay() {
    let dir = out_dir("analysis_ranges_latency");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in [("over.txt", "0.3\n10001\n"), ("huge.txt", "1e300\n")] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let f = f.to_str().unwrap().to_string();
        refused(
            &["scenarios/paper_jitter.toml", "--latency", &f],
            &["--latency", name, "latency value", "[0, 10000] s"],
        );
    }
    let f = dir.join("ok.txt");
    std::fs::write(&f, "0.3\n10000\n").unwrap();
    answered(&[
        "scenarios/paper_jitter.toml",
        "--latency",
        f.to_str().unwrap(),
    ]);
}

#[test]
fn a_negligible_delay_writes_its_files_with_short_names() {
    let dir = out_dir("analysis_ranges_out");
    let out = dir.join("a");
    let o = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "1e-300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("bode_tau1e-300.csv")).unwrap();
    // no Pade point at this delay: its phase column is empty
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(row[3], "", "{row:?}");
}
