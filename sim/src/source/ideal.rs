//! The ideal camera: the object centre projected analytically into both eyes, with seeded
//! Gaussian pixel noise when asked.

use super::interface::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::SimError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vision::camera::{Eye, StereoRig};
use vision::measurement::Measurement;

/// Analytic pinhole projection of the object centre into both cameras, with optional
/// Gaussian pixel noise; no measurement outside the field of view.
pub struct IdealCamera {
    rig: StereoRig,
    object_radius_m: f64,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
}

impl IdealCamera {
    pub fn new(rig: StereoRig, object_radius_m: f64, pixel_noise_px: f64, seed: u64) -> Self {
        Self {
            rig,
            object_radius_m,
            noise: (pixel_noise_px > 0.0)
                .then(|| Normal::new(0.0, pixel_noise_px).expect("sigma > 0")),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6964_6561_6c63_616d),
        }
    }
}

impl MeasurementSource for IdealCamera {
    fn name(&self) -> &str {
        "ideal"
    }

    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError> {
        let truth = FrameTruth::of(&self.rig, &capture.pose, &capture.object);
        let measurement = if truth.in_view {
            let mut jitter = || match &self.noise {
                Some(n) => n.sample(&mut self.rng),
                None => 0.0,
            };
            let mut l = self
                .rig
                .project(&capture.pose, Eye::Left, &capture.object)
                .expect("in view");
            let mut r = self
                .rig
                .project(&capture.pose, Eye::Right, &capture.object)
                .expect("in view");
            l.x += jitter();
            l.y += jitter();
            r.x += jitter();
            r.y = l.y;
            let range = (capture.object - self.rig.optical_centre(&capture.pose, Eye::Left)).norm();
            let f = self.rig.intrinsics.focal_px(capture.pose.zoom);
            let radius_px = f * self.object_radius_m
                / (range * range - self.object_radius_m.powi(2))
                    .max(1e-12)
                    .sqrt();
            Some(Measurement::from_stereo(
                &self.rig.intrinsics,
                capture.pose.zoom,
                self.rig.baseline_m,
                l,
                Some(r),
                radius_px,
                1.0,
            ))
        } else {
            None
        };
        Ok(Observation {
            measurement,
            processing_s: None,
            stage_times_s: Vec::new(),
            truth,
        })
    }
}
