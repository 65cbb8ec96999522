//! The fixed-step closed loop as a value, [`Loop`]. Every physics step `dt`: capture a frame
//! on a frame tick (measure it, draw its latency, queue it in the delay line or drop it if
//! the worker is busy), deliver the measurements whose time has come to the outer law, record,
//! integrate the axes.
//!
//! Time is the simulator's clock; only a measured pipeline reads the wall clock, and its
//! latencies are recorded per frame so that `latency.kind = "trace"` replays them. Memory does
//! not grow with the run's duration (see [`history`]); what a run logs goes to its
//! [`Observer`].

mod coupling;
mod drive;
mod gaze;
pub mod history;
mod records;

pub use gaze::gaze_error;
pub use history::{DepthErrors, ErrorStats, FrameStats, Trace};
pub use records::{CameraFrame, CameraStep, FrameRecord, Observer, StepRecord};

use crate::axis::AxisModel;
use crate::control::{Law, LawRegistry, OuterController, Setpoints};
use crate::delay::{latency_steps, DelayLine, InFlight};
use crate::latency::LatencyModel;
use crate::model::HeadLayout;
use crate::scenario::Scenario;
use crate::source::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::SimError;
use coupling::Coupling;
use drive::{outer_controller, CameraDrive, Pivot};
use history::{PoseHistory, ProcessedFrame};
use nalgebra::Point3;
use vision::camera::{Eye, HeadPose};
use vision::head::{Head, PairPose};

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
    /// Each camera's trace and errors, left then right, for a head whose cameras move apart
    /// (`trace` and `errors` above are then the left camera's); `None` for a shared head.
    pub cameras: Option<[CameraOutcome; 2]>,
}

/// One camera's part of a run's outcome.
#[derive(Debug, Clone)]
pub struct CameraOutcome {
    pub trace: Trace,
    pub errors: ErrorStats,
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
    /// Each camera's pixel error in its own image, left then right, for a head whose cameras
    /// move apart (NaN where that camera saw nothing); `None` for a shared head.
    pub cameras_err_px: Option<[(f64, f64); 2]>,
}

/// The closed loop of one scenario: head axes, outer controller, latency model, delay line
/// and measurement source, with named state. Build it, then [`Loop::step`] it, run it
/// [`Loop::run_until`] a time, or [`Loop::run`] it to the end; the observer `O` receives every
/// logged step and every frame.
pub struct Loop<O: Observer = ()> {
    scenario: Scenario,
    source: Box<dyn MeasurementSource>,
    observer: O,
    head: Head,
    /// One per camera that moves on its own: the head's for a shared head, left then right
    /// for one whose cameras move apart.
    drives: Vec<CameraDrive>,
    /// The outer laws, in the order [`Coupling`] reads them.
    laws: Vec<OuterController>,
    coupling: Coupling,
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
    stats: FrameStats,
    diverged_at_s: Option<f64>,
    finished: bool,
    /// Steps until the next logged one (counts down: no division per step).
    until_logged: u32,
}

/// What a [`Loop`] is built from: the scenario and its measurement source, the pan/tilt laws
/// (by default the scenario's law from the built-in kinds, one per camera that moves on its
/// own) and the observer (by default none).
pub struct LoopBuilder<O: Observer = ()> {
    scenario: Scenario,
    source: Box<dyn MeasurementSource>,
    laws: Vec<Box<dyn Law>>,
    observer: O,
}

impl<O: Observer> LoopBuilder<O> {
    /// Runs `law` instead of building the scenario's law from the built-in kinds (a law of a
    /// kind registered elsewhere, a Python law, a law under test). A head whose cameras move
    /// apart takes two laws: call this twice, left first (an independent head's cameras), or
    /// version first, then vergence (a vergence head).
    pub fn law(mut self, law: Box<dyn Law>) -> Self {
        self.laws.push(law);
        self
    }

    /// Sends every logged step and every frame to `observer`.
    pub fn observer<P: Observer>(self, observer: P) -> LoopBuilder<P> {
        LoopBuilder {
            scenario: self.scenario,
            source: self.source,
            laws: self.laws,
            observer,
        }
    }

    pub fn build(self) -> Result<Loop<O>, SimError> {
        let cameras = self.scenario.layout.law_count();
        let laws = match self.laws.len() {
            0 => (0..cameras)
                .map(|i| self.scenario.build_camera_law(i, &LawRegistry::builtin()))
                .collect::<Result<Vec<_>, _>>()?,
            n if n == cameras => self.laws,
            given => return Err(SimError::LawCount { given, cameras }),
        };
        Loop::assemble(self.scenario, self.source, laws, self.observer)
    }
}

impl Loop<()> {
    /// Starts building a loop over `scenario` measured by `source`.
    pub fn builder(scenario: Scenario, source: Box<dyn MeasurementSource>) -> LoopBuilder {
        LoopBuilder {
            scenario,
            source,
            laws: Vec::new(),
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
        laws: Vec<Box<dyn Law>>,
        observer: O,
    ) -> Result<Self, SimError> {
        let dt = scenario.dt_s;
        let head = scenario.head();
        let k = *head.intrinsics();
        let radius = scenario.object.radius_m;
        let drives = match (&scenario.layout, scenario.layout.units()) {
            (HeadLayout::Vergence { .. }, _) => [Eye::Left, Eye::Right]
                .map(|eye| CameraDrive::new(&scenario.axes, Pivot::Bar(eye)))
                .into(),
            (_, []) => vec![CameraDrive::new(
                &scenario.axes,
                Pivot::Head(scenario.head_position_m),
            )],
            (_, units) => units
                .iter()
                .map(|unit| CameraDrive::new(&unit.axes, Pivot::Mount(unit.mount)))
                .collect(),
        };
        let laws = laws
            .into_iter()
            .enumerate()
            .map(|(i, law)| {
                let axes = scenario.law_axes(i);
                outer_controller(&axes, &scenario.outer, law, k, radius)
            })
            .collect();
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
            stats: FrameStats::default(),
            diverged_at_s: None,
            finished: false,
            until_logged: 0,
            coupling: Coupling::of(&scenario.layout),
            scenario,
            source,
            observer,
            head,
            drives,
            laws,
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

    /// Head pose now (the left camera's for a head whose cameras move apart).
    pub fn pose(&self) -> HeadPose {
        self.drives[0].pose()
    }

    /// Both cameras' axes now.
    pub fn pair_pose(&self) -> PairPose {
        match &self.drives[..] {
            [left, right] => self.coupling.pair_pose(left.pose(), right.pose()),
            _ => PairPose::shared(self.pose()),
        }
    }

    /// The head: where its cameras are for a pose (see [`vision::head::Head`]).
    pub fn head(&self) -> &Head {
        &self.head
    }

    /// Pose at an earlier time of the run (the physics step at or before `t_s`), as far back
    /// as the camera's exposure needs; the pose now for `t_s` at or after [`Self::time_s`].
    /// The left camera's for a head whose cameras move apart.
    pub fn pose_at(&self, t_s: f64) -> HeadPose {
        self.pair_pose_at(t_s).left
    }

    /// Both cameras' axes at an earlier time of the run, as [`Self::pose_at`].
    pub fn pair_pose_at(&self, t_s: f64) -> PairPose {
        let step = (t_s / self.scenario.dt_s).floor().max(0.0);
        if step >= self.n as f64 {
            self.pair_pose()
        } else {
            self.poses.at_step(step as u64)
        }
    }

    /// The pan, tilt and zoom axes (state, saturation); the left camera's for a head whose
    /// cameras move apart.
    pub fn axes(&self) -> &[AxisModel; 3] {
        &self.drives[0].axes
    }

    /// Camera `eye`'s axes (a shared head's for either eye).
    pub fn camera_axes(&self, eye: Eye) -> &[AxisModel; 3] {
        &self.drive_of(eye).axes
    }

    /// Setpoints in force (the left camera's for a head whose cameras move apart).
    pub fn setpoints(&self) -> Setpoints {
        self.camera_setpoints(Eye::Left)
    }

    /// Camera `eye`'s axes' setpoints (a shared head's for either eye; a vergence head's
    /// pans at version plus or minus half-vergence).
    pub fn camera_setpoints(&self, eye: Eye) -> Setpoints {
        self.coupling.axis_setpoints(eye, &self.laws)
    }

    fn drive_of(&self, eye: Eye) -> &CameraDrive {
        match (eye, &self.drives[..]) {
            (Eye::Right, [_, right]) => right,
            _ => &self.drives[0],
        }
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

    /// The (decimated) trace so far (the left camera's for a head whose cameras move apart).
    pub fn trace(&self) -> &Trace {
        &self.drives[0].trace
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
        let pose = self.pair_pose();
        self.poses.push(pose);
        let object = self.object_at(t);
        if n == self.next_frame_step {
            self.capture(n, t, pose, object)?;
        }
        self.deliver(n, t, &pose)?;
        for (i, law) in self.laws.iter_mut().enumerate() {
            law.tick(t, &self.coupling.law_pose(i, &pose))
                .map_err(|source| SimError::LawFailed { t_s: t, source })?;
        }
        self.record(n, t, &pose, &object)?;
        if n == self.steps {
            self.finish();
            return Ok(false);
        }
        let two = self.drives.len() == 2;
        for (i, (eye, camera)) in [(Eye::Left, "left"), (Eye::Right, "right")]
            .into_iter()
            .enumerate()
            .take(self.drives.len())
        {
            let sp = self.camera_setpoints(eye);
            let drive = &mut self.drives[i];
            drive.step_axes(sp, dt);
            for (axis, name) in drive.axes.iter().zip(["pan", "tilt", "zoom"]) {
                let s = axis.state();
                if !s.is_finite() {
                    let words = breakdown_words(name, s, &sp);
                    return Err(SimError::NumericalBreakdown {
                        t_s: t + dt,
                        state: if two {
                            format!("the {camera} camera's {words}")
                        } else {
                            words
                        },
                    });
                }
                if s.position.abs() > DIVERGENCE_LIMIT {
                    self.diverged_at_s = Some(t + dt);
                }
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
        for drive in &mut self.drives {
            drive.trace.finish();
        }
        let mut cameras = self.drives.into_iter().map(|d| CameraOutcome {
            trace: d.trace,
            errors: d.errors,
        });
        let first = cameras.next().expect("a loop drives at least one camera");
        let cameras = cameras.next().map(|right| [first.clone(), right]);
        (
            RunOutcome {
                trace: first.trace,
                frames: self.stats,
                errors: first.errors,
                diverged_at_s: self.diverged_at_s,
                cameras,
            },
            self.observer,
        )
    }

    fn finish(&mut self) {
        self.finished = true;
        for drive in &mut self.drives {
            drive.trace.finish();
        }
    }

    /// A frame tick: capture, measure, queue (or drop), and tell the observer.
    fn capture(
        &mut self,
        n: u64,
        t: f64,
        pose: PairPose,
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
            truth: FrameTruth::of(&self.head, &pose, &object),
            stage_times_s: Vec::new(),
            pose: pose.left,
            cameras: None,
            vergence_depth_m: self.vergence_depth_m(&pose),
            target_world_m: Point3::new(f64::NAN, f64::NAN, f64::NAN),
            object_world_m: object,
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
            self.measured(&mut record, &obs, &pose);
            record.stage_times_s = obs.stage_times_s;
            record.cameras = self.camera_frames(&pose, obs.measurement.as_ref(), &obs.truth);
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
        if record.dropped && self.drives.len() == 2 {
            record.cameras = self.camera_frames(&pose, None, &record.truth);
        }
        if self.observer.reads_frames() {
            self.source.complete_frame();
        }
        self.observer.frame(&record, self.source.as_ref())?;
        self.frame += 1;
        let period = self.scenario.camera.frame_period_s();
        self.next_frame_step = crate::model::frame_step(self.frame, period, dt);
        Ok(())
    }

    /// What a processed frame measured, into its record and the depth statistics: the pixel
    /// error, the depths against the truth, the target in the world (through the left camera
    /// the source measured in).
    fn measured(&mut self, record: &mut FrameRecord, obs: &Observation, pose: &PairPose) {
        if let Some(m) = &obs.measurement {
            record.err_x_px = m.err_x_px;
            record.err_y_px = m.err_y_px;
            record.depth_m = m.depth_m().unwrap_or(f64::NAN);
            if let Some(p) = m.position_m {
                let [left, _] = obs.eyes.unwrap_or_else(|| self.head.eyes(pose));
                record.target_world_m = left.centre + left.camera_to_world * p.coords;
            }
        }
        record.truth = obs.truth;
        let bound_m = self.depth_bound_m(pose, obs.truth.depth_m);
        self.stats
            .depth_errors
            .push(record.depth_m, obs.truth.depth_m, bound_m);
        if let Some(z) = record.vergence_depth_m {
            self.stats
                .vergence_depth_errors
                .push(z, obs.truth.depth_m, bound_m);
        }
    }

    /// The depth error a half-pixel disparity error makes at depth `z_m`: `Z^2 * 0.5 / (f B)`
    /// with the cameras' mean focal length and their distance.
    fn depth_bound_m(&self, pose: &PairPose, z_m: f64) -> f64 {
        let [left, right] = self.head.eyes(pose);
        let k = self.head.intrinsics();
        let f = 0.5 * (k.focal_px(left.zoom) + k.focal_px(right.zoom));
        z_m * z_m * 0.5 / (f * (right.centre - left.centre).norm())
    }

    /// A vergence head's depth from its vergence angle at `pose` (NaN when the optical axes do
    /// not meet ahead); `None` for the other heads.
    fn vergence_depth_m(&self, pose: &PairPose) -> Option<f64> {
        matches!(self.head, Head::Vergence { .. })
            .then(|| self.head.fixation_depth_m(pose).unwrap_or(f64::NAN))
    }

    /// Each camera's part of a frame, for a head whose cameras move apart.
    fn camera_frames(
        &self,
        pose: &PairPose,
        m: Option<&vision::measurement::Measurement>,
        truth: &FrameTruth,
    ) -> Option<[CameraFrame; 2]> {
        if self.drives.len() != 2 {
            return None;
        }
        let k = self.head.intrinsics();
        let frame = |eye: Eye| {
            let seen = m.and_then(|m| self.head.measurement_for(eye, pose, m));
            let (tx, ty) = truth.eye_err_px(k, eye);
            CameraFrame {
                pose: *pose.of(eye),
                err_x_px: seen.map_or(f64::NAN, |m| m.err_x_px),
                err_y_px: seen.map_or(f64::NAN, |m| m.err_y_px),
                truth_err_x_px: tx,
                truth_err_y_px: ty,
            }
        };
        Some([frame(Eye::Left), frame(Eye::Right)])
    }

    /// Hands every frame whose arrival step has come to the outer controller(s): each
    /// camera's law gets what its own camera saw ([`Head::measurement_for`]).
    fn deliver(&mut self, n: u64, t: f64, pose: &PairPose) -> Result<(), SimError> {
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
            let at = &item.pose_at_capture;
            // What each camera saw, once: the laws' views and the logged errors come from it.
            let seen_by = [Eye::Left, Eye::Right].map(|eye| {
                let m = item.measurement.as_ref()?;
                self.head.measurement_for(eye, at, m)
            });
            let cameras_err_px =
                seen_by.map(|s| s.map_or((f64::NAN, f64::NAN), |m| (m.err_x_px, m.err_y_px)));
            for (i, law) in self.laws.iter_mut().enumerate() {
                let seen = self.coupling.law_measurement(i, &seen_by);
                law.arrive(
                    t,
                    t_capture_s,
                    item.latency_s,
                    &self.coupling.law_pose(i, at),
                    &self.coupling.law_pose(i, pose),
                    seen.as_ref(),
                )
                .map_err(|source| SimError::LawFailed { t_s: t, source })?;
            }
            let m = item.measurement.as_ref();
            self.in_use = Some(InUse {
                frame: item.frame,
                t_capture_s,
                err_x_px: m.map_or(f64::NAN, |m| m.err_x_px),
                err_y_px: m.map_or(f64::NAN, |m| m.err_y_px),
                latency_s: item.latency_s,
                depth_m: m.and_then(|m| m.depth_m()).unwrap_or(f64::NAN),
                ok: m.is_some(),
                cameras_err_px: (self.drives.len() == 2).then_some(cameras_err_px),
            });
        }
        Ok(())
    }

    /// Keeps the step for the metrics and hands it to the observer if it is logged.
    fn record(
        &mut self,
        n: u64,
        t: f64,
        pose: &PairPose,
        object: &Point3<f64>,
    ) -> Result<(), SimError> {
        let mut sights = [None; 2];
        for ((drive, eye), sight) in self
            .drives
            .iter_mut()
            .zip([Eye::Left, Eye::Right])
            .zip(&mut sights)
        {
            let own = pose.of(eye);
            let seen = drive.sight(&self.head, pose, own, object);
            let saturated = drive.saturated();
            drive.keep(t, own, &seen, saturated);
            *sight = Some((seen, saturated));
        }
        let logged = self.until_logged == 0 || n == self.steps;
        self.until_logged = match self.until_logged {
            0 => self.scenario.log.every_n_steps - 1,
            k => k - 1,
        };
        if !logged {
            return Ok(());
        }
        let (sight, saturated) = sights[0].expect("a loop drives at least one camera");
        let sp = self.setpoints();
        let m = self.in_use.as_ref();
        let cameras = match (sights, m.and_then(|m| m.cameras_err_px)) {
            ([Some(left), Some(right)], errs) => {
                let errs = errs.unwrap_or([(f64::NAN, f64::NAN); 2]);
                let step = |eye: Eye, (sight, saturated): (drive::Sight, bool)| {
                    let own = pose.of(eye);
                    let sp = self.camera_setpoints(eye);
                    let (ex, ey) = errs[eye as usize];
                    CameraStep {
                        pan_rad: own.pan,
                        tilt_rad: own.tilt,
                        zoom: own.zoom,
                        target_pan_rad: sight.target_pan_rad,
                        target_tilt_rad: sight.target_tilt_rad,
                        pan_setpoint_rad: sp.pan,
                        tilt_setpoint_rad: sp.tilt,
                        zoom_setpoint: sp.zoom,
                        err_x_px: ex,
                        err_y_px: ey,
                        gaze_error_rad: sight.gaze_error_rad,
                        saturated,
                    }
                };
                Some([step(Eye::Left, left), step(Eye::Right, right)])
            }
            _ => None,
        };
        let p = &pose.left;
        self.observer.step(&StepRecord {
            t_s: t,
            pan_rad: p.pan,
            tilt_rad: p.tilt,
            zoom: p.zoom,
            target_pan_rad: sight.target_pan_rad,
            target_tilt_rad: sight.target_tilt_rad,
            pan_setpoint_rad: sp.pan,
            tilt_setpoint_rad: sp.tilt,
            zoom_setpoint: sp.zoom,
            err_x_px: m.map_or(f64::NAN, |m| m.err_x_px),
            err_y_px: m.map_or(f64::NAN, |m| m.err_y_px),
            latency_s: m.map_or(f64::NAN, |m| m.latency_s),
            measurement_ok: m.is_some_and(|m| m.ok),
            gaze_error_rad: sight.gaze_error_rad,
            depth_m: m.map_or(f64::NAN, |m| m.depth_m),
            saturated,
            cameras,
            vergence_depth_m: self.vergence_depth_m(pose),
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

#[cfg(test)]
mod tests {
    use super::{breakdown_words, Loop};
    use crate::axis::AxisState;
    use crate::control::Setpoints;
    use crate::scenario::{Override, Scenario};
    use vision::camera::HeadPose;
    use vision::head::PairPose;

    /// A frame's depth bound is what half a pixel of disparity makes at its depth,
    /// `Z^2 * 0.5 px / (f B)`, with the two cameras' mean focal length. Worked by hand for the
    /// shipped pair (0.3 m apart; 640 px across 48 deg, so f = 320 / tan 24 deg px at zoom 1)
    /// with the cameras at zooms 1 and 3 (mean focal length 2 f) and the target 4 m away:
    /// 16 * 0.5 / (2 f * 0.3) = 0.018551 m, to 1e-12 of it (the two sides round differently
    /// by a few 1e-16).
    #[test]
    fn the_depth_bound_is_half_a_pixel_of_disparity_at_the_mean_focal_length() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/evi_d70_pair.toml");
        let sets: Vec<Override> = ["camera.model=ideal", "vision.stages=[]"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        let scenario = Scenario::load(&path, &sets).unwrap();
        let source = crate::make_source(&scenario).unwrap();
        let lp = Loop::new(scenario, source).unwrap();
        let at = |zoom| HeadPose {
            pan: 0.2,
            tilt: -0.1,
            zoom,
        };
        let pose = PairPose {
            left: at(1.0),
            right: at(3.0),
        };
        let f = 320.0 / 24f64.to_radians().tan();
        let want = 4.0 * 4.0 * 0.5 / (2.0 * f * 0.3);
        let got = lp.depth_bound_m(&pose, 4.0);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "{got} m, by hand {want} m"
        );
    }

    /// Each axis names its own setpoint and unit; the motor's speed and current are added
    /// when either is non-zero (a DC motor's state), and left out for a first-order axis.
    #[test]
    fn a_breakdown_names_the_axis_its_own_setpoint_and_the_motor_state_it_has() {
        let sp = Setpoints {
            pan: 0.25,
            tilt: 0.5,
            zoom: 3.0,
        };
        let bad = AxisState {
            position: f64::NAN,
            integral: 2.0,
            ..AxisState::default()
        };
        let words = |name| breakdown_words(name, &bad, &sp);
        assert_eq!(
            words("pan"),
            "pan axis: position NaN rad, error integral 2 rad s, setpoint 0.25 rad \
             (setpoints pan 0.25 rad, tilt 0.5 rad, zoom 3)"
        );
        assert!(
            words("tilt").contains(", setpoint 0.5 rad ("),
            "{}",
            words("tilt")
        );
        assert_eq!(
            words("zoom"),
            "zoom axis: position NaN, error integral 2 s, setpoint 3 \
             (setpoints pan 0.25 rad, tilt 0.5 rad, zoom 3)"
        );
        for (speed, current) in [(4.0, 0.0), (0.0, -1.5)] {
            let dc = AxisState {
                motor_speed: speed,
                current,
                ..bad
            };
            let w = breakdown_words("pan", &dc, &sp);
            let motor = format!(", motor speed {speed} rad/s, current {current} A, setpoint");
            assert!(w.contains(&motor), "{w}");
        }
    }
}
