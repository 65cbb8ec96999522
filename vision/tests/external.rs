//! The `external` stage against the example child in `examples/external_child.py` (needs
//! `python3` on the PATH, like the example itself).
//!
//! Timeouts with a wide margin: a child that is meant to answer gets 30 s a frame and 60 s
//! for its hello (`with_margins`), so a slow or busy machine only makes a test slower; a
//! timeout that is meant to fire (a child sleeping for a minute) is 1 to 2 s, and elapsed
//! times are bounded only loosely (it fired, it did not wait for the child's sleep).

mod common;

use common::{camera, specs};
use std::time::Instant;
use vision::pipeline::{Pipeline, PipelineError};
use vision::registry::Registry;
use vision::stage::{LostReason, StageError};
use vision::stages::external::ExternalError;

const FAILED: LostReason = LostReason::Plugin {
    stage: "external",
    failed: true,
};
const FOUND_NOTHING: LostReason = LostReason::Plugin {
    stage: "external",
    failed: false,
};
use vision::synth::SynthScene;

const W: u32 = 64;
const H: u32 = 48;

fn child() -> String {
    format!(
        "{}/../examples/external_child.py",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// `extra` with the wide default timeouts for the ones it does not set.
fn with_margins(extra: &str) -> String {
    let mut text = extra.to_string();
    for (key, value) in [("timeout_s", "30.0"), ("startup_timeout_s", "60.0")] {
        if !extra.lines().any(|l| l.starts_with(key)) {
            text.push_str(&format!("\n{key} = {value}"));
        }
    }
    text
}

fn pipeline(args: &[&str], extra: &str) -> Pipeline {
    let mut cmd = vec!["python3".to_string(), child()];
    cmd.extend(args.iter().map(|s| s.to_string()));
    let text = format!(
        "[[stages]]\nkind = \"external\"\ncommand = {}\n{}\n",
        serde_json::to_string(&cmd).unwrap(),
        with_margins(extra)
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
    assert_eq!(p.process(&empty, None).unwrap().lost, Some(FOUND_NOTHING));
}

fn external_error(e: PipelineError) -> ExternalError {
    match e {
        PipelineError::Stage { source, .. } => match *source {
            StageError::Plugin(e) => match e.downcast::<ExternalError>() {
                Ok(e) => *e,
                Err(other) => panic!("not an external error: {other}"),
            },
        },
        other => panic!("not a stage error: {other}"),
    }
}

#[test]
fn a_hanging_child_times_out_and_is_killed() {
    // 2 s to answer frame 0 (a 64x48 pair), then frame 1 hangs.
    let mut p = pipeline(&["--hang-at", "1"], "timeout_s = 2.0");
    assert!(p.process(&ball(), None).unwrap().measurement.is_some());
    let t = Instant::now();
    let e = external_error(p.process(&ball(), None).unwrap_err());
    // Waited for the timeout, not for ever (the child hangs for good).
    let took = t.elapsed().as_secs_f64();
    assert!((2.0..120.0).contains(&took), "did not hang: {took} s");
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
        "timeout_s = 2.0\non_failure = \"lost\"",
    );
    assert!(p.process(&ball(), None).unwrap().measurement.is_some());
    for _ in 0..2 {
        let rep = p.process(&ball(), None).unwrap();
        assert_eq!(rep.lost, Some(FAILED));
    }
    // A child that never starts is an error at the first frame, or lost frames.
    let mut p = pipeline(&["--protocol", "7"], "");
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(e.to_string().contains("protocol 7"), "{e}");
    let text = "[[stages]]\nkind = \"external\"\ncommand = [\"/nonexistent/avsim-child\"]\non_failure = \"lost\"\n";
    let mut p = Pipeline::build(&specs(text), &Registry::builtin(), camera(W, H)).unwrap();
    assert_eq!(p.process(&ball(), None).unwrap().lost, Some(FAILED));
}

// ---- Faults of a misbehaving child (issue 15): each has the behaviour documented in
// docs/external_protocol.md. The children are small Python scripts written here.

/// Writes a child program: `body` runs after the preamble, which has `header` (the parsed
/// header line), `hello()`, `frame()` (reads one frame line and its bytes, returns the line
/// or None at the end) and `answer(obj)`.
fn child_script(name: &str, body: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("external_children");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.py"));
    let text = format!(
        r#"import json, sys, time
inp = sys.stdin.buffer
out = sys.stdout
def hello():
    out.write(json.dumps({{"avsim_protocol": 1}}) + "\n"); out.flush()
def frame():
    line = inp.readline()
    if not line:
        return None
    f = json.loads(line)
    n = f["bytes"]
    while n > 0:
        c = inp.read(n)
        if not c:
            return None
        n -= len(c)
    return f
def answer(obj):
    out.write(json.dumps(obj) + "\n"); out.flush()
header = json.loads(inp.readline())
{body}
"#
    );
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

fn script_pipeline(name: &str, body: &str, extra: &str) -> Pipeline {
    let cmd = vec!["python3".to_string(), child_script(name, body)];
    let text = format!(
        "[[stages]]\nkind = \"external\"\ncommand = {}\n{}\n",
        serde_json::to_string(&cmd).unwrap(),
        with_margins(extra)
    );
    Pipeline::build(&specs(&text), &Registry::builtin(), camera(W, H)).unwrap()
}

fn bad_answer(e: &ExternalError) -> (&str, &str) {
    match e {
        ExternalError::BadAnswer { line, message, .. } => (line, message),
        other => panic!("not a bad answer: {other}"),
    }
}

#[test]
fn a_child_flooding_stdout_before_its_hello_is_refused_after_one_bounded_line() {
    // 100 MB without a newline: read no further than the line limit, then killed.
    let mut p = script_pipeline(
        "flood_no_newline",
        "out.write('x' * 100_000_000); out.flush(); time.sleep(30)",
        "startup_timeout_s = 20",
    );
    // A bad answer, not a timeout: the stage stopped reading at the line limit.
    let e = external_error(p.process(&ball(), None).unwrap_err());
    let (line, message) = bad_answer(&e);
    assert!(message.contains("longer than 65536 bytes"), "{e}");
    assert!(line.len() <= 200 && line.starts_with("xxx"), "{line}");
    assert!(e.to_string().contains("to the header"), "{e}");
}

#[test]
fn a_child_that_never_reads_its_input_is_stopped_within_two_frames_of_queue() {
    // Answers every frame at once without reading a byte: its stdin pipe fills, and the
    // stage refuses to queue more than one frame behind the one being written.
    let mut p = script_pipeline(
        "never_reads",
        "hello()\nwhile True:\n    answer({'found': False})\n    time.sleep(0.001)",
        "",
    );
    let mut error = None;
    for _ in 0..40 {
        match p.process(&ball(), None) {
            Ok(rep) => assert_eq!(rep.lost, Some(FOUND_NOTHING)),
            Err(e) => {
                error = Some(external_error(e));
                break;
            }
        }
    }
    let e = error.expect("a child that never reads is stopped");
    assert!(matches!(e, ExternalError::NotReading { .. }), "{e}");
    assert!(e.to_string().contains("not reading its input"), "{e}");
}

#[test]
fn answers_outside_the_documented_ranges_are_errors_or_lost_frames() {
    for (name, obj, what) in [
        (
            "far_left",
            "{'found': True, 'left_px': [1e308, 20.0]}",
            "`left_px`",
        ),
        (
            "far_right",
            "{'found': True, 'left_px': [30.0, 20.0], 'right_px': [30.0, -1e6]}",
            "`right_px`",
        ),
        (
            "huge_radius",
            "{'found': True, 'left_px': [30.0, 20.0], 'radius_px': 1e300}",
            "`radius_px`",
        ),
        (
            "bad_confidence",
            "{'found': True, 'left_px': [30.0, 20.0], 'confidence': 7}",
            "`confidence`",
        ),
        ("no_left", "{'found': True}", "needs `left_px"),
    ] {
        let body = format!("hello()\nwhile frame() is not None:\n    answer({obj})");
        let mut p = script_pipeline(name, &body, "");
        let e = external_error(p.process(&ball(), None).unwrap_err());
        let (_, message) = bad_answer(&e);
        assert!(message.contains(what), "{name}: {e}");
        // With on_failure = "lost" the same answer is a lost frame, every time.
        let mut p = script_pipeline(name, &body, "on_failure = \"lost\"");
        for _ in 0..2 {
            assert_eq!(
                p.process(&ball(), None).unwrap().lost,
                Some(FAILED),
                "{name}"
            );
        }
    }
    // The edge of the range is accepted: a centre one image width left of the image.
    let body = "hello()\nwhile frame() is not None:\n    answer({'found': True, 'left_px': [-64.0, 96.0]})";
    let mut p = script_pipeline("edge", body, "");
    let m = p.process(&ball(), None).unwrap().measurement.unwrap();
    assert_eq!((m.left_px.x, m.left_px.y), (-64.0, 96.0));
}

#[test]
fn answers_that_lie_about_the_protocol_are_errors_quoting_the_line() {
    let cases = [
        (
            "bad_json",
            "hello()\nframe()\nout.write('{found: yes\\n'); out.flush()\ntime.sleep(5)",
            "{found: yes",
            "key must be a string",
        ),
        (
            "unknown_key",
            "hello()\nframe()\nanswer({'found': False, 'colour': 'red'})\ntime.sleep(5)",
            "colour",
            "unknown field `colour`",
        ),
        (
            "bad_hello",
            "out.write('hello avsim\\n'); out.flush()\ntime.sleep(5)",
            "hello avsim",
            "expected {\"avsim_protocol\": 1}",
        ),
    ];
    for (name, body, quoted, why) in cases {
        let mut p = script_pipeline(name, body, "");
        let e = external_error(p.process(&ball(), None).unwrap_err());
        let (line, message) = bad_answer(&e);
        assert!(line.contains(quoted), "{name}: {e}");
        assert!(message.contains(why), "{name}: {e}");
    }
}

#[test]
fn no_hello_in_time_is_a_timeout_and_the_child_is_killed() {
    let mut p = script_pipeline("no_hello", "time.sleep(60)", "startup_timeout_s = 1.0");
    let t = Instant::now();
    let e = external_error(p.process(&ball(), None).unwrap_err());
    // the timeout, not the child's minute
    let took = t.elapsed().as_secs_f64();
    assert!((1.0..50.0).contains(&took), "{took} s");
    match &e {
        ExternalError::Timeout { when, .. } => assert_eq!(when, "to the header"),
        other => panic!("not a timeout: {other}"),
    }
    // With "lost": a lost frame, and the next frame starts a new child (which again fails).
    let mut p = script_pipeline(
        "no_hello",
        "time.sleep(60)",
        "startup_timeout_s = 1.0\non_failure = \"lost\"",
    );
    for _ in 0..2 {
        assert_eq!(p.process(&ball(), None).unwrap().lost, Some(FAILED));
    }
}

#[test]
fn a_crash_with_on_failure_lost_loses_that_frame_and_the_restarted_child_answers() {
    // Crashes at its first frame only when a marker file does not exist yet: the restarted
    // child (a new process) finds the marker and measures normally.
    let marker = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("crash_once.marker");
    let _ = std::fs::remove_file(&marker);
    let body = format!(
        "import os\nhello()\nm = {:?}\nwhile frame() is not None:\n    if not os.path.exists(m):\n        open(m, 'w').close()\n        sys.stderr.write('boom\\n'); sys.exit(5)\n    answer({{'found': True, 'left_px': [30.25, 20.5], 'right_px': [25.25, 20.5]}})",
        marker.to_string_lossy()
    );
    let mut p = script_pipeline("crash_once", &body, "on_failure = \"lost\"");
    assert_eq!(p.process(&ball(), None).unwrap().lost, Some(FAILED));
    let m = p
        .process(&ball(), None)
        .unwrap()
        .measurement
        .expect("restarted");
    assert_eq!(m.left_px.x, 30.25);
    assert_eq!(m.disparity_px, Some(5.0));
    // With "error" the crash is an error naming the exit status and the stderr.
    let _ = std::fs::remove_file(&marker);
    let mut p = script_pipeline("crash_once", &body, "");
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(matches!(e, ExternalError::Exited { .. }), "{e}");
    assert!(
        e.to_string().contains("boom") && e.to_string().contains('5'),
        "{e}"
    );
}

#[test]
fn a_child_flooding_stderr_without_newlines_keeps_only_a_bounded_tail() {
    let mut p = script_pipeline(
        "stderr_flood",
        "sys.stderr.write('e' * 50_000_000); sys.stderr.write('\\nlast words\\n'); sys.stderr.flush()\nsys.exit(4)",
        "startup_timeout_s = 20",
    );
    let e = external_error(p.process(&ball(), None).unwrap_err());
    let msg = e.to_string();
    assert!(msg.contains("last words"), "{}", &msg[..msg.len().min(300)]);
    assert!(msg.len() < 5_000, "{} bytes", msg.len());
}

/// A child body that first writes its process id to `name.pid` (in the test's temporary
/// directory); returns the body and the pid file.
fn with_pid_file(name: &str, body: &str) -> (String, std::path::PathBuf) {
    let pid_file = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.pid"));
    let _ = std::fs::remove_file(&pid_file);
    let body = format!(
        "import os\nopen({:?}, 'w').write(str(os.getpid()))\n{body}",
        pid_file.to_string_lossy()
    );
    (body, pid_file)
}

/// Whether the process of the pid in `pid_file` still exists (a reaped child does not).
fn alive(pid_file: &std::path::Path) -> bool {
    let pid = std::fs::read_to_string(pid_file).unwrap();
    std::path::Path::new(&format!("/proc/{}", pid.trim())).exists()
}

#[test]
fn a_failed_child_is_stopped_even_if_it_ignores_its_input_closing() {
    // Answers its first frame with garbage, then sleeps without reading: closing its stdin
    // does not end it, so the stage must kill it, and the frame is lost as a failure.
    let (body, pid_file) = with_pid_file(
        "garbage_then_sleep",
        "hello()\nframe()\nout.write('garbage\\n'); out.flush()\ntime.sleep(60)",
    );
    let mut p = script_pipeline("garbage_then_sleep", &body, "on_failure = \"lost\"");
    let rep = p.process(&ball(), None).unwrap();
    assert_eq!(rep.lost, Some(FAILED));
    assert_eq!(
        FAILED.describe(),
        "external stage failed (on_failure = \"lost\")"
    );
    assert!(!alive(&pid_file), "the failed child is still running");
}

#[test]
fn dropping_the_stage_stops_its_child() {
    let (body, pid_file) = with_pid_file(
        "answer_then_sleep",
        "hello()\nframe()\nanswer({'found': False})\ntime.sleep(60)",
    );
    let mut p = script_pipeline("answer_then_sleep", &body, "");
    assert_eq!(p.process(&ball(), None).unwrap().lost, Some(FOUND_NOTHING));
    assert!(alive(&pid_file));
    let t = Instant::now();
    drop(p);
    assert!(!alive(&pid_file), "the child outlived its stage");
    // killed after its grace period, not waited for (it sleeps a minute)
    assert!(t.elapsed().as_secs_f64() < 50.0, "{:?}", t.elapsed());
}

#[test]
fn a_child_that_closes_its_output_is_given_the_timeout_to_exit_then_killed() {
    // Closes stdout, exits 3 after 0.2 s: within the 30 s timeout, so its own status is told.
    let mut p = script_pipeline(
        "close_then_exit",
        "import os\nhello()\nframe()\nos.close(1)\ntime.sleep(0.2)\nsys.exit(3)",
        "",
    );
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(matches!(e, ExternalError::Exited { .. }), "{e}");
    assert!(e.to_string().contains("exit status: 3"), "{e}");
    // Closes stdout and keeps running: killed after the timeout.
    let mut p = script_pipeline(
        "close_then_sleep",
        "import os\nhello()\nframe()\nos.close(1)\ntime.sleep(60)",
        "timeout_s = 1.0",
    );
    let t = Instant::now();
    let e = external_error(p.process(&ball(), None).unwrap_err());
    assert!(
        e.to_string().contains("closed its output and was killed"),
        "{e}"
    );
    // the timeout, not the child's minute
    let took = t.elapsed().as_secs_f64();
    assert!((1.0..50.0).contains(&took), "{took} s");
}

#[test]
fn an_error_names_the_command_and_keeps_the_last_twelve_stderr_lines() {
    let script = child_script(
        "chatty_crash",
        "for i in range(20):\n    sys.stderr.write(f'line {i}\\n')\nsys.stderr.flush()\nsys.exit(1)",
    );
    let text = format!(
        "[[stages]]\nkind = \"external\"\ncommand = [\"python3\", {script:?}]\n{}\n",
        with_margins("")
    );
    let mut p = Pipeline::build(&specs(&text), &Registry::builtin(), camera(W, H)).unwrap();
    let e = external_error(p.process(&ball(), None).unwrap_err());
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("`python3 {script}` exited")),
        "{msg}"
    );
    match e {
        ExternalError::Exited { stderr, .. } => {
            let want: Vec<String> = (8..20).map(|i| format!("line {i}")).collect();
            assert_eq!(stderr, want);
        }
        other => panic!("{other}"),
    }
}
