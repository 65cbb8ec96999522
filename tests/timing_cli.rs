//! Timing-aware analysis through the CLI: the single-worker sampled-data limit against the
//! simulated boundary, the budget of a sweep without `--critical`, the jitter margin and the
//! random-latency report, `--latency FILE`, and bounded numerical edge cases.

mod common;
use common::*;
use sim::analysis::jitter::jitter_margin;
use sim::analysis::sampled::sampled_delay_margin;
use sim::analysis::sampled_jitter::sampled_jitter_margin;
use sim::analysis::tf::Tf;
use sim::analysis::timing::{single_worker_delay_margin, Timing};
use sim::analysis::{Drive, InnerLoop, LinearLaw, LoopModel};

fn json_of(args: &[&str]) -> serde_json::Value {
    let o = avsim(args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("--json prints JSON")
}

/// `analyze` of a single-worker scenario against `sweep --critical` of the same scenario.
fn limit_vs_boundary(name: &str, sets: &[&str], scan: &str) -> (f64, f64) {
    let mut common_args: Vec<&str> = vec!["scenarios/paper_sweep.toml"];
    for s in sets {
        common_args.push("--set");
        common_args.push(s);
    }
    let mut a = vec!["analyze"];
    a.extend(&common_args);
    a.push("--json");
    let an = json_of(&a);
    assert_eq!(an["processing"], "single_worker");
    let limit = an["sampled_delay_margin_s"].as_f64().unwrap();
    let piped = an["pipelined_sampled_delay_margin_s"].as_f64().unwrap();
    assert!(limit < piped, "{limit} vs {piped}");
    let out = out_dir(name);
    let mut s = vec!["sweep"];
    s.extend(&common_args);
    s.extend([
        "--vary",
        scan,
        "--critical",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let sw = json_of(&s);
    let critical = sw["critical_latency_s"]
        .as_f64()
        .expect("critical_latency_s");
    // the sweep's own margins follow the processing mode too
    assert!((sw["sampled_delay_margin_s"].as_f64().unwrap() - limit).abs() < 1e-12);
    assert_eq!(sw["margins"]["processing"], "single_worker");
    (limit, critical)
}

#[test]
fn single_worker_limit_is_within_dt_of_the_simulated_boundary_paper_25fps() {
    let (limit, critical) = limit_vs_boundary(
        "timing_sw_25",
        &["latency.processing=single_worker"],
        "latency.tau_s=0.6,0.75",
    );
    assert!(
        (limit - critical).abs() <= 0.001,
        "analysis {limit} s vs simulated {critical} s"
    );
    // far below the pipelined limit the issue reported as the budget (0.97 s)
    assert!((0.6..0.7).contains(&limit), "{limit}");
}

#[test]
fn single_worker_limit_is_within_dt_of_the_simulated_boundary_kp1_5_30fps() {
    // 30 fps at dt = 1 ms: frames 33/34 steps apart. The loop's spectral radius one step
    // above the limit is 1.0001 per processed frame (growth 3e-4 /s): a 30 s run cannot see
    // it; 300 s of simulated time resolve the boundary to one step.
    let (limit, critical) = limit_vs_boundary(
        "timing_sw_30",
        &[
            "latency.processing=single_worker",
            "outer.kp=1.5",
            "camera.frame_rate_hz=30",
            "duration_s=300",
        ],
        "latency.tau_s=0.40,0.415",
    );
    assert!(
        (limit - critical).abs() <= 0.001,
        "analysis {limit} s vs simulated {critical} s"
    );
}

#[test]
fn sweep_without_critical_budgets_against_the_single_worker_limit() {
    let out = out_dir("timing_budget");
    let o = avsim(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--set",
        "latency.processing=single_worker",
        "--vary",
        "latency.tau_s=0:1.2:0.3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("against limit 0.6800 s (sampled_delay_margin_s, single_worker)"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let b = &v["latency_budget"][0];
    assert_eq!(b["limit_from"], "sampled_delay_margin_s");
    assert_eq!(b["limit_processing"], "single_worker");
    assert!((b["limit_s"].as_f64().unwrap() - 0.68).abs() < 1e-12);
}

#[test]
fn analyze_reports_jitter_margins_per_point_and_for_the_scenario() {
    let v = json_of(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0.1",
        "--delay",
        "0.6",
        "--delay",
        "1.2",
        "--json",
    ]);
    let g0 = LoopModel::paper_reference().open_loop().unwrap();
    for (i, tau) in [0.1, 0.6].into_iter().enumerate() {
        let want = jitter_margin(&g0, tau).unwrap().unwrap().j_s;
        let got = v["points"][i]["jitter_margin_s"].as_f64().unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    // unstable at 1.2 s: no margin
    assert!(v["points"][2]["jitter_margin_s"].is_null());
    assert_eq!(v["points"][2]["stable"], false);
    // the scenario's own delay is 0.1 s
    assert_eq!(v["scenario_delay_s"].as_f64(), Some(0.1));
    assert!(
        (v["jitter_margin_s"].as_f64().unwrap()
            - v["points"][0]["jitter_margin_s"].as_f64().unwrap())
        .abs()
            < 1e-15
    );
    assert_eq!(v["processing"], "pipelined");
    // the sampled-data jitter margin beside it (pipelined): the library's value, below the
    // continuous one (the hold and the frame period cost margin), none where unstable
    let model = LoopModel::paper_reference();
    for (i, tau) in [0.1, 0.6].into_iter().enumerate() {
        let want = sampled_jitter_margin(&model, 0.04, tau)
            .unwrap()
            .unwrap()
            .j_s;
        let got = v["points"][i]["sampled_jitter_margin_s"].as_f64().unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        assert!(got < v["points"][i]["jitter_margin_s"].as_f64().unwrap());
    }
    assert!(v["points"][2]["sampled_jitter_margin_s"].is_null());
    assert_eq!(
        v["sampled_jitter_margin_s"],
        v["points"][0]["sampled_jitter_margin_s"]
    );
    // a single worker is not covered: null, and the notes say why
    let sw = json_of(&["analyze", "scenarios/evi_d70_circle.toml", "--json"]);
    assert_eq!(sw["processing"], "single_worker");
    assert!(sw["sampled_jitter_margin_s"].is_null());
    assert!(sw["notes"].as_array().unwrap().iter().any(|n| n
        .as_str()
        .unwrap()
        .starts_with("sampled_jitter_margin_s = null")));
    // the Bode data carries |T| and the jitter bound
    let out = out_dir("timing_bode");
    let o = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "0.6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("jitter s"));
    let csv = std::fs::read_to_string(out.join("bode_tau0.6.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(",closed_loop_db,jitter_bound_db"),
        "{header}"
    );
    // the bound touches |T| at the supremum and lies above it elsewhere
    let margin: f64 = csv
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            c[5] - c[4]
        })
        .fold(f64::INFINITY, f64::min);
    assert!((-1e-6..0.05).contains(&margin), "{margin}");
}

#[test]
fn random_latency_report_from_the_scenario_and_from_a_frames_csv() {
    // single worker, lognormal latency around 0.3 s: quantiles, jitter margin at the median,
    // mean-square verdict
    let sets = [
        "--set",
        "latency.processing=single_worker",
        "--set",
        "latency.kind=lognormal",
        "--set",
        "latency.tau_s=0.3",
        "--set",
        "latency.sigma=0.2",
    ];
    let mut a = vec!["analyze", "scenarios/paper_sweep.toml"];
    a.extend(sets);
    a.push("--json");
    let v = json_of(&a);
    let rl = &v["random_latency"];
    assert_eq!(rl["kind"], "lognormal");
    assert!((rl["p50_s"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    let p99 = 0.3 * (0.2f64 * 2.326_347_874_040_841).exp();
    assert!((rl["p99_s"].as_f64().unwrap() - p99).abs() < 1e-9);
    let g0 = LoopModel::paper_reference().open_loop().unwrap();
    let j = jitter_margin(&g0, 0.3).unwrap().unwrap().j_s;
    assert!((rl["jitter_margin_at_median_s"].as_f64().unwrap() - j).abs() < 1e-12);
    assert_eq!(rl["mean_square"]["stable"], true);
    assert!((rl["limit_s"].as_f64().unwrap() - 0.68).abs() < 1e-12);
    // P(tau > limit) of the lognormal: Q(ln(limit / median) / sigma) = Q(4.0915), about
    // 2.14e-5, with Q the standard normal tail, computed here by Simpson's rule on its density
    // over [z, z + 12] (what lies beyond is below 1e-40 of it). With 4000 intervals of 0.003 the
    // rule's error is ~h^4/180 times the 4th derivative (~z^4 of the density), below 1e-11
    // relative; avsim's `1 - cdf` (libm's erfc, then a difference with 1) loses about 1e-16
    // absolute, 5e-12 relative, and the limit's own 1e-12 moves Q by 3e-11 relative. Hence
    // 1e-9 relative.
    let z = (0.68f64 / 0.3).ln() / 0.2;
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let (n, h) = (4000, 12.0 / 4000.0);
    let tail = (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * density(z + i as f64 * h)
        })
        .sum::<f64>()
        * h
        / 3.0;
    assert!((2.1e-5..2.2e-5).contains(&tail), "{tail}");
    let frac = rl["fraction_above_limit"].as_f64().unwrap();
    assert!((frac - tail).abs() <= 1e-9 * tail, "{frac} vs {tail}");

    // the same through a run's frames.csv
    let out = out_dir("timing_frames");
    let mut r = vec!["run", "scenarios/paper_sweep.toml"];
    r.extend(sets);
    r.extend(["--set", "duration_s=20", "--out", out.to_str().unwrap()]);
    let o = avsim(&r);
    assert!(o.status.success(), "{}", stderr(&o));
    let frames = out.join("frames.csv");
    let mut a = vec!["analyze", "scenarios/paper_sweep.toml"];
    a.extend(sets);
    a.extend(["--latency", frames.to_str().unwrap(), "--json"]);
    let v = json_of(&a);
    let rl = &v["random_latency"];
    assert_eq!(rl["kind"], "samples");
    let n = rl["samples"].as_u64().unwrap();
    assert!(n > 30, "{n}");
    assert!((rl["p50_s"].as_f64().unwrap() - 0.3).abs() < 0.05);
    assert_eq!(rl["mean_square"]["stable"], true);
    // a missing file is bad input naming the flag
    let o = avsim(&[
        "analyze",
        "scenarios/paper_sweep.toml",
        "--latency",
        "no/such/frames.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--latency no/such/frames.csv"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn extreme_delays_give_a_result_or_exit_2_quickly() {
    for d in ["1e20", "1e300"] {
        let t0 = std::time::Instant::now();
        let o = avsim(&["analyze", "scenarios/paper_step.toml", "--delay", d]);
        assert_eq!(o.status.code(), Some(2), "--delay {d}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("--delay {d}")) && e.contains("limit of 10000 s"),
            "{e}"
        );
        assert!(!e.contains("panicked"), "{e}");
        assert!(t0.elapsed().as_secs() < 10);
    }
    // a tiny delay is a valid one: the margins and the step response of (almost) no delay
    // (the delayed output interpolated within a 1 ms step, not 1e10 steps of 1e-9 s)
    let t0 = std::time::Instant::now();
    let v = json_of(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "1e-9",
        "--json",
    ]);
    assert!(t0.elapsed().as_secs() < 20, "{:?}", t0.elapsed());
    assert!((v["points"][0]["delay_margin_s"].as_f64().unwrap() - 0.98966).abs() < 1e-4);
    let step = &v["points"][0]["step"];
    let overshoot = step["overshoot_pct"].as_f64().unwrap();
    // the paper loop without delay overshoots by 23.444 %; 1e-9 s moves it by ~1e-6
    assert!((overshoot - 23.4443).abs() < 1e-3, "{step}");
    // the scenario's own latency is checked too, and the message names the file
    let o = avsim(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--set",
        "latency.tau_s=1e20",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("paper_step.toml"), "{}", stderr(&o));
}

/// The fixture from `tools/make_timing_fixtures.py` (python-control / scipy / numpy).
fn fixture() -> serde_json::Value {
    let text = std::fs::read_to_string(repo("tests/fixtures/analysis/timing.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn jitter_margin_matches_the_independent_reference() {
    // 1e-4 relative: both sides locate the supremum of w |T| to far better (golden section /
    // bounded Brent to 1e-13..1e-14 in w, the value flat there); the tolerance covers the
    // ripple of |1 + L| the two grids resolve differently far above the crossover
    let f = fixture();
    let cases = f["jitter_margin"].as_array().unwrap();
    assert!(cases.len() >= 15);
    for c in cases {
        let g0 = Tf::from_descending(&floats(&c["num"]), &floats(&c["den"])).unwrap();
        let tau = c["tau0"].as_f64().unwrap();
        let want = c["jitter_margin_s"].as_f64().unwrap();
        let got = jitter_margin(&g0, tau).unwrap().expect("stable").j_s;
        assert!(
            ((got - want) / want).abs() < 1e-4,
            "{}: J {got} vs reference {want}",
            c["name"]
        );
    }
}

#[test]
fn single_worker_limit_matches_the_independent_reference() {
    // ideal timing: 1e-6 s (both bisect to 1e-7 s or finer); the engine rule at dt = 1 ms
    // within one step of it
    let f = fixture();
    for c in f["single_worker"].as_array().unwrap() {
        let i = &c["inner"];
        let inner = InnerLoop {
            kc: i["kc"].as_f64().unwrap(),
            tc_s: i["tc_s"].as_f64().unwrap(),
            drive: Drive::Pt1 {
                km: i["km"].as_f64().unwrap(),
                tm_s: i["tm_s"].as_f64().unwrap(),
            },
        };
        let kp = c["kp"].as_f64().unwrap();
        let m = LoopModel::new(inner, LinearLaw::Paper { kp }, 1.0).unwrap();
        let t = 1.0 / c["frame_rate_hz"].as_f64().unwrap();
        let ideal = single_worker_delay_margin(&m, t, Timing::Ideal).unwrap();
        let Some(want) = c["single_worker_ideal_limit_s"].as_f64() else {
            // no crossover at this gain: stable over the whole scan on both sides
            assert_eq!(ideal, None, "{}", c["name"]);
            continue;
        };
        let ideal = ideal.unwrap();
        assert!(
            (ideal - want).abs() < 1e-6,
            "{}: {ideal} vs {want}",
            c["name"]
        );
        let engine = single_worker_delay_margin(&m, t, Timing::Engine { dt: 0.001 })
            .unwrap()
            .unwrap();
        assert!(
            (engine - want).abs() <= 0.001 + 1e-9,
            "{}: engine {engine} vs {want}",
            c["name"]
        );
        let piped = sampled_delay_margin(&m, t).unwrap().unwrap();
        assert!(ideal < piped);
    }
}
