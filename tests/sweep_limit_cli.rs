//! Issue #25: the simulated verdict agrees with the analysis near the limit. On the paper
//! loop (pipelined, `scenarios/paper_sweep.toml`) at 25 and 10 fps the first unstable point
//! of a latency sweep, where the shading starts, is within one grid step of the analysis'
//! sampled-data limit, and a point near the limit whose swings grow slowly is not called
//! stable, nor given an overshoot.

mod common;
use common::*;

const STEP: f64 = 0.05;

fn sampled_limit(fps: &str) -> f64 {
    let o = avsim(&[
        "analyze",
        "scenarios/paper_sweep.toml",
        "--set",
        &format!("camera.frame_rate_hz={fps}"),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["processing"], "pipelined");
    v["sampled_delay_margin_s"].as_f64().unwrap()
}

/// `(latency, stable, verdict, overshoot cell)` per point of the sweep's CSV.
fn sweep(fps: &str) -> Vec<(f64, bool, String, String)> {
    let out = out_dir(&format!("sweep_limit_{fps}"));
    let o = avsim(&[
        "sweep",
        "scenarios/paper_sweep.toml",
        "--set",
        &format!("camera.frame_rate_hz={fps}"),
        "--vary",
        &format!("latency.tau_s=0.8:1.1:{STEP}"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (c_tau, c_stable, c_verdict, c_over) = (
        col("latency.tau_s"),
        col("stable"),
        col("verdict"),
        col("overshoot_pct"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[c_tau].parse().unwrap(),
                f[c_stable] == "true",
                f[c_verdict].to_string(),
                f[c_over].to_string(),
            )
        })
        .collect()
}

#[test]
fn the_sweeps_unstable_region_starts_within_one_grid_step_of_the_sampled_limit() {
    for fps in ["25", "10"] {
        let limit = sampled_limit(fps);
        let points = sweep(fps);
        let first_unstable = points
            .iter()
            .find(|p| !p.1)
            .unwrap_or_else(|| panic!("{fps} fps: no unstable point in {points:?}"))
            .0;
        assert!(
            (first_unstable - limit).abs() <= STEP + 1e-9,
            "{fps} fps: first unstable {first_unstable} s, sampled limit {limit} s: {points:?}"
        );
        // stable below it, unstable from it on: one boundary
        for p in &points {
            assert_eq!(p.1, p.0 < first_unstable - 1e-9, "{fps} fps: {p:?}");
            if !p.1 {
                assert!(
                    p.2 == "slow_growth" || p.2 == "growing_oscillation",
                    "{fps} fps: {p:?}"
                );
                // a growing response has not settled: no overshoot figure
                assert_eq!(p.3, "", "{fps} fps: {p:?}");
            }
        }
    }
}
