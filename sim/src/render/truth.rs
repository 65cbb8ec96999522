//! What the renderer knows exactly about the target in a frame: the reference a vision stage is
//! scored against (and, until the real pipeline exists, the measurement itself).

use super::conic::SphereImage;
use nalgebra::{Point2, Vector3};
use serde::Serialize;

/// The target as one camera saw it.
///
/// With motion blur, `centre_px` is the mean over the exposure samples of the image of the
/// centre, `centroid_px` the centroid of the time-averaged disk (area-weighted mean of the
/// per-sample ellipse centres) and `radius_px` from the mean area.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EyeTruth {
    /// Image of the sphere centre, pixels; `None` if it is behind the camera.
    pub centre_px: Option<Point2<f64>>,
    /// Centroid of the projected disk (an ellipse off-axis), pixels: the point an ideal blob
    /// detector finds. `None` unless the sphere is wholly in front of the camera plane.
    pub centroid_px: Option<Point2<f64>>,
    /// Radius of the circle with the disk's area, pixels.
    pub radius_px: Option<f64>,
    /// Some of the disk lands on the image (rendered coverage > 0).
    pub in_view: bool,
    /// The whole disk lies inside the image at every exposure sample (its centroid is then
    /// measurable from the image alone).
    pub fully_in_view: bool,
    /// Fraction of the disk's rendered coverage hidden by distractors in front of it.
    pub occluded_fraction: f64,
    /// At least half a pixel of the disk is hidden by a distractor.
    pub occluded: bool,
}

/// Truth for one stereo frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct GroundTruth {
    /// Left camera.
    pub left: EyeTruth,
    /// Right camera.
    pub right: EyeTruth,
    /// `x_L - x_R` of the images of the centre, pixels (= `f T / Z` for the rectified rig).
    pub disparity_px: Option<f64>,
    /// Depth `Z` of the centre in the left camera frame, metres (mean over the exposure).
    pub depth_m: Option<f64>,
}

/// Accumulates the analytic part of [`EyeTruth`] over exposure samples.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct EyeTruthAcc {
    n: usize,
    centre_sum: Vector3<f64>,
    centre_ok: bool,
    area_sum: f64,
    weighted_centroid: Vector3<f64>,
    ellipse_ok: bool,
    inside_ok: bool,
}

impl EyeTruthAcc {
    pub(crate) fn new() -> Self {
        Self {
            centre_ok: true,
            ellipse_ok: true,
            inside_ok: true,
            ..Self::default()
        }
    }

    /// Adds one sample: the image of the target centre and the target's silhouette.
    pub(crate) fn add(
        &mut self,
        centre_image: Option<Point2<f64>>,
        image: &SphereImage,
        width: f64,
        height: f64,
    ) {
        self.n += 1;
        match centre_image {
            Some(p) => self.centre_sum += Vector3::new(p.x, p.y, 0.0),
            None => self.centre_ok = false,
        }
        match image.ellipse() {
            Some(e) => {
                self.area_sum += e.area;
                self.weighted_centroid += Vector3::new(e.centre.x, e.centre.y, 0.0) * e.area;
                let [hx, hy] = e.half_extent;
                self.inside_ok &= e.centre.x - hx >= 0.0
                    && e.centre.x + hx <= width
                    && e.centre.y - hy >= 0.0
                    && e.centre.y + hy <= height;
            }
            None => {
                self.ellipse_ok = false;
                self.inside_ok = false;
            }
        }
    }

    /// Final truth given the rendered coverage of the disk and its part hidden by distractors
    /// (both in pixels, averaged over samples).
    pub(crate) fn finish(&self, coverage: f64, hidden: f64) -> EyeTruth {
        if self.n == 0 {
            return EyeTruth::default();
        }
        let n = self.n as f64;
        let ellipse = self.ellipse_ok && self.area_sum > 0.0;
        let occluded_fraction = if coverage > 0.0 {
            (hidden / coverage).clamp(0.0, 1.0)
        } else {
            0.0
        };
        EyeTruth {
            centre_px: self
                .centre_ok
                .then(|| Point2::new(self.centre_sum.x / n, self.centre_sum.y / n)),
            centroid_px: ellipse.then(|| {
                let c = self.weighted_centroid / self.area_sum;
                Point2::new(c.x, c.y)
            }),
            radius_px: ellipse.then(|| (self.area_sum / n / std::f64::consts::PI).sqrt()),
            in_view: coverage > 0.0,
            fully_in_view: self.inside_ok,
            occluded_fraction,
            occluded: hidden >= 0.5,
        }
    }
}
