//! The `external` stage against the example child in `examples/external_child.py` (needs
//! `python3` on the PATH, like the example itself).

mod common;

use common::{camera, specs};
use std::time::Instant;
use vision::pipeline::{Pipeline, PipelineError};
use vision::registry::Registry;
use vision::stage::{LostReason, StageError};
use vision::stages::external::ExternalError;
use vision::synth::SynthScene;

const W: u32 = 64;
const H: u32 = 48;

fn child() -> String {
    format!(
        "{}/../examples/external_child.py",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn pipeline(args: &[&str], extra: &str) -> Pipeline {
    let mut cmd = vec!["python3".to_string(), child()];
    cmd.extend(args.iter().map(|s| s.to_string()));
    let text = format!(
        "[[stages]]\nkind = \"external\"\ncommand = {}\n{extra}\n",
        serde_json::to_string(&cmd).unwrap()
    );
    Pipeline::build(&specs(&text), &Registry::builtin(), camera(W, H)).unwrap()
}

fn ball() -> vision::frame::StereoFrame {
    let mut s = SynthScene::ball(W, H, [30.25, 20.5], 6.0, 5.0);
    s.noise = 0.0;
    s.textured = false;
    s.frame()
}

#[test]
fn the_example_child_measures_the_ball_and_its_time_is_the_stage_time() {
    let mut p = pipeline(&[], "");
    for _ in 0..3 {
        let rep = p.process(&ball(), None).unwrap();
        let m = rep.measurement.expect("found");
        assert!(
            (m.left_px.x - 30.25).abs() < 0.5 && (m.left_px.y - 20.5).abs() < 0.5,
            "{m:?}"
        );
        assert!((m.disparity_px.unwrap() - 5.0).abs() < 0.5);
        assert!(m.depth_m().unwrap() > 0.0);
        assert_eq!(rep.stage_times_s[0].0, "external");
        assert!(rep.stage_times_s[0].1 > 0.0 && rep.stage_times_s[0].1 <= rep.total_s);
    }
    let mut empty = ball();
    for px in empty.left.pixels_mut() {
        px.0 = [0, 0, 0];
    }
    assert_eq!(
        p.process(&empty, None).unwrap().lost,
        Some(LostReason::External)
    );
}

fn external_error(e: PipelineError) -> ExternalError {
    match e {
        PipelineError::Stage { source, .. } => match *source {
            StageError::External(e) => e,
            other => panic!("not an external error: {other}"),
        },
        other => panic!("not a stage error: {other}"),
    }
}

#[test]
fn a_hanging_child_times_out_and_is_killed() {
    let mut p = pipeline(&["--hang-at", "1"], "timeout_s = 0.3");
    assert!(p.process(&ball(), None).unwrap().measurement.is_some());
    let t = Instant::now();
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(
        t.elapsed().as_secs_f64() < 2.0,
        "did not hang: {:?}",
        t.elapsed()
    );
    assert!(matches!(e, ExternalError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains("killed"), "{e}");
}

#[test]
fn a_crashing_child_is_a_clear_error_with_its_stderr() {
    let mut p = pipeline(&["--crash-at", "0"], "");
    let e = external_error(p.process(&ball(), None).unwrap_err());
    let msg = e.to_string();
    assert!(matches!(e, ExternalError::Exited { .. }), "{msg}");
    assert!(msg.contains("crashing on purpose"), "{msg}");
}

#[test]
fn with_on_failure_lost_failures_are_lost_frames_and_the_child_restarts() {
    // Hangs from frame 1 on, in every restarted child too (frame numbers keep counting).
    let mut p = pipeline(
        &["--hang-at", "1"],
        "timeout_s = 0.2\non_failure = \"lost\"",
    );
    assert!(p.process(&ball(), None).unwrap().measurement.is_some());
    for _ in 0..2 {
        let rep = p.process(&ball(), None).unwrap();
        assert_eq!(rep.lost, Some(LostReason::External));
    }
    // A child that never starts is an error at the first frame, or lost frames.
    let mut p = pipeline(&["--protocol", "7"], "");
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(e.to_string().contains("protocol 7"), "{e}");
    let text = "[[stages]]\nkind = \"external\"\ncommand = [\"/nonexistent/avsim-child\"]\non_failure = \"lost\"\n";
    let mut p = Pipeline::build(&specs(text), &Registry::builtin(), camera(W, H)).unwrap();
    assert_eq!(
        p.process(&ball(), None).unwrap().lost,
        Some(LostReason::External)
    );
}
