//! The fixed-step closed loop as a value, [`Loop`]. Every physics step `dt`: capture a frame
//! on a frame tick (measure it, draw its latency, queue it in the delay line or drop it if
//! the worker is busy), deliver the measurements whose time has come to the outer law, record,
//! integrate the axes.
//!
//! Time is the simulator's clock; only a measured pipeline reads the wall clock, and its
//! latencies are recorded per frame so that `latency.kind = "trace"` replays them. Memory does
//! not grow with the run's duration (see [`history`]); what a run logs goes to its
//! [`Observer`].

mod gaze;
pub mod history;
mod records;

pub use gaze::gaze_error;
pub use history::{ErrorStats, FrameStats, Trace};
pub use records::{FrameRecord, Observer, StepRecord};

use crate::axis::AxisModel;
use crate::control::{Law, LawRegistry, OuterController, Setpoints};
use crate::delay::{latency_steps, DelayLine, InFlight};
use crate::latency::LatencyModel;
use crate::scenario::Scenario;
use crate::source::{Capture, FrameTruth, MeasurementSource};
use crate::SimError;
use history::{PoseHistory, ProcessedFrame, TraceSample};
use nalgebra::Point3;
use vision::camera::{HeadPose, StereoRig};

/// A position beyond this magnitude (rad or zoom) is called diverged; the run stops there
/// before the numbers overflow.
pub const DIVERGENCE_LIMIT: f64 = 1e6;

/// Most head poses a loop keeps for a camera's exposure to look back on.
pub const MAX_POSE_HISTORY: usize = 1 << 20;

/// What a finished run hands back.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub trace: Trace,
    pub frames: FrameStats,
    pub errors: ErrorStats,
    /// The run was stopped early because a state grew past [`DIVERGENCE_LIMIT`].
    pub diverged_at_s: Option<f64>,
}

/// The measurement the outer loop last received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InUse {
    pub frame: u64,
    pub t_capture_s: f64,
    /// Pixel error (NaN when the frame lost the target).
    pub err_x_px: f64,
    pub err_y_px: f64,
    pub latency_s: f64,
    /// Stereo depth, m (NaN when none).
    pub depth_m: f64,
    /// The frame found the target.
    pub ok: bool,
}

/// The closed loop of one scenario: head axes, outer controller, latency model, delay line
/// and measurement source, with named state. Build it, then [`Loop::step`] it, run it
/// [`Loop::run_until`] a time, or [`Loop::run`] it to the end; the observer `O` receives every
/// logged step and every frame.
pub struct Loop<O: Observer = ()> {
    scenario: Scenario,
    source: Box<dyn MeasurementSource>,
    observer: O,
    rig: StereoRig,
    axes: [AxisModel; 3],
    outer: OuterController,
    latency: LatencyModel,
    delay: DelayLine,
    poses: PoseHistory,
    /// Physics steps of the run (the last one is `steps`, at `duration_s`).
    steps: u64,
    /// Index of the next step to run.
    n: u64,
    frame: u64,
    next_frame_step: u64,
    last_applied_capture: Option<u64>,
    in_use: Option<InUse>,
    trace: Trace,
    stats: FrameStats,
    errors: ErrorStats,
    diverged_at_s: Option<f64>,
    finished: bool,
    /// Steps until the next logged one (counts down: no division per step).
    until_logged: u32,
    /// The last step's bearing and gaze trigonometry, reused where nothing moved.
    geometry: gaze::StepGeometry,
}

/// What a [`Loop`] is built from: the scenario and its measurement source, the pan/tilt law
/// (by default the scenario's law from the built-in kinds) and the observer (by default none).
pub struct LoopBuilder<O: Observer = ()> {
    scenario: Scenario,
    source: Box<dyn MeasurementSource>,
    law: Option<Box<dyn Law>>,
    observer: O,
}

impl<O: Observer> LoopBuilder<O> {
    /// Runs `law` instead of building the scenario's law from the built-in kinds (a law of a
    /// kind registered elsewhere, a Python law, a law under test).
    pub fn law(mut self, law: Box<dyn Law>) -> Self {
        self.law = Some(law);
        self
    }

    /// Sends every logged step and every frame to `observer`.
    pub fn observer<P: Observer>(self, observer: P) -> LoopBuilder<P> {
        LoopBuilder {
            scenario: self.scenario,
            source: self.source,
            law: self.law,
            observer,
        }
    }

    pub fn build(self) -> Result<Loop<O>, SimError> {
        let law = match self.law {
            Some(law) => law,
            None => self.scenario.build_law(&LawRegistry::builtin())?,
        };
        Loop::assemble(self.scenario, self.source, law, self.observer)
    }
}

impl Loop<()> {
    /// Starts building a loop over `scenario` measured by `source`.
    pub fn builder(scenario: Scenario, source: Box<dyn MeasurementSource>) -> LoopBuilder {
        LoopBuilder {
            scenario,
            source,
            law: None,
            observer: (),
        }
    }

    /// A loop over `scenario` measured by `source` with the scenario's built-in law, observed
    /// by nobody.
    pub fn new(scenario: Scenario, source: Box<dyn MeasurementSource>) -> Result<Self, SimError> {
        Self::builder(scenario, source).build()
    }
}

impl<O: Observer> Loop<O> {
    /// A loop with the scenario's built-in law whose steps and frames go to `observer`.
    pub fn with_observer(
        scenario: Scenario,
        source: Box<dyn MeasurementSource>,
        observer: O,
    ) -> Result<Self, SimError> {
        Loop::builder(scenario, source).observer(observer).build()
    }

    fn assemble(
        scenario: Scenario,
        source: Box<dyn MeasurementSource>,
        law: Box<dyn Law>,
        observer: O,
    ) -> Result<Self, SimError> {
        let dt = scenario.dt_s;
        let mut rig = scenario.camera.rig;
        rig.head_position = scenario.head_position_m;
        let axes = [
            AxisModel::new(&scenario.axes.pan),
            AxisModel::new(&scenario.axes.tilt),
            AxisModel::new(&scenario.axes.zoom),
        ];
        let a = &scenario.axes;
        let outer = OuterController::new(
            &scenario.outer,
            law,
            [
                (a.pan.min, a.pan.max),
                (a.tilt.min, a.tilt.max),
                (a.zoom.min, a.zoom.max),
            ],
            Setpoints {
                pan: a.pan.initial,
                tilt: a.tilt.initial,
                zoom: a.zoom.initial,
            },
            rig.intrinsics,
            scenario.object.radius_m,
        );
        let lookback_steps = (source.lookback_s() / dt).ceil() + 2.0;
        // NaN (an unreadable exposure) is refused as well.
        if lookback_steps.is_nan() || lookback_steps > MAX_POSE_HISTORY as f64 {
            return Err(SimError::ExposureTooLong {
                lookback_s: source.lookback_s(),
                steps: lookback_steps,
                dt_s: dt,
                max: MAX_POSE_HISTORY,
            });
        }
        Ok(Self {
            latency: LatencyModel::new(&scenario.latency, scenario.seed),
            delay: DelayLine::new(scenario.latency.processing),
            poses: PoseHistory::new(lookback_steps as usize),
            steps: scenario.steps(),
            n: 0,
            frame: 0,
            next_frame_step: 0,
            last_applied_capture: None,
            in_use: None,
            trace: Trace::default(),
            stats: FrameStats::default(),
            errors: ErrorStats::default(),
            diverged_at_s: None,
            finished: false,
            until_logged: 0,
            geometry: gaze::StepGeometry::default(),
            scenario,
            source,
            observer,
            rig,
            axes,
            outer,
        })
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Simulated time of the state, s: the time of the next step.
    pub fn time_s(&self) -> f64 {
        self.n as f64 * self.scenario.dt_s
    }

    /// Index of the next physics step.
    pub fn step_index(&self) -> u64 {
        self.n
    }

    /// Physics steps of the whole run (the last has index `total_steps()`).
    pub fn total_steps(&self) -> u64 {
        self.steps
    }

    /// Whether the run reached its end (or diverged).
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Head pose now.
    pub fn pose(&self) -> HeadPose {
        HeadPose {
            pan: self.axes[0].position(),
            tilt: self.axes[1].position(),
            zoom: self.axes[2].position(),
        }
    }

    /// Pose at an earlier time of the run (the physics step at or before `t_s`), as far back
    /// as the camera's exposure needs; the pose now for `t_s` at or after [`Self::time_s`].
    pub fn pose_at(&self, t_s: f64) -> HeadPose {
        let step = (t_s / self.scenario.dt_s).floor().max(0.0);
        if step >= self.n as f64 {
            self.pose()
        } else {
            self.poses.at_step(step as u64)
        }
    }

    /// The pan, tilt and zoom axes (state, saturation).
    pub fn axes(&self) -> &[AxisModel; 3] {
        &self.axes
    }

    /// Setpoints in force.
    pub fn setpoints(&self) -> Setpoints {
        self.outer.setpoints()
    }

    /// The measurement the outer loop last received.
    pub fn measurement_in_use(&self) -> Option<&InUse> {
        self.in_use.as_ref()
    }

    /// Frames captured and not yet arrived.
    pub fn delay_line(&self) -> &DelayLine {
        &self.delay
    }

    /// Frame counters and latencies so far.
    pub fn frame_stats(&self) -> &FrameStats {
        &self.stats
    }

    /// The (decimated) trace so far.
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The measurement source.
    pub fn source(&self) -> &dyn MeasurementSource {
        self.source.as_ref()
    }

    pub fn observer(&self) -> &O {
        &self.observer
    }

    pub fn observer_mut(&mut self) -> &mut O {
        &mut self.observer
    }

    /// The object's centre at time `t_s`.
    pub fn object_at(&self, t_s: f64) -> Point3<f64> {
        self.scenario.object.trajectory.position(t_s)
    }

    /// Runs one physics step; `Ok(false)` once the run has ended (its last step, or a
    /// divergence).
    pub fn step(&mut self) -> Result<bool, SimError> {
        if self.finished {
            return Ok(false);
        }
        let dt = self.scenario.dt_s;
        let n = self.n;
        let t = n as f64 * dt;
        let pose = self.pose();
        self.poses.push(pose);
        let object = self.object_at(t);
        if n == self.next_frame_step {
            self.capture(n, t, pose, object)?;
        }
        self.deliver(n, t, &pose)?;
        self.outer
            .tick(t, &pose)
            .map_err(|source| SimError::LawFailed { t_s: t, source })?;
        self.record(n, t, &pose, &object)?;
        if n == self.steps {
            self.finish();
            return Ok(false);
        }
        let sp = self.outer.setpoints();
        for (axis, setpoint) in self.axes.iter_mut().zip([sp.pan, sp.tilt, sp.zoom]) {
            axis.step(setpoint, dt);
        }
        for (axis, name) in self.axes.iter().zip(["pan", "tilt", "zoom"]) {
            let s = axis.state();
            if !s.is_finite() {
                return Err(SimError::NumericalBreakdown {
                    t_s: t + dt,
                    state: breakdown_words(name, s, &sp),
                });
            }
            if s.position.abs() > DIVERGENCE_LIMIT {
                self.diverged_at_s = Some(t + dt);
            }
        }
        self.n += 1;
        if self.diverged_at_s.is_some() {
            self.finish();
            return Ok(false);
        }
        Ok(true)
    }

    /// Runs the steps before the one nearest `t_s` (the state is then the one at that step's
    /// time, [`Self::time_s`]), or to the end of the run if that comes first.
    pub fn run_until(&mut self, t_s: f64) -> Result<(), SimError> {
        let target = (t_s / self.scenario.dt_s).round();
        while !self.finished && (self.n as f64) < target {
            self.step()?;
        }
        Ok(())
    }

    /// Runs to the end and hands back the outcome and the observer.
    pub fn run(mut self) -> Result<(RunOutcome, O), SimError> {
        while self.step()? {}
        Ok(self.into_outcome())
    }

    /// The outcome so far (the trace ends with the last step run) and the observer.
    pub fn into_outcome(mut self) -> (RunOutcome, O) {
        self.trace.finish();
        (
            RunOutcome {
                trace: self.trace,
                frames: self.stats,
                errors: self.errors,
                diverged_at_s: self.diverged_at_s,
            },
            self.observer,
        )
    }

    fn finish(&mut self) {
        self.finished = true;
        self.trace.finish();
    }

    /// A frame tick: capture, measure, queue (or drop), and tell the observer.
    fn capture(
        &mut self,
        n: u64,
        t: f64,
        pose: HeadPose,
        object: Point3<f64>,
    ) -> Result<(), SimError> {
        let dt = self.scenario.dt_s;
        let frame = self.frame;
        self.stats.frames += 1;
        let mut record = FrameRecord {
            frame,
            t_capture_s: t,
            dropped: false,
            latency_s: f64::NAN,
            processing_s: f64::NAN,
            found: false,
            err_x_px: f64::NAN,
            err_y_px: f64::NAN,
            depth_m: f64::NAN,
            truth: FrameTruth::of(&self.rig, &pose, &object),
            stage_times_s: Vec::new(),
            pose,
        };
        if self.delay.busy(n) {
            self.stats.dropped += 1;
            record.dropped = true;
        } else {
            let trajectory = &self.scenario.object.trajectory;
            let object_at = |s: f64| trajectory.position(s);
            let poses = &self.poses;
            let pose_at = |s: f64| poses.at_step((s / dt).floor().max(0.0) as u64);
            let capture = Capture {
                frame,
                t_s: t,
                object,
                pose,
                object_at: &object_at,
                pose_at: &pose_at,
            };
            let obs = self.source.observe(&capture)?;
            let tau = self.latency.next(frame, obs.processing_s)?;
            self.stats.latencies_s.push(tau);
            if let Some(p) = obs.processing_s {
                self.stats.processing_s.push(p);
            }
            let lost = obs.measurement.is_none();
            self.stats.lost += u64::from(lost);
            self.stats.push_processed(ProcessedFrame {
                t_capture_s: t,
                lost,
            });
            record.latency_s = tau;
            record.processing_s = obs.processing_s.unwrap_or(f64::NAN);
            record.found = !lost;
            if let Some(m) = &obs.measurement {
                record.err_x_px = m.err_x_px;
                record.err_y_px = m.err_y_px;
                record.depth_m = m.depth_m().unwrap_or(f64::NAN);
            }
            record.truth = obs.truth;
            record.stage_times_s = obs.stage_times_s;
            self.delay.push(
                InFlight {
                    frame,
                    capture_step: n,
                    arrival_step: n.saturating_add(latency_steps(tau, dt)),
                    latency_s: tau,
                    pose_at_capture: pose,
                    measurement: obs.measurement,
                },
                self.steps,
            )?;
        }
        // (a dropped frame shows the last processed one: completing it again is free, and
        // completes it if the observer skipped that frame)
        if self.observer.reads_frames() {
            self.source.complete_frame();
        }
        self.observer.frame(&record, self.source.as_ref())?;
        self.frame += 1;
        let period = self.scenario.camera.frame_period_s();
        self.next_frame_step = crate::model::frame_step(self.frame, period, dt);
        Ok(())
    }

    /// Hands every frame whose arrival step has come to the outer controller.
    fn deliver(&mut self, n: u64, t: f64, pose: &HeadPose) -> Result<(), SimError> {
        while let Some(item) = self.delay.pop_arrived(n) {
            if self
                .last_applied_capture
                .is_some_and(|c| item.capture_step < c)
            {
                self.stats.stale += 1;
                continue;
            }
            self.last_applied_capture = Some(item.capture_step);
            self.stats.first_arrival_s.get_or_insert(t);
            let t_capture_s = item.capture_step as f64 * self.scenario.dt_s;
            self.outer
                .arrive(
                    t,
                    t_capture_s,
                    item.latency_s,
                    &item.pose_at_capture,
                    pose,
                    item.measurement.as_ref(),
                )
                .map_err(|source| SimError::LawFailed { t_s: t, source })?;
            let m = item.measurement.as_ref();
            self.in_use = Some(InUse {
                frame: item.frame,
                t_capture_s,
                err_x_px: m.map_or(f64::NAN, |m| m.err_x_px),
                err_y_px: m.map_or(f64::NAN, |m| m.err_y_px),
                latency_s: item.latency_s,
                depth_m: m.and_then(|m| m.depth_m()).unwrap_or(f64::NAN),
                ok: m.is_some(),
            });
        }
        Ok(())
    }

    /// Keeps the step for the metrics and hands it to the observer if it is logged.
    fn record(
        &mut self,
        n: u64,
        t: f64,
        pose: &HeadPose,
        object: &Point3<f64>,
    ) -> Result<(), SimError> {
        let head = &self.scenario.head_position_m;
        let (target_pan, target_tilt) = self.geometry.bearing(head, object);
        let gaze_error = self.geometry.gaze_error(pose, head, object);
        let saturated = self.axes.iter().any(AxisModel::saturated);
        self.trace.push(TraceSample {
            t_s: t,
            pan_rad: pose.pan,
            tilt_rad: pose.tilt,
            target_pan_rad: target_pan,
            target_tilt_rad: target_tilt,
            gaze_error_rad: gaze_error,
            saturated,
        });
        self.errors.push(gaze_error);
        let logged = self.until_logged == 0 || n == self.steps;
        self.until_logged = match self.until_logged {
            0 => self.scenario.log.every_n_steps - 1,
            k => k - 1,
        };
        if !logged {
            return Ok(());
        }
        let sp = self.outer.setpoints();
        let m = self.in_use.as_ref();
        self.observer.step(&StepRecord {
            t_s: t,
            pan_rad: pose.pan,
            tilt_rad: pose.tilt,
            zoom: pose.zoom,
            target_pan_rad: target_pan,
            target_tilt_rad: target_tilt,
            pan_setpoint_rad: sp.pan,
            tilt_setpoint_rad: sp.tilt,
            zoom_setpoint: sp.zoom,
            err_x_px: m.map_or(f64::NAN, |m| m.err_x_px),
            err_y_px: m.map_or(f64::NAN, |m| m.err_y_px),
            latency_s: m.map_or(f64::NAN, |m| m.latency_s),
            measurement_ok: m.is_some_and(|m| m.ok),
            gaze_error_rad: gaze_error,
            depth_m: m.map_or(f64::NAN, |m| m.depth_m),
            saturated,
        })
    }
}

/// Runs a scenario to its end with the given measurement source and observer.
pub fn run<O: Observer>(
    scenario: &Scenario,
    source: Box<dyn MeasurementSource>,
    observer: O,
) -> Result<(RunOutcome, O), SimError> {
    Loop::with_observer(scenario.clone(), source, observer)?.run()
}

/// A bad axis state in words: `pan axis: position NaN rad, error integral NaN rad s,
/// setpoint NaN rad (setpoints pan NaN rad, tilt 0 rad, zoom 1)`; the DC motor's speed and
/// current when it has them.
fn breakdown_words(
    name: &str,
    s: &crate::axis::AxisState,
    sp: &crate::control::Setpoints,
) -> String {
    use crate::fmt::Short;
    let unit = if name == "zoom" { "" } else { " rad" };
    let own = match name {
        "pan" => sp.pan,
        "tilt" => sp.tilt,
        _ => sp.zoom,
    };
    let mut words = format!(
        "{name} axis: position {}{unit}, error integral {}{unit} s",
        Short(s.position),
        Short(s.integral)
    );
    if s.motor_speed != 0.0 || s.current != 0.0 {
        words += &format!(
            ", motor speed {} rad/s, current {} A",
            Short(s.motor_speed),
            Short(s.current)
        );
    }
    words += &format!(
        ", setpoint {}{unit} (setpoints pan {} rad, tilt {} rad, zoom {})",
        Short(own),
        Short(sp.pan),
        Short(sp.tilt),
        Short(sp.zoom)
    );
    words
}
