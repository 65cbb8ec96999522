//! The paper's loop (`scenarios/paper_step.toml`) with a 1 kHz ideal camera, near the
//! continuous limit, against python-control (`tools/make_analysis_fixtures.py` writes
//! `tests/fixtures/paper_step.json`; an order-10 Pade delay on a 1 ms grid).

mod common;
use common::*;

#[test]
fn step_metrics_match_python_control() {
    let fixture: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/fixtures/paper_step.json")).unwrap(),
    )
    .unwrap();
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for case in cases {
        let tau = case["tau_s"].as_f64().unwrap();
        let out = out_dir(&format!("paper_step_{tau}"));
        let s = run_json(
            "scenarios/paper_step.toml",
            &out,
            &[
                "camera.frame_rate_hz=1000".into(),
                format!("latency.tau_s={tau}"),
                "duration_s=60".into(),
            ],
        );
        let overshoot = s["overshoot_pct"].as_f64().unwrap();
        let settling = s["settling_time_s"].as_f64().unwrap();
        let final_fraction = s["final_value_fraction"].as_f64().unwrap();
        let want_overshoot = case["overshoot_pct"].as_f64().unwrap();
        // The reference loop e^{-s tau} kp Gcl / (1 + e^{-s tau} kp Gcl) starts moving at tau;
        // avsim counts settling from the first measurement's arrival, i.e. from tau.
        let want_settling = case["settling_time_s"].as_f64().unwrap() - tau;
        let want_final = case["final_value"].as_f64().unwrap();
        // Tolerances: the simulator samples the camera every 1 ms and delivers on the 1 ms
        // step grid, python-control samples its Pade-10 response on a 1 ms grid too: the
        // overshoot then agrees to ~0.1 points and settling to a couple of grid steps; the
        // issue's acceptance bounds are 0.5 points and 0.05 s.
        assert!(
            (overshoot - want_overshoot).abs() < 0.5,
            "tau {tau}: overshoot {overshoot} vs {want_overshoot}"
        );
        assert!(
            (settling - want_settling).abs() < 0.05,
            "tau {tau}: settling {settling} vs {want_settling}"
        );
        assert!(
            (final_fraction - want_final).abs() < 1e-3,
            "tau {tau}: final value {final_fraction} of the step vs {want_final}"
        );
        assert_eq!(s["stable"], true);
    }
}
