//! `kind = "external"`: the measurement comes from a user's program, in any language, run as a
//! long-lived child process that speaks the line protocol of `docs/external_protocol.md`
//! (version [`PROTOCOL_VERSION`]): a JSON header line, then per frame a JSON line plus the raw
//! RGB bytes of the left and right images; the child answers each frame with one JSON line.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "external"
//! command = ["python3", "examples/external_child.py"]
//! timeout_s = 1.0            # per frame
//! startup_timeout_s = 10.0   # for the child's answer to the header
//! on_failure = "error"       # error | lost
//! ```
//!
//! Never a hung simulator: frames are written by a writer thread and answers read by a reader
//! thread, and the stage waits on a channel with `recv_timeout`. A child that does not answer
//! in time is killed. A crash, a timeout or a malformed answer is a [`StageError`] with the
//! child's last stderr lines, or (`on_failure = "lost"`) a lost frame, after which the child is
//! restarted at the next frame. The stage's wall-clock time (the pipeline's `L_k`) includes the
//! round trip, so the latency is measured exactly as for built-in stages.

use crate::camera::Intrinsics;
use crate::frame::StereoFrame;
use crate::measurement::Measurement;
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, LostReason, PipelineState, Stage, StageContext, StageError};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The kind's name, as a scenario writes it.
const KIND: &str = "external";

/// Version of the stdin/stdout protocol this crate speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// Lines of the child's stderr kept for error messages.
const STDERR_TAIL: usize = 12;

/// Longest line the child may write to stdout, bytes (a hello or an answer is ~100); a longer
/// one is a bad answer, read no further.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// Lines read ahead of the stage: a child that writes more lines than it is asked for is
/// blocked (its pipe fills) rather than queued in avsim's memory.
const LINE_QUEUE: usize = 16;

/// Longest stderr line kept, characters (the rest of the line is skipped).
const STDERR_LINE_CHARS: usize = 1000;

/// How far outside the image an answer's position may lie, in image sizes: `left_px` and
/// `right_px` must be in `[-W, 2 W] x [-H, 2 H]` (a target partly out of view can have its
/// centre outside the image; a position further out is a broken child).
pub const POSITION_MARGIN_IMAGES: f64 = 1.0;

/// What to do when the child fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFailure {
    /// The run stops with the error.
    #[default]
    Error,
    /// The frame counts as lost; the child is restarted for the next frame.
    Lost,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    command: Vec<String>,
    #[serde(default = "one")]
    timeout_s: f64,
    #[serde(default = "ten")]
    startup_timeout_s: f64,
    #[serde(default)]
    on_failure: OnFailure,
}

fn one() -> f64 {
    1.0
}
fn ten() -> f64 {
    10.0
}

/// Failures of the external program.
#[derive(Debug, thiserror::Error)]
pub enum ExternalError {
    #[error("cannot start `{command}`: {source}")]
    Spawn {
        command: String,
        #[source]
        source: std::io::Error,
    },
    #[error("`{command}` exited ({status}) {when}{}", stderr_note(.stderr))]
    Exited {
        command: String,
        status: String,
        when: String,
        stderr: Vec<String>,
    },
    #[error("`{command}` gave no answer {when} within {timeout_s} s; killed it{}", stderr_note(.stderr))]
    Timeout {
        command: String,
        when: String,
        timeout_s: f64,
        stderr: Vec<String>,
    },
    #[error("`{command}` answered {when} with `{line}`: {message}")]
    BadAnswer {
        command: String,
        when: String,
        line: String,
        message: String,
    },
    #[error("`{command}` speaks avsim protocol {got}; this avsim speaks {PROTOCOL_VERSION}")]
    Protocol { command: String, got: String },
    #[error(
        "`{command}` is not reading its input: frame {frame} could not be queued while an \
         earlier frame is still unwritten (a child must read each frame's bytes)"
    )]
    NotReading { command: String, frame: u64 },
}

impl From<ExternalError> for StageError {
    fn from(e: ExternalError) -> Self {
        StageError::Plugin(Box::new(e))
    }
}

fn stderr_note(lines: &[String]) -> String {
    if lines.is_empty() {
        String::new()
    } else {
        format!("; its stderr ended with:\n  {}", lines.join("\n  "))
    }
}

/// Header line sent once after start.
#[derive(Debug, Clone, Serialize)]
pub struct Header {
    pub avsim_protocol: u32,
    pub width: u32,
    pub height: u32,
    /// Focal length at zoom 1, pixels.
    pub focal_wide_px: f64,
    pub cx: f64,
    pub cy: f64,
    pub baseline_m: f64,
}

/// Line sent before each frame's bytes.
#[derive(Debug, Clone, Serialize)]
pub struct FrameLine {
    pub frame: u64,
    pub t_capture_s: f64,
    pub pan_rad: f64,
    pub tilt_rad: f64,
    pub zoom: f64,
    /// Bytes that follow this line: left then right image, RGB, row-major, no padding.
    pub bytes: usize,
}

/// The child's answer to a frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Answer {
    pub found: bool,
    #[serde(default)]
    pub left_px: Option<[f64; 2]>,
    #[serde(default)]
    pub right_px: Option<[f64; 2]>,
    #[serde(default)]
    pub radius_px: Option<f64>,
    #[serde(default)]
    pub confidence: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Hello {
    avsim_protocol: serde_json::Value,
}

enum FromChild {
    Line(String),
    /// A line longer than [`MAX_LINE_BYTES`]: its start, for the message.
    TooLong(String),
    Eof,
}

struct Running {
    child: Child,
    /// Holds at most one frame besides the one being written: a child that does not read
    /// cannot make avsim queue frames without end.
    to_writer: Option<SyncSender<Vec<u8>>>,
    recycled: Receiver<Vec<u8>>,
    lines: Receiver<FromChild>,
    stderr: Arc<Mutex<VecDeque<String>>>,
    /// Disconnected when the stderr reader has read to the end of the child's stderr.
    stderr_done: Receiver<()>,
}

impl Running {
    /// The stderr tail of a child that has ended (exited, or killed): first waits until the
    /// reader has read the child's stderr to its end, so that its last words are in it, but
    /// at most `bound` (a grandchild may hold the pipe open).
    fn stderr_tail_at_end(&self, bound: Duration) -> Vec<String> {
        let _ = self.stderr_done.recv_timeout(bound);
        // A poisoned lock only means a reader thread panicked; the lines are still usable.
        let g = self.stderr.lock().unwrap_or_else(|e| e.into_inner());
        g.iter().cloned().collect()
    }

    fn shutdown(mut self) {
        // Closing stdin asks a well-behaved child to exit; a short grace period, then kill.
        self.to_writer = None;
        for _ in 0..20 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The stage.
pub struct ExternalStage {
    command: Vec<String>,
    timeout: Duration,
    startup_timeout: Duration,
    on_failure: OnFailure,
    running: Option<Running>,
}

/// The kind.
pub struct External;

impl StageKind for External {
    fn name(&self) -> &'static str {
        KIND
    }
    fn summary(&self) -> &'static str {
        "a user's program (any language) as a child process: JSON line + raw RGB in, JSON line out"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        if p.command.is_empty() || p.command[0].is_empty() {
            return Err(StageParamError::new(
                "command",
                "must name a program: command = [\"python3\", \"my_tracker.py\"]",
            ));
        }
        for (field, v) in [
            ("timeout_s", p.timeout_s),
            ("startup_timeout_s", p.startup_timeout_s),
        ] {
            if !(v > 0.0 && v <= 3600.0) {
                return Err(StageParamError::new(
                    field,
                    format!("must be in (0, 3600] s, got {v}"),
                ));
            }
        }
        Ok(Box::new(ExternalStage::new(
            p.command,
            Duration::from_secs_f64(p.timeout_s),
            Duration::from_secs_f64(p.startup_timeout_s),
            p.on_failure,
        )))
    }
}

impl ExternalStage {
    pub fn new(
        command: Vec<String>,
        timeout: Duration,
        startup_timeout: Duration,
        on_failure: OnFailure,
    ) -> Self {
        Self {
            command,
            timeout,
            startup_timeout,
            on_failure,
            running: None,
        }
    }

    fn command_text(&self) -> String {
        self.command.join(" ")
    }

    fn spawn(&mut self, k: &Intrinsics, baseline_m: f64) -> Result<(), ExternalError> {
        let command = self.command_text();
        let mut child = Command::new(&self.command[0])
            .args(&self.command[1..])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| ExternalError::Spawn {
                command: command.clone(),
                source,
            })?;
        let (Some(stdin), Some(stdout), Some(stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            return Err(ExternalError::Spawn {
                command,
                source: std::io::Error::other("no pipes to the child"),
            });
        };
        let (line_tx, lines) = mpsc::sync_channel(LINE_QUEUE);
        std::thread::spawn(move || read_lines(stdout, line_tx));
        let tail = Arc::new(Mutex::new(VecDeque::new()));
        let tail2 = Arc::clone(&tail);
        let (done_tx, stderr_done) = mpsc::channel::<()>();
        std::thread::spawn(move || {
            read_stderr(stderr, tail2);
            drop(done_tx);
        });
        let (to_writer, writer_rx) = mpsc::sync_channel::<Vec<u8>>(1);
        let (recycle_tx, recycled) = mpsc::channel();
        std::thread::spawn(move || write_frames(stdin, writer_rx, recycle_tx));
        let header = Header {
            avsim_protocol: PROTOCOL_VERSION,
            width: k.width,
            height: k.height,
            focal_wide_px: k.focal_wide_px,
            cx: k.cx,
            cy: k.cy,
            baseline_m,
        };
        let mut line = serde_json::to_vec(&header).unwrap_or_default();
        line.push(b'\n');
        let mut running = Running {
            child,
            to_writer: Some(to_writer),
            recycled,
            lines,
            stderr: tail,
            stderr_done,
        };
        if let Some(tx) = &running.to_writer {
            // The queue is empty: this cannot block.
            let _ = tx.send(line);
        }
        let when = "to the header";
        let reply = match wait_line(&mut running, self.startup_timeout, &command, when) {
            Ok(l) => l,
            Err(e) => {
                running.shutdown();
                return Err(e);
            }
        };
        let hello: Result<Hello, _> = serde_json::from_str(&reply);
        let result = match hello {
            Ok(h) if h.avsim_protocol == serde_json::json!(PROTOCOL_VERSION) => Ok(()),
            Ok(h) => Err(ExternalError::Protocol {
                command,
                got: h.avsim_protocol.to_string(),
            }),
            Err(e) => Err(ExternalError::BadAnswer {
                command,
                when: when.into(),
                line: reply,
                message: format!("expected {{\"avsim_protocol\": {PROTOCOL_VERSION}}}: {e}"),
            }),
        };
        match result {
            Ok(()) => {
                self.running = Some(running);
                Ok(())
            }
            Err(e) => {
                running.shutdown();
                Err(e)
            }
        }
    }

    fn exchange(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
    ) -> Result<Answer, ExternalError> {
        if self.running.is_none() {
            self.spawn(&ctx.camera.intrinsics, ctx.camera.baseline_m)?;
        }
        let command = self.command_text();
        let timeout = self.timeout;
        let running = self.running.as_mut().expect("spawned above");
        let image_bytes = frame.left.as_raw().len() + frame.right.as_raw().len();
        let line = FrameLine {
            frame: ctx.frame_index,
            t_capture_s: frame.t_capture_s,
            pan_rad: frame.pose.pan,
            tilt_rad: frame.pose.tilt,
            zoom: frame.pose.zoom,
            bytes: image_bytes,
        };
        let mut buf = running.recycled.try_recv().unwrap_or_default();
        buf.clear();
        serde_json::to_writer(&mut buf, &line).unwrap_or_default();
        buf.push(b'\n');
        buf.reserve(image_bytes);
        buf.extend_from_slice(frame.left.as_raw());
        buf.extend_from_slice(frame.right.as_raw());
        let when = format!("to frame {}", ctx.frame_index);
        if let Some(tx) = &running.to_writer {
            // Disconnected means the writer ended (the child closed stdin); the read below
            // then reports how the child ended. Full means the previous frame is still not
            // written: the child answered without reading it.
            if let Err(TrySendError::Full(_)) = tx.try_send(buf) {
                return Err(ExternalError::NotReading {
                    command,
                    frame: ctx.frame_index,
                });
            }
        }
        let reply = wait_line(running, timeout, &command, &when)?;
        parse_answer(&reply, &ctx.camera.intrinsics).map_err(|message| ExternalError::BadAnswer {
            command,
            when,
            line: reply.chars().take(200).collect(),
            message,
        })
    }

    fn fail(&mut self, e: ExternalError) -> Result<Flow, StageError> {
        if let Some(r) = self.running.take() {
            r.shutdown();
        }
        match self.on_failure {
            OnFailure::Error => Err(e.into()),
            OnFailure::Lost => Ok(Flow::Lost(LostReason::Plugin {
                stage: KIND,
                failed: true,
            })),
        }
    }
}

/// Parses and checks one answer line of the child (the protocol's step 4): valid JSON, only
/// the documented keys, every number in its range ([`check_answer`]). The error is the
/// message of a [`ExternalError::BadAnswer`].
pub fn parse_answer(line: &str, k: &Intrinsics) -> Result<Answer, String> {
    let answer = serde_json::from_str::<Answer>(line).map_err(|e| e.to_string())?;
    check_answer(&answer, k)?;
    Ok(answer)
}

/// The documented ranges of an answer (`docs/external_protocol.md`): with `found: true`,
/// `left_px` is required; positions within [`POSITION_MARGIN_IMAGES`] image sizes around the
/// image, `radius_px` in `[0, W + H]`, `confidence` in `[0, 1]`. JSON has no inf or NaN, so
/// these are the only numbers to bound.
fn check_answer(a: &Answer, k: &Intrinsics) -> Result<(), String> {
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    let m = POSITION_MARGIN_IMAGES;
    let position = |name: &str, p: Option<[f64; 2]>| match p {
        Some([x, y])
            if !((-m * w..=(1.0 + m) * w).contains(&x)
                && (-m * h..=(1.0 + m) * h).contains(&y)) =>
        {
            Err(format!(
                "`{name}` [{x}, {y}] is outside [{}, {}] x [{}, {}], the range around the \
                 {w}x{h} image an answer may give",
                -m * w,
                (1.0 + m) * w,
                -m * h,
                (1.0 + m) * h
            ))
        }
        _ => Ok(()),
    };
    if a.found && a.left_px.is_none() {
        return Err("`found: true` needs `left_px: [x, y]`".into());
    }
    position("left_px", a.left_px)?;
    position("right_px", a.right_px)?;
    if let Some(r) = a.radius_px {
        if !(0.0..=w + h).contains(&r) {
            return Err(format!("`radius_px` must be in [0, {}], got {r}", w + h));
        }
    }
    if let Some(c) = a.confidence {
        if !(0.0..=1.0).contains(&c) {
            return Err(format!("`confidence` must be in [0, 1], got {c}"));
        }
    }
    Ok(())
}

/// Waits for one line; on timeout the child is killed, on end of output its status is read.
fn wait_line(
    running: &mut Running,
    timeout: Duration,
    command: &str,
    when: &str,
) -> Result<String, ExternalError> {
    match running.lines.recv_timeout(timeout) {
        Ok(FromChild::Line(l)) => Ok(l),
        Ok(FromChild::TooLong(start)) => {
            let _ = running.child.kill();
            let _ = running.child.wait();
            Err(ExternalError::BadAnswer {
                command: command.into(),
                when: when.into(),
                line: start,
                message: format!(
                    "a line longer than {MAX_LINE_BYTES} bytes (answers are one short JSON \
                     line); killed it"
                ),
            })
        }
        Ok(FromChild::Eof) | Err(RecvTimeoutError::Disconnected) => {
            let status = wait_bounded(&mut running.child, timeout);
            Err(ExternalError::Exited {
                command: command.into(),
                status,
                when: format!("before answering {when}"),
                stderr: running.stderr_tail_at_end(timeout),
            })
        }
        Err(RecvTimeoutError::Timeout) => {
            let _ = running.child.kill();
            let _ = running.child.wait();
            Err(ExternalError::Timeout {
                command: command.into(),
                when: when.into(),
                timeout_s: timeout.as_secs_f64(),
                stderr: running.stderr_tail_at_end(timeout),
            })
        }
    }
}

/// Exit status of a child that closed its output, waiting at most `timeout` before killing
/// it (a child may close stdout and keep running).
fn wait_bounded(child: &mut Child, timeout: Duration) -> String {
    let start = std::time::Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return s.to_string(),
            Ok(None) if start.elapsed() < timeout => std::thread::sleep(Duration::from_millis(2)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return "closed its output and was killed".into();
            }
            Err(e) => return format!("status unknown: {e}"),
        }
    }
}

/// One line of at most `limit` bytes (without its `\n`). `Ok(None)`: end of input;
/// `Err(start)`: the line is longer, `start` holds its first `limit` bytes and the reader is
/// left inside the line.
fn bounded_line(
    r: &mut impl BufRead,
    limit: usize,
) -> std::io::Result<Option<Result<Vec<u8>, Vec<u8>>>> {
    let mut line = Vec::new();
    // `read_until` stops at the newline, at the end of input, or after `limit + 1` bytes.
    if r.by_ref()
        .take(limit as u64 + 1)
        .read_until(b'\n', &mut line)?
        == 0
    {
        return Ok(None);
    }
    if line.last() == Some(&b'\n') {
        line.pop();
    } else if line.len() > limit {
        line.truncate(limit);
        return Ok(Some(Err(line)));
    }
    Ok(Some(Ok(line)))
}

fn read_lines(stdout: impl Read, tx: SyncSender<FromChild>) {
    let mut r = BufReader::new(stdout);
    loop {
        match bounded_line(&mut r, MAX_LINE_BYTES) {
            Ok(None) | Err(_) => {
                let _ = tx.send(FromChild::Eof);
                return;
            }
            Ok(Some(Err(start))) => {
                let start = String::from_utf8_lossy(&start).chars().take(200).collect();
                // Nothing after an over-long line is trusted; the stage kills the child.
                let _ = tx.send(FromChild::TooLong(start));
                return;
            }
            Ok(Some(Ok(bytes))) => {
                let l = String::from_utf8_lossy(&bytes)
                    .trim_end_matches('\r')
                    .to_string();
                if l.trim().is_empty() {
                    continue;
                }
                if tx.send(FromChild::Line(l)).is_err() {
                    return;
                }
            }
        }
    }
}

fn read_stderr(stderr: impl Read, tail: Arc<Mutex<VecDeque<String>>>) {
    let mut r = BufReader::new(stderr);
    loop {
        let line = match bounded_line(&mut r, STDERR_LINE_CHARS) {
            Ok(Some(Ok(l))) => String::from_utf8_lossy(&l).into_owned(),
            Ok(Some(Err(start))) => {
                // Keep the start, skip the rest of the over-long line.
                if r.skip_until(b'\n').is_err() {
                    return;
                }
                format!("{}...", String::from_utf8_lossy(&start))
            }
            Ok(None) | Err(_) => return,
        };
        let mut g = tail.lock().unwrap_or_else(|e| e.into_inner());
        if g.len() == STDERR_TAIL {
            g.pop_front();
        }
        g.push_back(line);
    }
}

fn write_frames(mut stdin: ChildStdin, rx: Receiver<Vec<u8>>, recycle: Sender<Vec<u8>>) {
    for buf in rx {
        if stdin.write_all(&buf).and_then(|_| stdin.flush()).is_err() {
            return;
        }
        let _ = recycle.send(buf);
    }
}

impl Stage for ExternalStage {
    fn process(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let answer = match self.exchange(frame, ctx) {
            Ok(a) => a,
            Err(e) => return self.fail(e),
        };
        if !answer.found {
            return Ok(Flow::Lost(LostReason::Plugin {
                stage: KIND,
                failed: false,
            }));
        }
        // `exchange` checked the answer's ranges: `left_px` is there.
        let Some(l) = answer.left_px else {
            return Ok(Flow::Lost(LostReason::Plugin {
                stage: KIND,
                failed: false,
            }));
        };
        let right = answer.right_px;
        let left_px = Point2::new(l[0], l[1]);
        state.target_px = Some(left_px);
        state.measurement = Some(Measurement::from_stereo(
            &ctx.camera.intrinsics,
            frame.pose.zoom,
            ctx.camera.baseline_m,
            left_px,
            right.map(|r| Point2::new(r[0], r[1])),
            answer.radius_px.unwrap_or(0.0),
            answer.confidence.unwrap_or(1.0),
        ));
        Ok(Flow::Continue)
    }
}

impl Drop for ExternalStage {
    fn drop(&mut self) {
        if let Some(r) = self.running.take() {
            r.shutdown();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn parameters_default_to_the_documented_timeouts_and_error() {
        let p: Params = parse_params(&table("command = [\"child\"]")).unwrap();
        assert_eq!((p.timeout_s, p.startup_timeout_s), (1.0, 10.0));
        assert_eq!(p.on_failure, OnFailure::Error);
    }

    #[test]
    fn a_stage_needs_a_program_and_timeouts_in_range() {
        let refused = |text: &str| External.build(&table(text)).err().map(|e| e.field);
        assert_eq!(refused("command = []").as_deref(), Some("command"));
        assert_eq!(refused("command = [\"\"]").as_deref(), Some("command"));
        assert_eq!(
            refused("command = [\"\", \"x.py\"]").as_deref(),
            Some("command")
        );
        for (field, v) in [
            ("timeout_s", "0.0"),
            ("timeout_s", "-1.0"),
            ("timeout_s", "3600.5"),
            ("startup_timeout_s", "0.0"),
            ("startup_timeout_s", "1e9"),
        ] {
            let text = format!("command = [\"child\"]\n{field} = {v}");
            assert_eq!(refused(&text).as_deref(), Some(field), "{field} = {v}");
        }
        // the bounds themselves: (0, 3600]
        let text = "command = [\"child\"]\ntimeout_s = 3600.0\nstartup_timeout_s = 1e-3";
        assert_eq!(refused(text), None);
    }

    #[test]
    fn answer_ranges_hold_up_to_their_bounds_and_not_past_them() {
        // 64 x 48: positions in [-64, 128] x [-48, 96], radius in [0, 112]
        let k = super::fuzz::intrinsics();
        let ok = |line: &str| parse_answer(line, &k).is_ok();
        for inside in [
            r#"{"found": true, "left_px": [-64, -48]}"#,
            r#"{"found": true, "left_px": [128, 96], "right_px": [-64, 96]}"#,
            r#"{"found": true, "left_px": [1, 1], "radius_px": 112, "confidence": 0}"#,
            r#"{"found": true, "left_px": [1, 1], "radius_px": 0, "confidence": 1}"#,
            r#"{"found": false}"#,
        ] {
            assert!(ok(inside), "{inside}");
        }
        for outside in [
            r#"{"found": true, "left_px": [-64.01, 0]}"#,
            r#"{"found": true, "left_px": [128.01, 0]}"#,
            r#"{"found": true, "left_px": [0, -48.01]}"#,
            r#"{"found": true, "left_px": [0, 96.01]}"#,
            r#"{"found": true, "left_px": [0, 0], "right_px": [0, 96.01]}"#,
            r#"{"found": true, "left_px": [0, 0], "radius_px": 112.01}"#,
            r#"{"found": true, "left_px": [0, 0], "radius_px": -0.01}"#,
            r#"{"found": true, "left_px": [0, 0], "confidence": 1.01}"#,
            r#"{"found": true}"#,
        ] {
            assert!(!ok(outside), "{outside}");
        }
        let e = parse_answer(r#"{"found": true, "left_px": [0, 96.5]}"#, &k).unwrap_err();
        assert!(e.contains("outside [-64, 128] x [-48, 96]"), "{e}");
        let e = parse_answer(
            r#"{"found": true, "left_px": [0, 0], "radius_px": 200}"#,
            &k,
        );
        assert!(e.unwrap_err().contains("[0, 112]"));
    }

    #[test]
    fn a_last_line_without_newline_is_a_line_up_to_the_limit() {
        let line = |bytes: &[u8]| bounded_line(&mut &bytes[..], 3).unwrap();
        assert_eq!(line(b"abc"), Some(Ok(b"abc".to_vec())));
        assert_eq!(line(b"abc\nd"), Some(Ok(b"abc".to_vec())));
        assert_eq!(line(b"abcd"), Some(Err(b"abc".to_vec())));
        assert_eq!(line(b"\n"), Some(Ok(Vec::new())));
        assert_eq!(line(b""), None);
    }
}

/// Fuzz targets of the protocol's readers (issue 15): `AVSIM_FUZZ_CASES=1000000 cargo test
/// --release -p vision --lib fuzz_` runs each for that many cases (default: a short budget).
#[cfg(test)]
mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn config(default: u32) -> ProptestConfig {
        let cases = std::env::var("AVSIM_FUZZ_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default);
        ProptestConfig {
            cases,
            failure_persistence: None,
            ..ProptestConfig::default()
        }
    }

    /// A 64 x 48 camera: answers' positions in [-64, 128] x [-48, 96], radius in [0, 112].
    pub(super) fn intrinsics() -> Intrinsics {
        Intrinsics::from_hfov(64, 48, 48f64.to_radians())
    }

    /// JSON-ish answers built from the protocol's keys, other keys and odd values.
    fn answer_text() -> impl Strategy<Value = String> {
        let number = prop_oneof![
            any::<f64>().prop_filter("JSON numbers are finite", |v| v.is_finite()),
            -200.0..200.0f64,
            Just(1e308),
            Just(-0.0),
        ]
        .prop_map(|v| format!("{v:e}"));
        let value = prop_oneof![
            number.clone(),
            (number.clone(), number.clone()).prop_map(|(a, b)| format!("[{a}, {b}]")),
            Just("true".to_string()),
            Just("false".to_string()),
            Just("null".to_string()),
            "\"[a-z]{0,5}\"",
            Just("[1]".to_string()),
        ];
        let key = prop_oneof![
            Just("found"),
            Just("left_px"),
            Just("right_px"),
            Just("radius_px"),
            Just("confidence"),
            Just("avsim_protocol"),
            Just("colour"),
        ];
        let object = prop::collection::vec((key, value), 0..6).prop_map(|kv| {
            let body: Vec<String> = kv.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
            format!("{{{}}}", body.join(", "))
        });
        prop_oneof![4 => object, 1 => ".{0,40}"]
    }

    proptest! {
        #![proptest_config(config(2000))]

        #[test]
        fn fuzz_external_answer(line in answer_text()) {
            let k = intrinsics();
            if let Ok(a) = parse_answer(&line, &k) {
                // Whatever passes is within the documented ranges.
                let inside = |p: [f64; 2]| (-64.0..=128.0).contains(&p[0]) && (-48.0..=96.0).contains(&p[1]);
                prop_assert!(a.left_px.is_none_or(inside));
                prop_assert!(a.right_px.is_none_or(inside));
                prop_assert!(!a.found || a.left_px.is_some());
                prop_assert!(a.radius_px.is_none_or(|r| (0.0..=112.0).contains(&r)));
                prop_assert!(a.confidence.is_none_or(|c| (0.0..=1.0).contains(&c)));
            }
        }

        #[test]
        fn fuzz_external_line_reader(
            chunks in prop::collection::vec(prop_oneof![
                prop::collection::vec(any::<u8>(), 0..64),
                Just(b"\n".to_vec()),
                (0usize..3).prop_map(|n| vec![b'x'; 40 + n]),
            ], 0..12),
            limit in 1usize..48,
        ) {
            let bytes: Vec<u8> = chunks.concat();
            let mut r = std::io::BufReader::with_capacity(7, &bytes[..]);
            let mut read = 0usize;
            loop {
                match bounded_line(&mut r, limit).unwrap() {
                    None => break,
                    Some(Ok(line)) => {
                        prop_assert!(line.len() <= limit && !line.contains(&b'\n'));
                        prop_assert_eq!(&bytes[read..read + line.len()], &line[..]);
                        read += line.len() + usize::from(read + line.len() < bytes.len());
                    }
                    Some(Err(start)) => {
                        // An over-long line: its first `limit` bytes, no newline among them.
                        prop_assert_eq!(start.len(), limit);
                        prop_assert_eq!(&bytes[read..read + limit], &start[..]);
                        prop_assert!(!start.contains(&b'\n'));
                        break;
                    }
                }
            }
        }
    }
}
