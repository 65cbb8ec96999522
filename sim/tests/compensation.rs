//! Delay compensation against analytic expectations: a matched Smith predictor's step response
//! is the undelayed loop's shifted by the delay; a constant-velocity target is followed with
//! zero steady lag by the predictors with velocity feedforward.

use sim::engine::{FrameRecord, Loop, Observer, StepRecord};
use sim::scenario::{Override, Scenario};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::Path;

fn load(path: &str, sets: &[&str]) -> Scenario {
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    Scenario::load(&path, &overrides).unwrap()
}

#[derive(Default)]
struct Keep(Vec<StepRecord>);

impl Observer for Keep {
    fn step(&mut self, r: &StepRecord) -> Result<(), SimError> {
        self.0.push(*r);
        Ok(())
    }
    fn frame(&mut self, _: &FrameRecord, _: &dyn MeasurementSource) -> Result<(), SimError> {
        Ok(())
    }
}

fn run(sc: &Scenario) -> Vec<StepRecord> {
    let lp = Loop::with_observer(sc.clone(), sim::make_source(sc).unwrap(), Keep::default());
    let steps = lp.unwrap().run().unwrap().1 .0;
    assert_eq!(steps.len() as u64, sc.steps() + 1, "every step logged");
    steps
}

/// The paper's step, the target far away (no parallax between the eyes), no pixel noise.
const FAR: &[&str] = &[
    "object.trajectory.distance_m=10000",
    "camera.pixel_noise_px=0",
    "duration_s=18",
];

#[test]
fn matched_smith_step_is_the_undelayed_step_shifted_by_the_delay() {
    // 0.4 s = 10 frames at 25 fps: the arrivals fall on the frame grid of the undelayed loop.
    // 1.5 s (beyond the uncompensated limit of 0.97 s): the same shape.
    for (tau, shift) in [("0.4", 400usize), ("1.5", 1500)] {
        let mut sets = FAR.to_vec();
        let t = format!("latency.tau_s={tau}");
        sets.push(&t);
        let smith = run(&load("scenarios/paper_smith.toml", &sets));
        let mut plain = FAR.to_vec();
        plain.push("latency.tau_s=0");
        let undelayed = run(&load("scenarios/paper_step.toml", &plain));
        // nothing moves before the first arrival
        assert!(smith[..shift].iter().all(|r| r.pan_rad == 0.0));
        let mut worst = 0.0f64;
        for (n, r) in smith.iter().enumerate().skip(shift) {
            worst = worst.max((r.pan_rad - undelayed[n - shift].pan_rad).abs());
        }
        // the undelayed loop settles at half the 10 deg step
        let last = undelayed[undelayed.len() - 1 - shift].pan_rad;
        assert!((last - 5f64.to_radians()).abs() < 1e-3, "{last}");
        // the model is the axis loop discretised exactly (ZOH), the axis is integrated by RK4
        // at 1 ms: they agree to ~1e-12; the far target leaves a parallax of ~1e-9 rad
        assert!(worst < 1e-7, "tau {tau}: worst deviation {worst} rad");
    }
}

/// A model delay given as a number (`assumed_delay_s`) equal to the measurements' own is the
/// matched model: the same run, bit for bit, at 0.4 s (whole physics steps) and at 0.4005 s
/// (rounded up to 401 steps, as the delay line rounds the latency).
#[test]
fn a_smith_model_delay_given_as_the_true_one_is_the_matched_model() {
    for tau in ["0.4", "0.4005"] {
        let t = format!("latency.tau_s={tau}");
        let d = format!("outer.params.assumed_delay_s={tau}");
        let mut sets = FAR.to_vec();
        sets.extend([t.as_str(), "duration_s=6"]);
        let matched = run(&load("scenarios/paper_smith.toml", &sets));
        sets.push(&d);
        let assumed = run(&load("scenarios/paper_smith.toml", &sets));
        assert!(
            matched.iter().any(|r| r.pan_rad > 0.01),
            "tau {tau}: nothing moved"
        );
        let pan = |r: &[StepRecord]| r.iter().map(|r| r.pan_rad.to_bits()).collect::<Vec<_>>();
        assert_eq!(pan(&matched), pan(&assumed), "tau {tau}");
    }
}

#[test]
fn uncompensated_loop_at_that_delay_is_unstable() {
    // the same 1.5 s without the Smith predictor: the paper law diverges (a sanity check that
    // the test above is not trivially satisfied)
    let mut sets = FAR.to_vec();
    sets.push("latency.tau_s=1.5");
    sets.push("outer.law=paper");
    sets.push("duration_s=40");
    let steps = run(&load("scenarios/paper_smith.toml", &{
        let mut s = sets.clone();
        s.push("outer.params={}");
        s
    }));
    let late = steps[steps.len() - 5000..]
        .iter()
        .map(|r| r.pan_rad.abs())
        .fold(0.0, f64::max);
    // twice the 10 deg step and growing
    assert!(late > 0.35, "late swing {late} rad");
}

/// A target circling the head at its own height, far away, starting at its right (pan 90
/// deg, where the head starts): its bearing is a ramp of 2 pi / 30 s = 12 deg/s (within the
/// pan range for the 18 s run).
const RAMP: &[&str] = &[
    "object.trajectory.centre_m=[0, 0, 1.2]",
    "object.trajectory.radius_m=200",
    "object.trajectory.period_s=30",
    "axes.pan.initial=90",
    "camera.pixel_noise_px=0",
    "latency.kind=fixed",
    "latency.tau_s=0.2",
    "latency.processing=pipelined",
    "outer.zoom.mode=off",
    "duration_s=18",
];

fn steady_lag(extra: &[&str]) -> f64 {
    let mut sets = RAMP.to_vec();
    sets.extend_from_slice(extra);
    let steps = run(&load("scenarios/evi_d70_circle.toml", &sets));
    steps[steps.len() - 3000..]
        .iter()
        .map(|r| r.gaze_error_rad)
        .fold(0.0, f64::max)
}

#[test]
fn constant_velocity_target_is_followed_with_zero_steady_lag() {
    let none = steady_lag(&[]);
    // look_at kp 0.6 at 0.2 s: the lag is several degrees
    // (the pi law's integral starts at zero, not at the initial pan: it converges later)
    assert!(none > 1e-2, "without prediction {none} rad");
    for kind in [
        &["outer.predictor.kind=kalman"][..],
        &["outer.predictor.kind=alpha_beta"][..],
        &[
            "outer.predictor.kind=kalman",
            "outer.law=pi",
            "outer.ki_per_s=2",
        ][..],
    ] {
        let lag = steady_lag(kind);
        // exact in the linear loop; what is left is the estimate's convergence and the
        // axis integration (RK4 at 1 ms)
        assert!(
            lag < 1e-5,
            "{kind:?}: steady gaze error {lag} rad (without {none})"
        );
    }
    // without the velocity lead the head lags v T / kp: the axis loop's ramp lag v T
    // (T = Tc / (Kc Km) = 0.075 s) seen through look_at's gain kp = 0.6
    let no_lead = steady_lag(&["outer.predictor.kind=kalman", "outer.predictor.lead_s=0"]);
    let want = 2.0 * std::f64::consts::PI / 30.0 * 0.3 / 4.0 / 0.6;
    assert!((no_lead - want).abs() < 0.02 * want, "{no_lead} vs {want}");
}

#[test]
fn predictor_and_smith_keys_are_validated_with_the_file_and_line() {
    use sim::scenario::ScenarioSource;
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/evi_d70_circle_predict.toml"),
    )
    .unwrap();
    let path = Path::new("x.toml");
    let check = |text: String, key: &str, words: &str| {
        let e = ScenarioSource::parse(path, text)
            .and_then(|s| s.build(&[]))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(words), "{e}");
        assert!(e.contains("x.toml:"), "no line: {e}");
    };
    check(
        base.replace("kind = \"kalman\"", "kind = \"kalman\"\nalpha = 0.3"),
        "outer.predictor.alpha",
        "does not apply",
    );
    check(
        base.replace("horizon = \"latency\"", "horizon = \"soon\""),
        "outer.predictor.horizon",
        "latency",
    );
    check(
        base.replace("law = \"look_at\"", "law = \"paper\""),
        "outer.predictor.kind",
        "look_at",
    );
    let smith = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_smith.toml"),
    )
    .unwrap();
    check(
        smith.replace("model_gain_factor = 1.0", "model_gain_factor = -1.0"),
        "outer.params.model_gain_factor",
        "> 0",
    );
    check(
        smith.replace("model_gain_factor = 1.0", "model_gain = 1.0"),
        "outer.params",
        "model_gain",
    );
}
