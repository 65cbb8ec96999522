//! The framework around the law: the pixel error to angle conversion, the clamp into the
//! axes' position ranges, and the zoom law.

use super::law::{angular_error, Arrival, Law, LawError, Setpoints};
use crate::model::{Outer, ZoomModeKind};
use vision::camera::{HeadPose, Intrinsics};
use vision::measurement::Measurement;

/// The outer loop of a run: the scenario's law for pan and tilt, the zoom law, the clamps.
pub struct OuterController {
    config: Outer,
    law: Box<dyn Law>,
    intrinsics: Intrinsics,
    object_radius_m: f64,
    limits: [(f64, f64); 3],
    setpoints: Setpoints,
}

impl OuterController {
    /// `initial` are the axes' starting positions (the setpoints before any measurement).
    pub fn new(
        config: &Outer,
        law: Box<dyn Law>,
        limits: [(f64, f64); 3],
        initial: Setpoints,
        intrinsics: Intrinsics,
        object_radius_m: f64,
    ) -> Self {
        Self {
            config: config.clone(),
            law,
            intrinsics,
            object_radius_m,
            limits,
            setpoints: initial,
        }
    }

    /// Setpoints in force now.
    pub fn setpoints(&self) -> Setpoints {
        self.setpoints
    }

    /// The pan/tilt law.
    pub fn law(&self) -> &dyn Law {
        self.law.as_ref()
    }

    fn apply(&mut self, pan_tilt: Option<[f64; 2]>) {
        if let Some([pan, tilt]) = pan_tilt {
            self.setpoints.pan = pan.clamp(self.limits[0].0, self.limits[0].1);
            self.setpoints.tilt = tilt.clamp(self.limits[1].0, self.limits[1].1);
        }
    }

    /// Applies one arrived frame: `measurement` is `None` when it lost the target.
    pub fn arrive(
        &mut self,
        t_s: f64,
        t_capture_s: f64,
        latency_s: f64,
        pose_at_capture: &HeadPose,
        pose_now: &HeadPose,
        measurement: Option<&Measurement>,
    ) -> Result<(), LawError> {
        let error_rad = measurement
            .map(|m| angular_error(&self.config, &self.intrinsics, pose_at_capture.zoom, m));
        let arrival = Arrival {
            t_s,
            t_capture_s,
            latency_s,
            pose_at_capture: *pose_at_capture,
            pose_now: *pose_now,
            measurement,
            error_rad,
        };
        let update = self.law.update(&arrival)?;
        self.apply(update);
        if let Some(z) = measurement.and_then(|m| self.desired_zoom(pose_at_capture.zoom, m)) {
            let (lo, hi) = self.limits[2];
            let zc = pose_at_capture.zoom;
            self.setpoints.zoom = (zc + self.config.zoom.kp * (z - zc)).clamp(lo, hi);
        }
        Ok(())
    }

    /// Gives the law its per-step call.
    pub fn tick(&mut self, t_s: f64, pose: &HeadPose) -> Result<(), LawError> {
        let update = self.law.tick(t_s, pose)?;
        self.apply(update);
        Ok(())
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

/// Each expectation is written from the formula in the docs (`docs`, the module comments),
/// not from the code's own output.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::*;
    use crate::model::{Outer, PixelToAngleKind, ZoomModeKind};
    use crate::scenario::ZoomLaw;
    use nalgebra::Point2;
    use vision::camera::{HeadPose, Intrinsics};
    use vision::measurement::Measurement;

    fn intrinsics() -> Intrinsics {
        Intrinsics::from_hfov(640, 480, 48f64.to_radians())
    }

    fn seen(err_x_px: f64, err_y_px: f64, radius_px: f64) -> Measurement {
        Measurement {
            left_px: Point2::new(320.0 + err_x_px, 240.0 + err_y_px),
            right_px: None,
            err_x_px,
            err_y_px,
            disparity_px: None,
            position_m: None,
            radius_px,
            confidence: 1.0,
        }
    }

    fn pose(pan: f64, tilt: f64, zoom: f64) -> HeadPose {
        HeadPose { pan, tilt, zoom }
    }

    #[test]
    fn law_parameter_errors_name_the_params_table_or_the_field() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct P {
            gain: f64,
        }
        let e = parse_params::<P>(&toml::Table::new()).unwrap_err();
        assert_eq!(e.field, "params", "a missing field is the table's error");
        assert!(e.message.contains("missing field `gain`"), "{}", e.message);
        let wrong: toml::Table = toml::from_str("gain = \"x\"").unwrap();
        assert_eq!(parse_params::<P>(&wrong).unwrap_err().field, "params.gain");
        let extra: toml::Table = toml::from_str("gain = 1.0\nextra = 2").unwrap();
        assert_eq!(parse_params::<P>(&extra).unwrap_err().field, "params.extra");
    }

    #[test]
    fn a_boxed_law_forwards_every_call() {
        use crate::control::Paper;
        let mut boxed: Box<dyn Law> = Box::new(Paper { kp: 0.7 });
        assert_eq!(boxed.tick(0.0, &pose(0.0, 0.0, 1.0)), Ok(None));
    }

    #[test]
    fn calibrated_pixel_to_angle_uses_the_calibration_zoom_not_the_current_one() {
        let k = intrinsics();
        let outer = Outer {
            pixel_to_angle: PixelToAngleKind::Calibrated,
            calibration_zoom: 2.0,
            ..Outer::default()
        };
        let m = seen(50.0, -30.0, 10.0);
        // f = focal_wide * calibration_zoom whatever the zoom at capture (here 5).
        let f = k.focal_wide_px * 2.0;
        let want = [(50.0 / f).atan(), (30.0 / f).atan()];
        let got = angular_error(&outer, &k, 5.0, &m);
        assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
        // current_focal: f = focal_wide * zoom at capture.
        let current = Outer::default();
        let f5 = k.focal_wide_px * 5.0;
        let got = angular_error(&current, &k, 5.0, &m);
        assert!((got[0] - (50.0 / f5).atan()).abs() < 1e-12);
        assert!((got[1] - (30.0 / f5).atan()).abs() < 1e-12);
    }

    fn controller(outer: Outer, law: Box<dyn Law>) -> OuterController {
        OuterController::new(
            &outer,
            law,
            [(-3.0, 3.0), (-1.5, 1.5), (1.0, 18.0)],
            Setpoints {
                pan: 0.0,
                tilt: 0.0,
                zoom: 1.0,
            },
            intrinsics(),
            0.1,
        )
    }

    #[test]
    fn zoom_size_mode_scales_the_zoom_at_capture_by_the_radius_ratio() {
        let outer = Outer {
            zoom: ZoomLaw {
                mode: ZoomModeKind::Size,
                kp: 0.5,
                target_radius_px: 40.0,
            },
            ..Outer::default()
        };
        let mut c = controller(outer, Box::new(Paper { kp: 1.0 }));
        // At zoom 2 the target is 10 px: the zoom giving 40 px is 2 * 40 / 10 = 8; the
        // setpoint moves kp = 0.5 of the way from the zoom at capture: 2 + 0.5 (8 - 2) = 5.
        let m = seen(0.0, 0.0, 10.0);
        c.arrive(
            1.0,
            0.5,
            0.5,
            &pose(0.0, 0.0, 2.0),
            &pose(0.0, 0.0, 3.0),
            Some(&m),
        )
        .unwrap();
        assert!(
            (c.setpoints().zoom - 5.0).abs() < 1e-12,
            "{:?}",
            c.setpoints()
        );
        // 80 px at zoom 4: desired 2, setpoint 4 + 0.5 (2 - 4) = 3.
        let m = seen(0.0, 0.0, 80.0);
        c.arrive(
            2.0,
            1.5,
            0.5,
            &pose(0.0, 0.0, 4.0),
            &pose(0.0, 0.0, 1.0),
            Some(&m),
        )
        .unwrap();
        assert!(
            (c.setpoints().zoom - 3.0).abs() < 1e-12,
            "{:?}",
            c.setpoints()
        );
    }

    #[test]
    fn zoom_depth_mode_gives_the_target_its_reference_radius() {
        let outer = Outer {
            zoom: ZoomLaw {
                mode: ZoomModeKind::Depth,
                kp: 1.0,
                target_radius_px: 40.0,
            },
            ..Outer::default()
        };
        let mut c = controller(outer, Box::new(Paper { kp: 1.0 }));
        let mut m = seen(0.0, 0.0, 10.0);
        m.position_m = Some(nalgebra::Point3::new(0.0, 0.0, 6.0));
        // r = f_wide zoom R / Z = 40 px  =>  zoom = 40 Z / (R f_wide), here R = 0.1 m, Z = 6 m.
        let want = 40.0 * 6.0 / (0.1 * intrinsics().focal_wide_px);
        c.arrive(
            1.0,
            0.5,
            0.5,
            &pose(0.0, 0.0, 2.0),
            &pose(0.0, 0.0, 3.0),
            Some(&m),
        )
        .unwrap();
        assert!(
            (c.setpoints().zoom - want).abs() < 1e-9,
            "{:?} vs {want}",
            c.setpoints()
        );
    }

    #[test]
    fn a_target_of_no_size_or_no_depth_leaves_the_zoom_alone() {
        for mode in [ZoomModeKind::Size, ZoomModeKind::Depth] {
            let outer = Outer {
                zoom: ZoomLaw {
                    mode,
                    kp: 1.0,
                    target_radius_px: 40.0,
                },
                ..Outer::default()
            };
            let c = controller(outer, Box::new(Paper { kp: 1.0 }));
            // radius 0 px (size: the ratio is infinite), depth 0 m (depth: zoom 0)
            let mut m = seen(0.0, 0.0, 0.0);
            m.position_m = Some(nalgebra::Point3::new(0.0, 0.0, 0.0));
            assert_eq!(c.desired_zoom(2.0, &m), None, "{mode:?}");
            // and a positive one is used
            m.radius_px = 10.0;
            m.position_m = Some(nalgebra::Point3::new(0.0, 0.0, 6.0));
            assert!(c.desired_zoom(2.0, &m).is_some_and(|z| z > 0.0), "{mode:?}");
        }
    }

    #[test]
    fn look_at_aims_at_the_pose_at_capture_plus_the_error() {
        let mut c = controller(Outer::default(), Box::new(LookAt { kp: 0.5 }));
        let k = intrinsics();
        let m = seen(40.0, 20.0, 10.0);
        let (at_capture, now) = (pose(0.2, -0.1, 1.0), pose(0.7, 0.3, 1.0));
        c.arrive(1.0, 0.6, 0.4, &at_capture, &now, Some(&m))
            .unwrap();
        let f = k.focal_wide_px;
        let want_pan = 0.2 + 0.5 * (40.0 / f).atan();
        let want_tilt = -0.1 - 0.5 * (20.0 / f).atan();
        let sp = c.setpoints();
        assert!((sp.pan - want_pan).abs() < 1e-12, "{sp:?} vs {want_pan}");
        assert!((sp.tilt - want_tilt).abs() < 1e-12, "{sp:?} vs {want_tilt}");
        // A lost frame keeps the setpoints.
        c.arrive(2.0, 1.6, 0.4, &now, &now, None).unwrap();
        assert_eq!(c.setpoints(), sp);
    }

    #[test]
    fn setpoints_are_clamped_into_the_axis_ranges() {
        let mut c = controller(Outer::default(), Box::new(Paper { kp: 100.0 }));
        let m = seen(300.0, -200.0, 10.0);
        c.arrive(
            1.0,
            0.5,
            0.5,
            &pose(0.0, 0.0, 1.0),
            &pose(0.0, 0.0, 1.0),
            Some(&m),
        )
        .unwrap();
        let sp = c.setpoints();
        assert_eq!((sp.pan, sp.tilt), (3.0, 1.5));
        let m = seen(-300.0, 200.0, 10.0);
        c.arrive(
            2.0,
            1.5,
            0.5,
            &pose(0.0, 0.0, 1.0),
            &pose(0.0, 0.0, 1.0),
            Some(&m),
        )
        .unwrap();
        let sp = c.setpoints();
        assert_eq!((sp.pan, sp.tilt), (-3.0, -1.5));
    }
}
