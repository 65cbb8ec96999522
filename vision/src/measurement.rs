//! What a vision pipeline (or the ideal camera) reports about the target in one stereo frame.

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

/// Target measurement in one stereo frame. Pixel errors are measured from the principal point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Target image position in the left image, pixels.
    pub left_px: Point2<f64>,
    /// Target image position in the right image, when matched.
    pub right_px: Option<Point2<f64>>,
    /// Horizontal pixel error of the cyclopean (left/right mean) image from the principal point;
    /// the left image alone when there is no match. Positive: target right of the optical axis.
    pub err_x_px: f64,
    /// Vertical pixel error, positive when the target is below the optical axis.
    pub err_y_px: f64,
    /// Disparity `x_L - x_R`, pixels, when matched.
    pub disparity_px: Option<f64>,
    /// Target position in left-camera coordinates by eq. 8-11, metres, when matched.
    pub position_m: Option<Point3<f64>>,
    /// Apparent radius of the target in the left image, pixels.
    pub radius_px: f64,
    /// Confidence in [0, 1].
    pub confidence: f64,
}

impl Measurement {
    /// Builds a measurement from left/right image positions, filling errors, disparity and
    /// position from the camera model so every source computes them the same way.
    pub fn from_stereo(
        intrinsics: &crate::camera::Intrinsics,
        zoom: f64,
        baseline_m: f64,
        left_px: Point2<f64>,
        right_px: Option<Point2<f64>>,
        radius_px: f64,
        confidence: f64,
    ) -> Self {
        let (err_x_px, err_y_px) = match right_px {
            Some(r) => (
                0.5 * (left_px.x + r.x) - intrinsics.cx,
                0.5 * (left_px.y + r.y) - intrinsics.cy,
            ),
            None => (left_px.x - intrinsics.cx, left_px.y - intrinsics.cy),
        };
        let disparity_px = right_px.map(|r| left_px.x - r.x);
        let position_m = right_px
            .and_then(|r| crate::camera::triangulate(intrinsics, zoom, baseline_m, &left_px, r.x));
        Self {
            left_px,
            right_px,
            err_x_px,
            err_y_px,
            disparity_px,
            position_m,
            radius_px,
            confidence,
        }
    }

    /// Depth of the target (left camera `Z`), metres, when triangulated.
    pub fn depth_m(&self) -> Option<f64> {
        self.position_m.map(|p| p.z)
    }
}
