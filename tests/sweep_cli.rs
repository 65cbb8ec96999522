//! `avsim sweep`: the simulated stability boundary against the analysis, grid order and file
//! contracts, independence of the thread count, bad input.

mod common;
use common::*;
use sim::analysis::margins::critical_delay;
use sim::analysis::sampled::sampled_delay_margin;
use sim::analysis::LoopModel;
use sim::scenario::{AxisName, Scenario};

fn sweep_json(args: &[&str]) -> serde_json::Value {
    let o = avsim(args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("--json prints JSON")
}

#[test]
fn the_critical_latency_agrees_with_the_sampled_delay_margin_to_one_physics_step() {
    let out = out_dir("sweep_critical");
    let v = sweep_json(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--vary",
        "latency.tau_s=0:1.2:0.05",
        "--critical",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    // The analysis, computed here from the same scenario (not read back from the sweep).
    let sc = Scenario::load(&repo("scenarios/paper_sweep.toml"), &[]).unwrap();
    let model = sc.loop_model(AxisName::Pan).unwrap();
    assert_eq!(model, LoopModel::paper_reference());
    let sampled = sampled_delay_margin(&model, sc.camera.frame_period_s())
        .unwrap()
        .unwrap();
    let continuous = critical_delay(&model.open_loop().unwrap())
        .unwrap()
        .unwrap();
    let critical = v["critical_latency_s"]
        .as_f64()
        .expect("critical_latency_s");
    assert!(
        (critical - sampled).abs() <= sc.dt_s,
        "simulated boundary {critical} s vs sampled-data margin {sampled} s (dt {} s)",
        sc.dt_s
    );
    // The sampled-data limit is below the continuous one, and the simulation sees it.
    assert!(critical < continuous - 0.01, "{critical} vs {continuous}");
    // (JSON keeps 17 digits; reading them back may differ in the last bit)
    let close = |key: &str, want: f64| {
        let got = v[key].as_f64().unwrap_or(f64::NAN);
        assert!((got - want).abs() < 1e-12, "{key}: {got} vs {want}");
    };
    close("sampled_delay_margin_s", sampled);
    close("continuous_delay_margin_s", continuous);
    let [lo, hi] = [
        v["critical"]["bracket_s"][0].as_f64().unwrap(),
        v["critical"]["bracket_s"][1].as_f64().unwrap(),
    ];
    assert!(hi - lo <= sc.dt_s + 1e-12 && lo <= critical && critical <= hi);
    assert_eq!(v["critical"]["tolerance_s"].as_f64(), Some(sc.dt_s));
    // The budget: the scenario's own fixed latency against the simulated limit.
    let b = &v["latency_budget"][0];
    assert_eq!(b["limit_from"], "critical_latency_s");
    assert_eq!(b["latency_p99_s"].as_f64(), Some(0.1));
    let left = b["margin_left_p99_s"].as_f64().unwrap();
    assert!((left - (critical - 0.1)).abs() < 1e-12);
    assert_eq!(b["within_budget"], true);
    // Points on both sides of the boundary got the verdicts of the documented rule.
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 25);
    assert_eq!(points[0]["verdict"], "settled");
    assert_eq!(points[24]["stable"], false);
    for f in ["sweep.csv", "sweep.json", "sweep.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    image::open(out.join("sweep.png")).expect("sweep.png decodes");
}

#[test]
fn grids_over_several_files_come_in_a_fixed_order_with_the_documented_columns() {
    let out = out_dir("sweep_grid");
    let v = sweep_json(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "scenarios/paper_step.toml",
        "--set",
        "duration_s=3",
        "--vary",
        "outer.kp=0.5,1,2",
        "--vary",
        "latency.tau_s=0.1:0.3:0.2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let points = v["points"].as_array().unwrap();
    let seen: Vec<(String, f64, f64)> = points
        .iter()
        .map(|p| {
            (
                p["scenario"].as_str().unwrap().to_string(),
                p["values"]["outer.kp"].as_f64().unwrap(),
                p["values"]["latency.tau_s"].as_f64().unwrap(),
            )
        })
        .collect();
    let mut want = Vec::new();
    for s in ["paper_sweep", "paper_step"] {
        for kp in [0.5, 1.0, 2.0] {
            for tau in [0.1, 0.3] {
                want.push((s.to_string(), kp, tau));
            }
        }
    }
    assert_eq!(seen, want);
    // One line per file and kp, plotted against the latency.
    assert_eq!(v["x"], "latency.tau_s");
    assert_eq!(v["lines"].as_array().unwrap().len(), 6);
    assert_eq!(v["lines"][1]["fixed"]["outer.kp"], 1.0);
    // A larger kp leaves less delay margin; kp = 0.5 has none to lose (no gain crossover).
    let margins = |i: usize| &v["lines"][i]["margins"];
    let sampled = |i: usize| margins(i)["sampled_delay_margin_s"].as_f64().unwrap();
    assert!(sampled(2) < sampled(1));
    assert!(margins(0)["sampled_delay_margin_s"].is_null());
    assert!(margins(0)["note"]
        .as_str()
        .unwrap()
        .contains("stable for any delay"));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "point,scenario,outer.kp,latency.tau_s,stable,verdict,rms_error_deg,max_error_deg,\
final_error_deg,overshoot_pct,settling_time_s,frames,frames_dropped,frames_lost,\
latency_p50_s,latency_p99_s,first_measurement_s,diverged_at_s,growth_rate_per_s,\
oscillation_growth_per_s,final_amplitude_deg,saturated_fraction,lost_fraction,error"
    );
    assert!(lines.next().unwrap().starts_with("0,paper_sweep,0.5,0.1,"));
    assert_eq!(csv.lines().count(), 13);
}

#[test]
fn the_thread_count_does_not_change_a_sweep() {
    let csv = |threads: &str| {
        let out = out_dir(&format!("sweep_threads_{threads}"));
        let o = avsim(&[
            "sweep",
            "scenarios/paper_sweep.toml",
            "--set",
            "duration_s=4",
            "--vary",
            "latency.tau_s=0:0.6:0.1",
            "--vary",
            "axes.pan.km=0.8,1.2",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("sweep.csv")).unwrap()
    };
    let one = csv("1");
    assert_eq!(one.lines().count(), 1 + 14);
    assert_eq!(one, csv("2"));
}

#[test]
fn bad_sweeps_get_exit_code_2_and_write_nothing() {
    let out = out_dir("sweep_bad");
    let o = out.to_str().unwrap();
    for (args, needles) in [
        (
            vec!["--vary", "latency.tau_s=0:1:0"],
            vec!["--vary latency.tau_s=0:1:0", "non-zero"],
        ),
        (
            vec!["--vary", "latency.tau_ss=0.1,0.2"],
            vec!["sweep point 0", "latency.tau_ss", "unknown field"],
        ),
        (
            vec!["--vary", "latency.tau_s=0.1,-0.2"],
            vec!["sweep point 1", "latency.tau_s=-0.2", "must be"],
        ),
        (
            vec!["--vary", "outer.kp=1", "--vary", "outer.kp=2"],
            vec!["given twice"],
        ),
        (
            vec![
                "--critical",
                "--set",
                "latency.kind=uniform",
                "--set",
                "latency.min_s=0.1",
                "--set",
                "latency.max_s=0.2",
            ],
            vec!["fixed latency"],
        ),
        (vec!["--axis", "roll"], vec!["unknown axis `roll`"]),
        (vec!["--critical", "--tol=-1"], vec!["--tol"]),
        (
            vec!["--budget", "no/such/summary.json"],
            vec!["latency budget no/such/summary.json"],
        ),
    ] {
        let mut a = vec!["sweep", "scenarios/paper_sweep.toml", "--out", o];
        a.extend(args.iter());
        let r = avsim(&a);
        assert_eq!(r.status.code(), Some(2), "{a:?}: {}", stderr(&r));
        let e = stderr(&r);
        for n in needles {
            assert!(e.contains(n), "{a:?}: `{n}` not in {e}");
        }
    }
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
}

#[test]
fn a_sweep_over_another_key_searches_the_boundary_at_each_value() {
    let out = out_dir("sweep_kp");
    let v = sweep_json(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--vary",
        "outer.kp=1,2",
        "--critical",
        "--critical-max",
        "1.2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(v["x"], "outer.kp");
    // no latency varied: every point is a line of its own, with its margins and boundary
    let lines = v["lines"].as_array().unwrap();
    assert_eq!(lines.len(), 2);
    let sampled = |i: usize| {
        lines[i]["margins"]["sampled_delay_margin_s"]
            .as_f64()
            .unwrap()
    };
    let critical = |i: usize| lines[i]["critical"]["critical_latency_s"].as_f64().unwrap();
    assert!(sampled(1) < sampled(0), "{} {}", sampled(0), sampled(1));
    for i in 0..2 {
        assert!(
            (critical(i) - sampled(i)).abs() <= 0.001,
            "kp line {i}: {} vs {}",
            critical(i),
            sampled(i)
        );
    }
    // the budget: the file as given (kp = 1), limit from the analysis (that line has kp fixed)
    let b = &v["latency_budget"][0];
    assert_eq!(b["limit_from"], "sampled_delay_margin_s");
    assert!((b["limit_s"].as_f64().unwrap() - sampled(0)).abs() < 1e-12);
    assert!(out.join("sweep.png").is_file());
}

#[test]
fn the_latency_budget_can_come_from_a_measured_run() {
    // A run whose latency is a distribution stands in for a measured pipeline.
    let run = out_dir("sweep_budget_run");
    let summary = run_json("scenarios/evi_d70_circle.toml", &run, &[]);
    let (p50, p99) = (
        summary["latency"]["p50_s"].as_f64().unwrap(),
        summary["latency"]["p99_s"].as_f64().unwrap(),
    );
    let out = out_dir("sweep_budget");
    let file = run.join("summary.json");
    let v = sweep_json(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--vary",
        "latency.tau_s=0.2,0.8",
        "--budget",
        file.to_str().unwrap(),
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let b = &v["latency_budget"][0];
    assert_eq!(b["latency_from"], file.display().to_string());
    // (serde_json reads numbers back to within an ulp, not always bit for bit)
    assert!((b["latency_p50_s"].as_f64().unwrap() - p50).abs() < 1e-12);
    assert!((b["latency_p99_s"].as_f64().unwrap() - p99).abs() < 1e-12);
    let limit = b["limit_s"].as_f64().unwrap();
    assert_eq!(b["limit_from"], "sampled_delay_margin_s");
    assert!((b["margin_left_p99_s"].as_f64().unwrap() - (limit - p99)).abs() < 1e-12);
    assert_eq!(b["within_budget"], p99 < limit);
}

/// A sweep over a head whose cameras move apart ends each row with its depth error and each
/// camera's gaze error (`PAIR_METRIC_NAMES`), the summary's figures; a shared head's rows do
/// not have those columns.
#[test]
fn a_two_camera_sweep_lists_each_cameras_figures() {
    let out = out_dir("sweep_two_cameras");
    let v = sweep_json(&[
        "sweep",
        "scenarios/evi_d70_pair.toml",
        "--set",
        "camera.model=ideal",
        "--set",
        "vision.stages=[]",
        "--set",
        "duration_s=2",
        "--vary",
        "outer.kp=0.3,0.6",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let tail = &header[header.len() - sim::evaluate::PAIR_METRIC_NAMES.len()..];
    assert_eq!(tail, sim::evaluate::PAIR_METRIC_NAMES);
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row.len(), header.len());
    let at = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    let metrics = &v["points"][1]["metrics"];
    for name in ["left_rms_error_deg", "right_rms_error_deg"] {
        assert_eq!(
            at(name).parse::<f64>().unwrap(),
            metrics[name].as_f64().unwrap()
        );
    }
    assert_ne!(at("left_rms_error_deg"), at("right_rms_error_deg"));
    let shared = out_dir("sweep_shared_columns");
    sweep_json(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--vary",
        "outer.kp=0.5,1",
        "--json",
        "--out",
        shared.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(shared.join("sweep.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",error"));
}
