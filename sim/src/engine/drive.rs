//! One camera's drive: its pan, tilt and zoom axes and what the loop keeps of how well it
//! looks at the target. A shared head has one drive (the head's); a head whose cameras move
//! apart has one per camera. The outer laws that give the drives their setpoints are the
//! loop's (see [`super::coupling`]).

use super::gaze::StepGeometry;
use super::history::{ErrorStats, Trace, TraceSample};
use crate::axis::AxisModel;
use crate::control::{Law, OuterController, Setpoints};
use crate::model::{Axes, Outer};
use nalgebra::Point3;
use vision::camera::{Eye, HeadPose, Intrinsics};
use vision::head::{Head, Mount, PairPose};

/// Where a drive's pan and tilt turn about: the point and, for a turned mount, the mount.
#[derive(Debug, Clone, Copy)]
pub(super) enum Pivot {
    /// A shared head's axes, upright at this point.
    Head(Point3<f64>),
    /// A camera's own mount.
    Mount(Mount),
    /// A camera on a vergence head's bar: it tilts with the bar, then pans (its bearing is
    /// tilt-then-pan, from its optical centre).
    Bar(Eye),
}

/// Where a drive's camera points, and how far from the target, at one step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sight {
    pub target_pan_rad: f64,
    pub target_tilt_rad: f64,
    pub gaze_error_rad: f64,
}

pub(super) struct CameraDrive {
    pub axes: [AxisModel; 3],
    pub trace: Trace,
    pub errors: ErrorStats,
    pivot: Pivot,
    /// The last step's bearing and gaze trigonometry, reused where nothing moved.
    geometry: StepGeometry,
}

/// An outer law over `axes` (their ranges and starting setpoints).
pub(super) fn outer_controller(
    axes: &Axes,
    outer: &Outer,
    law: Box<dyn Law>,
    intrinsics: Intrinsics,
    object_radius_m: f64,
) -> OuterController {
    let a = axes;
    OuterController::new(
        outer,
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
        intrinsics,
        object_radius_m,
    )
}

impl CameraDrive {
    pub fn new(axes: &Axes, pivot: Pivot) -> Self {
        Self {
            axes: [
                AxisModel::new(&axes.pan),
                AxisModel::new(&axes.tilt),
                AxisModel::new(&axes.zoom),
            ],
            trace: Trace::default(),
            errors: ErrorStats::default(),
            pivot,
            geometry: StepGeometry::default(),
        }
    }

    /// The axes' positions now.
    pub fn pose(&self) -> HeadPose {
        HeadPose {
            pan: self.axes[0].position(),
            tilt: self.axes[1].position(),
            zoom: self.axes[2].position(),
        }
    }

    /// Some axis limit is active.
    pub fn saturated(&self) -> bool {
        self.axes.iter().any(AxisModel::saturated)
    }

    /// The target's bearing from the pivot (in the mount's frame) and the gaze error of `pose`
    /// (this camera's axes of `pair`, on `head`).
    pub fn sight(
        &mut self,
        head: &Head,
        pair: &PairPose,
        pose: &HeadPose,
        object: &Point3<f64>,
    ) -> Sight {
        let (at, object) = match &self.pivot {
            Pivot::Head(at) => (*at, *object),
            Pivot::Mount(m) => (m.position, m.upright_view(object)),
            Pivot::Bar(eye) => return bar_sight(head, pair, *eye, object),
        };
        let (target_pan_rad, target_tilt_rad) = self.geometry.bearing(&at, &object);
        Sight {
            target_pan_rad,
            target_tilt_rad,
            gaze_error_rad: self.geometry.gaze_error(pose, &at, &object),
        }
    }

    /// Keeps step `t_s` for the metrics and the stability verdict.
    pub fn keep(&mut self, t_s: f64, pose: &HeadPose, sight: &Sight, saturated: bool) {
        self.trace.push(TraceSample {
            t_s,
            pan_rad: pose.pan,
            tilt_rad: pose.tilt,
            target_pan_rad: sight.target_pan_rad,
            target_tilt_rad: sight.target_tilt_rad,
            gaze_error_rad: sight.gaze_error_rad,
            saturated,
        });
        self.errors.push(sight.gaze_error_rad);
    }

    /// Moves the axes one step towards `setpoints`.
    pub fn step_axes(&mut self, setpoints: Setpoints, dt: f64) {
        let sp = setpoints;
        for (axis, setpoint) in self.axes.iter_mut().zip([sp.pan, sp.tilt, sp.zoom]) {
            axis.step(setpoint, dt);
        }
    }
}

/// A vergence head's camera: the bar's tilt and the camera's pan that aim it at `object` from
/// its optical centre (the bar upright in the world), and its gaze error.
fn bar_sight(head: &Head, pair: &PairPose, eye: Eye, object: &Point3<f64>) -> Sight {
    let camera = head.eye(pair, eye);
    let to = object - camera.centre;
    Sight {
        target_pan_rad: to.x.atan2(to.y.hypot(to.z)),
        target_tilt_rad: to.z.atan2(to.y),
        gaze_error_rad: super::gaze::angle_to(&camera.gaze(), &camera.centre, object),
    }
}
