//! A stage kind written outside the vision crate (the `custom_stage` example), registered on
//! the scenario source and named by a scenario's `[[vision.stages]]` like a built-in kind.

#[path = "../../vision/examples/custom_stage.rs"]
#[allow(dead_code)]
mod custom_stage;

use sim::scenario::ScenarioSource;
use std::path::Path;
use std::sync::Arc;

/// A white ball before a dark, plain backdrop: its lit highlight is the brightest pixel. The
/// latency is fixed (not the stage's measured time), so the loop's behaviour asserted below
/// does not depend on the machine's load.
const SCENARIO: &str = r#"
duration_s = 3.0
seed = 5
[axes.pan]
kc = 4.0
tc_s = 0.3
km = 1.0
tm_s = 0.15
[axes.tilt]
kc = 4.0
tc_s = 0.3
km = 1.0
tm_s = 0.15
[axes.zoom]
kc = 2.0
tc_s = 0.5
km = 1.0
tm_s = 0.4
[outer]
law = "look_at"
kp = 0.6
[latency]
kind = "fixed"
tau_s = 0.021
[camera]
model = "rendered"
width_px = 320
height_px = 240
[scene.target]
colour = [255, 255, 255]
[scene.background]
kind = "plain"
colour = [20, 20, 20]
[scene.sensor]
noise_sigma = 0.0
[object]
radius_m = 0.2
trajectory = { kind = "static", pan_deg = 8.0, tilt_deg = 3.0, distance_m = 5.0 }
[[vision.stages]]
kind = "brightest_pixel"
min_level = 600
"#;

#[test]
fn a_scenario_uses_a_stage_registered_outside_the_crate() {
    let path = Path::new("custom_stage.toml");
    // Without the registration the kind is unknown, and the error lists the known kinds.
    let plain = ScenarioSource::parse(path, SCENARIO.to_string()).unwrap();
    let err = plain.build(&[]).unwrap_err().to_string();
    assert!(
        err.contains("vision.stages[0].kind") && err.contains("brightest_pixel"),
        "{err}"
    );
    assert!(err.contains("segment"), "known kinds listed: {err}");

    let source = ScenarioSource::parse(path, SCENARIO.to_string())
        .unwrap()
        .with_stage_registry(Arc::new(custom_stage::registry()));
    let scenario = source.build(&[]).expect("the registered kind is accepted");
    let camera = sim::make_source(&scenario).unwrap();
    let (outcome, ()) = sim::engine::run(&scenario, camera, ()).unwrap();
    let summary = sim::metrics::summarize(&scenario, &outcome);
    assert_eq!(summary.frames_lost, 0);
    // The highlight sits up-left of the ball's centre (light from above): within a ball radius.
    let ball_deg = (0.2f64 / 5.0).atan().to_degrees();
    assert!(
        summary.final_error_deg < ball_deg,
        "final error {} deg",
        summary.final_error_deg
    );
}
