//! Pinhole camera with zoom, and the rectified stereo rig on a pan-tilt head.
//!
//! One model serves the ideal (analytic) measurement, the renderer and triangulation, so the
//! three can never disagree about where a point lands in the image.
//!
//! # Frames and conventions
//! * **World**: right-handed, metres. `+X` right (east), `+Y` forward (north), `+Z` up.
//! * **Head**: the pan axis is the world `+Z` axis through the head's position; the tilt axis is
//!   carried by the pan stage (rotation order: pan first, then tilt). `pan = 0, tilt = 0` looks
//!   along `+Y`. Positive pan turns the gaze toward `+X` (to the right, seen from above: clockwise);
//!   positive tilt raises the gaze toward `+Z`. Both optical centres lie on the tilt axis, at
//!   `-T/2` (left) and `+T/2` (right) along the head's right vector (simplification: real heads
//!   have small offsets between the axes and the optical centres).
//! * **Camera**: OpenCV convention, `x` right, `y` down, `z` forward along the optical axis.
//! * **Image**: pixel `(u, v)`, origin at the top-left corner of the top-left pixel, `u` to the
//!   right, `v` down; pixel `(i, j)` covers `[i, i+1) x [j, j+1)`, so its centre is `(i+0.5, j+0.5)`.
//!
//! A target right of the optical axis has `u > cx` (pan must increase); a target above has
//! `v < cy` (tilt must increase).

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Intrinsics of one camera at zoom 1 plus the zoom factor currently applied.
///
/// Simplification: the focal length is proportional to the zoom factor and the principal point
/// does not move with zoom (real zoom lenses drift by a few pixels).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length in pixels at zoom 1 (the wide end).
    pub focal_wide_px: f64,
    /// Principal point, pixels.
    pub cx: f64,
    /// Principal point, pixels.
    pub cy: f64,
    /// Radial distortion `k1` in normalised coordinates (0 = ideal pinhole).
    pub k1: f64,
    /// Radial distortion `k2` in normalised coordinates.
    pub k2: f64,
}

impl Intrinsics {
    /// Intrinsics from the image size and the horizontal field of view at the wide end,
    /// principal point at the image centre, no distortion.
    pub fn from_hfov(width: u32, height: u32, hfov_wide_rad: f64) -> Self {
        let focal_wide_px = 0.5 * width as f64 / (0.5 * hfov_wide_rad).tan();
        Self {
            width,
            height,
            focal_wide_px,
            cx: 0.5 * width as f64,
            cy: 0.5 * height as f64,
            k1: 0.0,
            k2: 0.0,
        }
    }

    /// Focal length in pixels at the given zoom factor (1 = wide).
    pub fn focal_px(&self, zoom: f64) -> f64 {
        self.focal_wide_px * zoom
    }

    /// Horizontal field of view at the given zoom, radians.
    pub fn hfov(&self, zoom: f64) -> f64 {
        2.0 * (0.5 * self.width as f64 / self.focal_px(zoom)).atan()
    }

    fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        if self.k1 == 0.0 && self.k2 == 0.0 {
            return (x, y);
        }
        let r2 = x * x + y * y;
        let s = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        (x * s, y * s)
    }

    /// Inverse of [`Self::distort`] by fixed-point iteration (converges for moderate distortion).
    fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        if self.k1 == 0.0 && self.k2 == 0.0 {
            return (xd, yd);
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..20 {
            let r2 = x * x + y * y;
            let s = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
            x = xd / s;
            y = yd / s;
        }
        (x, y)
    }

    /// Projects a point in camera coordinates to pixels; `None` behind the camera.
    pub fn project(&self, zoom: f64, p_cam: &Point3<f64>) -> Option<Point2<f64>> {
        if p_cam.z <= 1e-9 {
            return None;
        }
        let (x, y) = self.distort(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        let f = self.focal_px(zoom);
        Some(Point2::new(self.cx + f * x, self.cy + f * y))
    }

    /// Unit ray in camera coordinates through a pixel position.
    pub fn back_project(&self, zoom: f64, pixel: &Point2<f64>) -> Vector3<f64> {
        let f = self.focal_px(zoom);
        let (x, y) = self.undistort((pixel.x - self.cx) / f, (pixel.y - self.cy) / f);
        Vector3::new(x, y, 1.0).normalize()
    }

    /// Whether a pixel position lies inside the image.
    pub fn in_image(&self, pixel: &Point2<f64>) -> bool {
        pixel.x >= 0.0
            && pixel.y >= 0.0
            && pixel.x < self.width as f64
            && pixel.y < self.height as f64
    }
}

/// Orientation of the pan-tilt head, radians, plus its zoom factor.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HeadPose {
    /// Pan angle, radians (positive turns right).
    pub pan: f64,
    /// Tilt angle, radians (positive looks up).
    pub tilt: f64,
    /// Zoom factor (1 = wide).
    pub zoom: f64,
}

impl HeadPose {
    /// Rotation from camera coordinates to world coordinates (columns: camera x, y, z in world).
    pub fn camera_to_world(&self) -> Rotation3<f64> {
        let (sp, cp) = self.pan.sin_cos();
        let forward = self.gaze();
        let right = Vector3::new(cp, -sp, 0.0);
        let down = forward.cross(&right);
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]))
    }

    /// The gaze direction (the optical axis, `camera_to_world * z`), a unit vector.
    pub fn gaze(&self) -> Vector3<f64> {
        let (sp, cp) = self.pan.sin_cos();
        let (st, ct) = self.tilt.sin_cos();
        Vector3::new(sp * ct, cp * ct, st)
    }
}

/// Pan and tilt (radians) that point the gaze from `from` at `to`.
pub fn bearing(from: &Point3<f64>, to: &Point3<f64>) -> (f64, f64) {
    let d = to - from;
    let pan = d.x.atan2(d.y);
    let tilt = d.z.atan2(d.x.hypot(d.y));
    (pan, tilt)
}

/// Which camera of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Eye {
    /// The camera at `-T/2` along the head's right vector.
    Left,
    /// The camera at `+T/2` along the head's right vector.
    Right,
}

/// Two identical, rectified cameras with parallel optical axes on a common pan-tilt head.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StereoRig {
    /// Shared intrinsics of both cameras.
    pub intrinsics: Intrinsics,
    /// Baseline `T` between the optical centres, metres.
    pub baseline_m: f64,
    /// Intersection of the pan and tilt axes in the world, metres.
    pub head_position: Point3<f64>,
}

/// A world point expressed in one camera of the rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoView {
    /// Point in left-camera coordinates.
    pub left: Point3<f64>,
    /// Point in right-camera coordinates.
    pub right: Point3<f64>,
}

impl StereoRig {
    /// Optical centre of one camera in world coordinates.
    pub fn optical_centre(&self, pose: &HeadPose, eye: Eye) -> Point3<f64> {
        let right = pose.camera_to_world() * Vector3::x();
        let half = 0.5 * self.baseline_m;
        match eye {
            Eye::Left => self.head_position - right * half,
            Eye::Right => self.head_position + right * half,
        }
    }

    /// A world point in the coordinates of one camera.
    pub fn world_to_camera(&self, pose: &HeadPose, eye: Eye, p: &Point3<f64>) -> Point3<f64> {
        let r = pose.camera_to_world();
        let c = self.optical_centre(pose, eye);
        Point3::from(r.inverse() * (p - c))
    }

    /// A world point in both cameras.
    pub fn view(&self, pose: &HeadPose, p: &Point3<f64>) -> StereoView {
        StereoView {
            left: self.world_to_camera(pose, Eye::Left, p),
            right: self.world_to_camera(pose, Eye::Right, p),
        }
    }

    /// Projects a world point into one image.
    pub fn project(&self, pose: &HeadPose, eye: Eye, p: &Point3<f64>) -> Option<Point2<f64>> {
        let pc = self.world_to_camera(pose, eye, p);
        self.intrinsics.project(pose.zoom, &pc)
    }

    /// Disparity `d = f T / Z` of a point at depth `Z` (metres) at the given zoom.
    pub fn disparity_at_depth(&self, zoom: f64, depth_m: f64) -> f64 {
        self.intrinsics.focal_px(zoom) * self.baseline_m / depth_m
    }
}

/// 3-D position in left-camera coordinates from a rectified correspondence, eq. 8-11 of the paper:
/// `X = x T/d`, `Y = y T/d`, `Z = f T/d`, `d = x_L - x_R`, with `x, y` measured from the
/// principal point. `None` for a non-positive disparity (point at or beyond infinity).
pub fn triangulate(
    intrinsics: &Intrinsics,
    zoom: f64,
    baseline_m: f64,
    left_px: &Point2<f64>,
    right_px_x: f64,
) -> Option<Point3<f64>> {
    let d = left_px.x - right_px_x;
    if d <= 0.0 || !d.is_finite() {
        return None;
    }
    let x = left_px.x - intrinsics.cx;
    let y = left_px.y - intrinsics.cy;
    let k = baseline_m / d;
    Some(Point3::new(x * k, y * k, intrinsics.focal_px(zoom) * k))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig() -> StereoRig {
        StereoRig {
            intrinsics: Intrinsics::from_hfov(640, 480, 48f64.to_radians()),
            baseline_m: 0.12,
            head_position: Point3::origin(),
        }
    }

    #[test]
    fn hfov_roundtrip() {
        let k = Intrinsics::from_hfov(640, 480, 48f64.to_radians());
        assert!((k.hfov(1.0) - 48f64.to_radians()).abs() < 1e-12);
        assert!(k.hfov(18.0) < k.hfov(1.0) / 10.0);
    }

    #[test]
    fn point_right_of_gaze_lands_right_of_centre_and_pan_centres_it() {
        let rig = rig();
        let p = Point3::new(1.0, 5.0, 0.0);
        let pose = HeadPose {
            pan: 0.0,
            tilt: 0.0,
            zoom: 1.0,
        };
        let uv = rig.project(&pose, Eye::Left, &p).unwrap();
        assert!(uv.x > rig.intrinsics.cx);
        let (pan, tilt) = bearing(&rig.head_position, &p);
        assert!(pan > 0.0 && tilt.abs() < 1e-12);
        let pose = HeadPose {
            pan,
            tilt,
            zoom: 1.0,
        };
        let l = rig.project(&pose, Eye::Left, &p).unwrap();
        let r = rig.project(&pose, Eye::Right, &p).unwrap();
        // Cyclopean (mean) image is at the principal point when the head looks at the point.
        assert!((0.5 * (l.x + r.x) - rig.intrinsics.cx).abs() < 1e-9);
        assert!((l.y - rig.intrinsics.cy).abs() < 1e-9);
    }

    #[test]
    fn point_above_gaze_lands_above_centre() {
        let rig = rig();
        let p = Point3::new(0.0, 5.0, 1.0);
        let pose = HeadPose {
            pan: 0.0,
            tilt: 0.0,
            zoom: 1.0,
        };
        let uv = rig.project(&pose, Eye::Left, &p).unwrap();
        assert!(uv.y < rig.intrinsics.cy);
        let (_, tilt) = bearing(&rig.head_position, &p);
        assert!(tilt > 0.0);
    }

    #[test]
    fn disparity_and_triangulation_agree_with_depth() {
        let rig = rig();
        let p = Point3::new(0.3, 4.0, -0.2);
        let pose = HeadPose {
            pan: 0.1,
            tilt: -0.05,
            zoom: 3.0,
        };
        let view = rig.view(&pose, &p);
        let l = rig.project(&pose, Eye::Left, &p).unwrap();
        let r = rig.project(&pose, Eye::Right, &p).unwrap();
        let d = l.x - r.x;
        assert!((d - rig.disparity_at_depth(pose.zoom, view.left.z)).abs() < 1e-9);
        assert!((l.y - r.y).abs() < 1e-9, "rectified: same row");
        let x = triangulate(&rig.intrinsics, pose.zoom, rig.baseline_m, &l, r.x).unwrap();
        assert!((x - view.left).norm() < 1e-9);
    }

    #[test]
    fn back_projection_inverts_projection_with_distortion() {
        let mut k = Intrinsics::from_hfov(640, 480, 48f64.to_radians());
        k.k1 = -0.05;
        k.k2 = 0.01;
        let p = Point3::new(0.4, -0.3, 2.0);
        let uv = k.project(2.0, &p).unwrap();
        let ray = k.back_project(2.0, &uv);
        assert!((ray - p.coords.normalize()).norm() < 1e-9);
    }
}
