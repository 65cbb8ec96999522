//! `avsim analyze` answers in bounded time (issue #25): the loops, frame rates and delays that
//! made the lifted eigen-solve grow with the fourth power of the frames, and the Smith
//! predictor's long delays. The time bounds are generous (10 s for what takes well under
//! 1 s on a 2-core machine, BENCHMARKS.md "Analysis in bounded time") so a loaded machine
//! does not fail them; what they catch is a return of the growth with the frames (minutes).

mod common;
use common::*;
use std::time::{Duration, Instant};

const GENEROUS: Duration = Duration::from_secs(10);

fn timed_json(args: &[&str]) -> serde_json::Value {
    let start = Instant::now();
    let o = avsim(args);
    let took = start.elapsed();
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
    assert!(took < GENEROUS, "avsim {args:?} took {took:?}");
    serde_json::from_slice(&o.stdout).expect("--json prints JSON")
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

/// The slow pan axis of the issue (delay margin 14.75 s, 369 frames at 25 fps): the lifted
/// matrix had 373 states at every scanned delay.
#[test]
fn a_slow_axis_with_a_delay_margin_of_hundreds_of_frames_analyses_quickly() {
    for (kp, margin) in [("1.3667342046467066", 14.751), ("3", 3.6842)] {
        let set = format!("outer.kp={kp}");
        let j = timed_json(&[
            "analyze",
            "scenarios/paper_step.toml",
            "--axis",
            "pan",
            "--delay",
            "1.1075",
            "--set",
            "axes.pan.kc=0.2152088800906217",
            "--set",
            "axes.pan.km=1.1268165789038778",
            "--set",
            "axes.pan.tc_s=1.2296154814242413",
            "--set",
            "axes.pan.tm_s=0.6439430855867401",
            "--set",
            &set,
            "--json",
        ]);
        let cont = f(&j, "delay_margin_s");
        let sampled = f(&j, "sampled_delay_margin_s");
        assert!((cont - margin).abs() < 1e-3, "kp {kp}: {cont}");
        // the hold costs about half a frame (0.02 s at 25 fps) of the continuous limit
        let lost = cont - sampled;
        assert!((0.0..0.04).contains(&lost), "kp {kp}: {cont} vs {sampled}");
        assert_eq!(j["points"][0]["sampled_stable"], true);
    }
}

/// The frame rate no longer multiplies the work: the sampled limit converges on the
/// continuous one from below, half a frame at a time.
#[test]
fn fast_frame_rates_analyse_quickly_and_converge_on_the_continuous_limit() {
    let mut previous = 0.0;
    for fps in [25.0, 100.0, 200.0, 1000.0] {
        let set = format!("camera.frame_rate_hz={fps}");
        let j = timed_json(&[
            "analyze",
            "scenarios/paper_jitter.toml",
            "--set",
            &set,
            "--json",
        ]);
        let cont = f(&j, "delay_margin_s");
        let piped = f(&j, "pipelined_sampled_delay_margin_s");
        let lost = cont - piped;
        assert!(
            lost > 0.0 && lost < 1.0 / fps,
            "{fps} fps: {cont} vs {piped}"
        );
        assert!(piped > previous, "{fps} fps: {piped} after {previous}");
        previous = piped;
    }
}

/// A delay of a quarter of a million frames: the point's verdict and spectral radius come
/// from the count on circles (the lifted matrix would have 250,003 states).
#[test]
fn a_delay_of_many_frames_has_a_verdict_and_a_spectral_radius() {
    let j = timed_json(&[
        "analyze",
        "scenarios/paper_step.toml",
        "--delay",
        "10000",
        "--json",
    ]);
    let p = &j["points"][0];
    assert_eq!(p["sampled_stable"], false);
    let rho = f(p, "sampled_spectral_radius");
    assert!(rho > 1.0 && rho < 1.0 + 1e-5, "{rho}");
}

/// The Smith predictor's analysis resolves its model delay's ripple: a delay it cannot
/// resolve within its grid limit is refused up front, naming the delay and what it takes.
#[test]
fn smith_delays_beyond_the_grid_limit_are_refused_up_front() {
    for args in [
        &["analyze", "scenarios/paper_smith.toml", "--delay", "10000"][..],
        &[
            "analyze",
            "scenarios/paper_smith.toml",
            "--pade-order",
            "20",
            "--delay",
            "9000",
        ][..],
    ] {
        let start = Instant::now();
        let o = avsim(args);
        assert!(start.elapsed() < GENEROUS, "{args:?}");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("delay 1") || e.contains("delay 9"), "{e}");
        assert!(e.contains("takes delays up to about"), "{e}");
    }
    // within the limit it answers, the mismatch region included
    let j = timed_json(&[
        "analyze",
        "scenarios/paper_smith.toml",
        "--delay",
        "50",
        "--json",
    ]);
    assert!(j["smith"]["mismatch"].as_array().unwrap().len() == 81);
}
