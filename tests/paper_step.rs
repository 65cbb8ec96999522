//! The paper's loop (`scenarios/paper_step.toml`) with a 1 kHz ideal camera, near the
//! continuous limit, against python-control (`tools/make_analysis_fixtures.py` writes
//! `tests/fixtures/paper_step.json`: the exact-delay step response by scipy's method of
//! steps, at tau and tau + 1 ms, on a 1 ms grid).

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
        // The reference: the exact-delay response (scipy method of steps, step_info on a 1 ms
        // grid). The simulator captures every 1 ms physics step and holds each setpoint until
        // the next arrival, which adds between 0 and one step (1 ms) of delay; so its metrics
        // must lie between the references at tau and at tau + 1 ms (`exact_delay_plus_1ms`).
        // Overshoot: that interval (0.05-0.1 points wide) widened by 0.005 points (the peak
        // of a 1 ms grid: the curvature w^2 y dt^2 / 2 ~ 1e-6 of the step, plus RK4 error).
        // Settling: from the first arrival (at tau), the interval widened by 2 ms (each side's
        // 1 ms grid). The acceptance bounds were 0.5 points and 0.05 s; achieved
        // (2026-12): 0.03-0.05 points and 0-7 ms from the tau reference, inside the interval.
        let (lo, hi) = (&case["exact_delay"], &case["exact_delay_plus_1ms"]);
        let between = |x: f64, a: f64, b: f64, pad: f64| x >= a.min(b) - pad && x <= a.max(b) + pad;
        let (os_lo, os_hi) = (
            lo["overshoot_pct"].as_f64().unwrap(),
            hi["overshoot_pct"].as_f64().unwrap(),
        );
        assert!(
            between(overshoot, os_lo, os_hi, 0.005),
            "tau {tau}: overshoot {overshoot} not in [{os_lo}, {os_hi}]"
        );
        // avsim counts settling from the first measurement's arrival, i.e. from tau.
        let (ts_lo, ts_hi) = (
            lo["settling_time_s"].as_f64().unwrap() - tau,
            hi["settling_time_s"].as_f64().unwrap() - tau,
        );
        assert!(
            between(settling, ts_lo, ts_hi, 0.002),
            "tau {tau}: settling {settling} not in [{ts_lo}, {ts_hi}]"
        );
        // The final value is the DC gain kp Gcl(0) / (1 + kp Gcl(0)) = 0.5 exactly; after 60 s
        // the slowest case (tau 0.6 s) entered the 2 % band at 17.6 s, and its envelope decays
        // by ~50x per 17 s (e^{-0.23 t}), so 43 s later < 2e-2 * e^{-0.23 * 43} = 1e-6 of the
        // step is left; 1e-5 leaves room for the envelope's irregular decay.
        let want_final = case["final_value"].as_f64().unwrap();
        assert!(
            (final_fraction - want_final).abs() < 1e-5,
            "tau {tau}: final value {final_fraction} of the step vs {want_final}"
        );
        assert_eq!(s["stable"], true);
    }
}
