//! The fixed-step closed loop. Every physics step `dt`: deliver measurements whose time has
//! come, update setpoints, record, integrate the axes. Every frame tick: capture, measure,
//! draw the frame's latency, queue it in the delay line (or drop it if the worker is busy).
//!
//! Time is the simulator's clock; only a measured pipeline reads the wall clock, and its
//! latencies are recorded per frame so that `latency.kind = "trace"` replays them.

use crate::axis::AxisModel;
use crate::delay::{latency_steps, DelayLine, InFlight};
use crate::latency::LatencyModel;
use crate::outer::OuterController;
use crate::scenario::Scenario;
use crate::source::{Capture, FrameTruth, MeasurementSource};
use crate::SimError;
use nalgebra::Point3;
use vision::camera::{bearing, HeadPose};

/// One physics step as logged (`timeseries.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub t_s: f64,
    pub pan_rad: f64,
    pub tilt_rad: f64,
    pub zoom: f64,
    /// True bearings of the object from the head.
    pub target_pan_rad: f64,
    pub target_tilt_rad: f64,
    pub pan_setpoint_rad: f64,
    pub tilt_setpoint_rad: f64,
    pub zoom_setpoint: f64,
    /// Measured pixel error of the measurement in use (NaN before the first one, or when the
    /// last frame lost the target).
    pub err_x_px: f64,
    pub err_y_px: f64,
    /// Latency of the measurement in use (NaN before the first one).
    pub latency_s: f64,
    pub measurement_ok: bool,
    /// Angle between the gaze and the direction to the object, rad.
    pub gaze_error_rad: f64,
    /// Stereo depth of the measurement in use, m (NaN when none).
    pub depth_m: f64,
    /// Some axis limit was active during this step.
    pub saturated: bool,
}

/// One camera frame as logged (`frames.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    pub frame: u64,
    pub t_capture_s: f64,
    /// Dropped because the single vision worker was busy.
    pub dropped: bool,
    /// Latency used for the frame (`tau_k`), s; NaN when dropped.
    pub latency_s: f64,
    /// Wall-clock pipeline time `L_k`, s, when measured; NaN otherwise.
    pub processing_s: f64,
    pub found: bool,
    pub err_x_px: f64,
    pub err_y_px: f64,
    pub depth_m: f64,
    pub truth: FrameTruth,
    pub stage_times_s: Vec<(String, f64)>,
}

/// Receives the run as it happens (the CLI writes files; batches keep only metrics).
pub trait Recorder {
    fn step(&mut self, _record: &StepRecord) -> Result<(), SimError> {
        Ok(())
    }
    fn frame(&mut self, _record: &FrameRecord) -> Result<(), SimError> {
        Ok(())
    }
}

/// A recorder that keeps nothing.
impl Recorder for () {}

impl<R: Recorder + ?Sized> Recorder for &mut R {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        (**self).step(record)
    }
    fn frame(&mut self, record: &FrameRecord) -> Result<(), SimError> {
        (**self).frame(record)
    }
}

/// Compact per-step trace kept for metrics and the stability verdict.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub t_s: Vec<f64>,
    pub pan_rad: Vec<f64>,
    pub tilt_rad: Vec<f64>,
    pub target_pan_rad: Vec<f64>,
    pub target_tilt_rad: Vec<f64>,
    pub gaze_error_rad: Vec<f64>,
    pub saturated: Vec<bool>,
}

/// Frame counters and latencies.
#[derive(Debug, Clone, Default)]
pub struct FrameStats {
    pub frames: u64,
    pub dropped: u64,
    /// Processed frames in which the target was not found.
    pub lost: u64,
    /// Capture times of frames that lost the target.
    pub lost_at_s: Vec<f64>,
    /// Capture times of processed frames.
    pub processed_at_s: Vec<f64>,
    /// Arrivals older than a measurement already applied (out of order), ignored.
    pub stale: u64,
    /// Latency of every processed frame, s.
    pub latencies_s: Vec<f64>,
    /// Wall-clock pipeline time of every processed frame, s (measured sources only).
    pub processing_s: Vec<f64>,
    /// Time the first measurement arrived, s.
    pub first_arrival_s: Option<f64>,
}

/// What a finished run hands back.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub trace: Trace,
    pub frames: FrameStats,
    /// The run was stopped early because a state grew past [`DIVERGENCE_LIMIT`].
    pub diverged_at_s: Option<f64>,
}

/// A position beyond this magnitude (rad or zoom) is called diverged; the run stops there
/// before the numbers overflow.
pub const DIVERGENCE_LIMIT: f64 = 1e6;

/// Runs a scenario to its end with the given measurement source.
pub fn run(
    scenario: &Scenario,
    source: &mut dyn MeasurementSource,
    recorder: &mut dyn Recorder,
) -> Result<RunOutcome, SimError> {
    let dt = scenario.dt_s;
    let steps = scenario.steps();
    let frame_period = scenario.camera.frame_period_s();
    let rig = {
        let mut rig = scenario.camera.rig;
        rig.head_position = scenario.head_position_m;
        rig
    };
    let trajectory = &scenario.object.trajectory;
    let mut axes = [
        AxisModel::new(&scenario.axes.pan),
        AxisModel::new(&scenario.axes.tilt),
        AxisModel::new(&scenario.axes.zoom),
    ];
    let mut outer = OuterController::new(
        &scenario.outer,
        &scenario.axes,
        rig.intrinsics,
        scenario.object.radius_m,
        frame_period,
    );
    let mut latency = LatencyModel::new(&scenario.latency, scenario.seed);
    let mut delay = DelayLine::new(scenario.latency.processing);
    let mut poses: Vec<HeadPose> = Vec::with_capacity(steps as usize + 1);
    let mut trace = Trace::default();
    let mut stats = FrameStats::default();
    let mut frame: u64 = 0;
    let mut next_frame_step: u64 = 0;
    let mut last_applied_capture: Option<u64> = None;
    let mut in_use: Option<(f64, f64, f64, f64, bool)> = None; // err_x, err_y, latency, depth, ok
    let mut diverged_at_s = None;

    for n in 0..=steps {
        let t = n as f64 * dt;
        let pose = HeadPose {
            pan: axes[0].position(),
            tilt: axes[1].position(),
            zoom: axes[2].position(),
        };
        poses.push(pose);
        let object = trajectory.position(t);

        if n == next_frame_step {
            stats.frames += 1;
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
                truth: FrameTruth::of(&rig, &pose, &object),
                stage_times_s: Vec::new(),
            };
            if delay.busy(n) {
                stats.dropped += 1;
                record.dropped = true;
            } else {
                let pose_at = |s: f64| {
                    let i = ((s / dt).floor().max(0.0) as usize).min(poses.len() - 1);
                    poses[i]
                };
                let object_at = |s: f64| trajectory.position(s);
                let capture = Capture {
                    frame,
                    t_s: t,
                    object,
                    pose,
                    object_at: &object_at,
                    pose_at: &pose_at,
                };
                let obs = source.observe(&capture)?;
                let tau = latency.next(frame, obs.processing_s)?;
                stats.latencies_s.push(tau);
                stats.processed_at_s.push(t);
                if let Some(p) = obs.processing_s {
                    stats.processing_s.push(p);
                }
                if obs.measurement.is_none() {
                    stats.lost += 1;
                    stats.lost_at_s.push(t);
                }
                record.latency_s = tau;
                record.processing_s = obs.processing_s.unwrap_or(f64::NAN);
                record.found = obs.measurement.is_some();
                if let Some(m) = &obs.measurement {
                    record.err_x_px = m.err_x_px;
                    record.err_y_px = m.err_y_px;
                    record.depth_m = m.depth_m().unwrap_or(f64::NAN);
                }
                record.truth = obs.truth;
                record.stage_times_s = obs.stage_times_s;
                delay.push(InFlight {
                    frame,
                    capture_step: n,
                    arrival_step: n.saturating_add(latency_steps(tau, dt)),
                    latency_s: tau,
                    pose_at_capture: pose,
                    measurement: obs.measurement,
                });
            }
            recorder.frame(&record)?;
            frame += 1;
            next_frame_step = ((frame as f64 * frame_period) / dt - 1e-9).ceil() as u64;
        }

        while let Some(item) = delay.pop_arrived(n) {
            if last_applied_capture.is_some_and(|c| item.capture_step < c) {
                stats.stale += 1;
                continue;
            }
            last_applied_capture = Some(item.capture_step);
            stats.first_arrival_s.get_or_insert(t);
            in_use = Some(match &item.measurement {
                Some(m) => {
                    outer.update(&item.pose_at_capture, m);
                    (
                        m.err_x_px,
                        m.err_y_px,
                        item.latency_s,
                        m.depth_m().unwrap_or(f64::NAN),
                        true,
                    )
                }
                None => (f64::NAN, f64::NAN, item.latency_s, f64::NAN, false),
            });
        }

        let sp = outer.setpoints();
        let (target_pan, target_tilt) = bearing(&scenario.head_position_m, &object);
        let gaze_error = gaze_error(&pose, &scenario.head_position_m, &object);
        let saturated = axes.iter().any(AxisModel::saturated);
        let (err_x, err_y, lat, depth, ok) =
            in_use.unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN, false));
        trace.t_s.push(t);
        trace.pan_rad.push(pose.pan);
        trace.tilt_rad.push(pose.tilt);
        trace.target_pan_rad.push(target_pan);
        trace.target_tilt_rad.push(target_tilt);
        trace.gaze_error_rad.push(gaze_error);
        trace.saturated.push(saturated);
        if n % u64::from(scenario.log.every_n_steps) == 0 || n == steps {
            recorder.step(&StepRecord {
                t_s: t,
                pan_rad: pose.pan,
                tilt_rad: pose.tilt,
                zoom: pose.zoom,
                target_pan_rad: target_pan,
                target_tilt_rad: target_tilt,
                pan_setpoint_rad: sp.pan,
                tilt_setpoint_rad: sp.tilt,
                zoom_setpoint: sp.zoom,
                err_x_px: err_x,
                err_y_px: err_y,
                latency_s: lat,
                measurement_ok: ok,
                gaze_error_rad: gaze_error,
                depth_m: depth,
                saturated,
            })?;
        }
        if n == steps {
            break;
        }

        for (axis, setpoint) in axes.iter_mut().zip([sp.pan, sp.tilt, sp.zoom]) {
            axis.step(setpoint, dt);
        }
        for (axis, name) in axes.iter().zip(["pan", "tilt", "zoom"]) {
            let s = axis.state();
            if !s.is_finite() {
                return Err(SimError::NumericalBreakdown {
                    t_s: t + dt,
                    state: format!("{name} axis: {s:?} (setpoint {sp:?})"),
                });
            }
            if s.position.abs() > DIVERGENCE_LIMIT {
                diverged_at_s = Some(t + dt);
            }
        }
        if diverged_at_s.is_some() {
            break;
        }
    }
    Ok(RunOutcome {
        trace,
        frames: stats,
        diverged_at_s,
    })
}

/// Angle between the gaze direction and the direction from the head to the object, rad.
pub fn gaze_error(pose: &HeadPose, head: &Point3<f64>, object: &Point3<f64>) -> f64 {
    let gaze = pose.camera_to_world() * nalgebra::Vector3::z();
    let to = object - head;
    // atan2 of the cross and dot products keeps precision near zero (acos does not).
    gaze.cross(&to).norm().atan2(gaze.dot(&to))
}
