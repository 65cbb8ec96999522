//! One camera's drive: its pan, tilt and zoom axes, the outer law that moves them, and what
//! the loop keeps of how well it looks at the target. A shared head has one drive (the
//! head's); a head whose cameras move apart has one per camera.

use super::gaze::StepGeometry;
use super::history::{ErrorStats, Trace, TraceSample};
use crate::axis::AxisModel;
use crate::control::{Law, OuterController, Setpoints};
use crate::model::{Axes, Outer};
use nalgebra::Point3;
use vision::camera::{HeadPose, Intrinsics};
use vision::head::Mount;

/// Where a drive's pan and tilt turn about: the point and, for a turned mount, the mount.
#[derive(Debug, Clone, Copy)]
pub(super) enum Pivot {
    /// A shared head's axes, upright at this point.
    Head(Point3<f64>),
    /// A camera's own mount.
    Mount(Mount),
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
    pub outer: OuterController,
    pub trace: Trace,
    pub errors: ErrorStats,
    pivot: Pivot,
    /// The last step's bearing and gaze trigonometry, reused where nothing moved.
    geometry: StepGeometry,
}

impl CameraDrive {
    pub fn new(
        axes: &Axes,
        outer: &Outer,
        law: Box<dyn Law>,
        intrinsics: Intrinsics,
        object_radius_m: f64,
        pivot: Pivot,
    ) -> Self {
        let a = axes;
        let outer = OuterController::new(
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
        );
        Self {
            axes: [
                AxisModel::new(&a.pan),
                AxisModel::new(&a.tilt),
                AxisModel::new(&a.zoom),
            ],
            outer,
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

    /// The target's bearing from the pivot (in the mount's frame) and the gaze error of `pose`.
    pub fn sight(&mut self, pose: &HeadPose, object: &Point3<f64>) -> Sight {
        let (at, object) = match &self.pivot {
            Pivot::Head(at) => (*at, *object),
            Pivot::Mount(m) => (m.position, m.upright_view(object)),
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

    /// Moves the axes one step towards the law's setpoints.
    pub fn step_axes(&mut self, dt: f64) {
        let sp = self.outer.setpoints();
        for (axis, setpoint) in self.axes.iter_mut().zip([sp.pan, sp.tilt, sp.zoom]) {
            axis.step(setpoint, dt);
        }
    }
}
