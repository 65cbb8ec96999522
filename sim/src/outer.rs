//! The outer (vision) loop: turns an arriving measurement into setpoints for the inner axis
//! loops. Laws: `paper` (setpoint = kp * error, Fig. 2 of the paper, with its steady-state
//! error), `look_at` (setpoint = pose at capture + kp * error) and `pi`
//! (setpoint = kp * error + ki * sum(error * T_frame)). Zoom keeps the target's image size.

use crate::scenario::{Axes, Outer, OuterLawKind, PixelToAngleKind, ZoomModeKind};
use vision::camera::{HeadPose, Intrinsics};
use vision::measurement::Measurement;

/// Inner-loop setpoints for the three axes (radians, radians, zoom factor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoints {
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
}

/// Angular error of the target seen in a measurement, radians (pan positive right, tilt
/// positive up), through the pixel-to-angle conversion the scenario chose.
pub fn angular_error(
    outer: &Outer,
    intrinsics: &Intrinsics,
    zoom_at_capture: f64,
    m: &Measurement,
) -> (f64, f64) {
    let f = match outer.pixel_to_angle {
        PixelToAngleKind::CurrentFocal => intrinsics.focal_px(zoom_at_capture),
        PixelToAngleKind::Calibrated => intrinsics.focal_px(outer.calibration_zoom),
    };
    ((m.err_x_px / f).atan(), -(m.err_y_px / f).atan())
}

/// State of the outer controller.
#[derive(Debug, Clone)]
pub struct OuterController {
    config: Outer,
    intrinsics: Intrinsics,
    object_radius_m: f64,
    frame_period_s: f64,
    limits: [(f64, f64); 3],
    integral: [f64; 2],
    setpoints: Setpoints,
}

impl OuterController {
    pub fn new(
        config: &Outer,
        axes: &Axes,
        intrinsics: Intrinsics,
        object_radius_m: f64,
        frame_period_s: f64,
    ) -> Self {
        Self {
            config: config.clone(),
            intrinsics,
            object_radius_m,
            frame_period_s,
            limits: [
                (axes.pan.min, axes.pan.max),
                (axes.tilt.min, axes.tilt.max),
                (axes.zoom.min, axes.zoom.max),
            ],
            integral: [0.0; 2],
            setpoints: Setpoints {
                pan: axes.pan.initial,
                tilt: axes.tilt.initial,
                zoom: axes.zoom.initial,
            },
        }
    }

    /// Setpoints in force now.
    pub fn setpoints(&self) -> Setpoints {
        self.setpoints
    }

    /// Applies one arrived measurement (taken with the head at `pose`).
    pub fn update(&mut self, pose: &HeadPose, m: &Measurement) -> Setpoints {
        let (e_pan, e_tilt) = angular_error(&self.config, &self.intrinsics, pose.zoom, m);
        let kp = self.config.kp;
        let mut law = |axis: usize, e: f64, at_capture: f64| -> f64 {
            let (lo, hi) = self.limits[axis];
            match self.config.law {
                OuterLawKind::Paper => (kp * e).clamp(lo, hi),
                OuterLawKind::LookAt => (at_capture + kp * e).clamp(lo, hi),
                OuterLawKind::Pi => {
                    let ki = self.config.ki_per_s;
                    let trial = self.integral[axis] + e * self.frame_period_s;
                    let free = kp * e + ki * trial;
                    let held = free.clamp(lo, hi);
                    // Anti-windup: integrate only while the setpoint is not held at a limit.
                    if held == free {
                        self.integral[axis] = trial;
                    }
                    held
                }
            }
        };
        self.setpoints.pan = law(0, e_pan, pose.pan);
        self.setpoints.tilt = law(1, e_tilt, pose.tilt);
        if let Some(z) = self.desired_zoom(pose.zoom, m) {
            let (lo, hi) = self.limits[2];
            self.setpoints.zoom = (pose.zoom + self.config.zoom.kp * (z - pose.zoom)).clamp(lo, hi);
        }
        self.setpoints
    }

    /// Zoom that would give the target its reference image radius.
    fn desired_zoom(&self, zoom_at_capture: f64, m: &Measurement) -> Option<f64> {
        let target = self.config.zoom.target_radius_px;
        match self.config.zoom.mode {
            ZoomModeKind::Off => None,
            // r_px ~ f R / Z with f = f_wide * zoom.
            ZoomModeKind::Depth => m
                .depth_m()
                .filter(|z| *z > 0.0)
                .map(|z| target * z / (self.object_radius_m * self.intrinsics.focal_wide_px)),
            ZoomModeKind::Size => {
                (m.radius_px > 0.0).then(|| zoom_at_capture * target / m.radius_px)
            }
        }
    }
}
