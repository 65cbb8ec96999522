//! The ideal camera: the object centre projected analytically into both eyes, with seeded
//! Gaussian pixel noise when asked.

use super::interface::{Capture, FrameTruth, MeasurementSource, Observation};
use crate::SimError;
use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vision::camera::{Eye, StereoRig};
use vision::head::{Head, PairPose};
use vision::measurement::Measurement;

/// Analytic pinhole projection of the object centre into both cameras, with optional
/// Gaussian pixel noise; no measurement outside the field of view.
pub struct IdealCamera {
    head: Head,
    /// Where the measurement is told the cameras are, when that is not where they are.
    belief: Option<crate::model::Belief>,
    object_radius_m: f64,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
}

impl IdealCamera {
    /// The ideal camera of `head` (a [`StereoRig`] for a shared head).
    pub fn new(
        head: impl Into<Head>,
        object_radius_m: f64,
        pixel_noise_px: f64,
        seed: u64,
    ) -> Self {
        Self {
            head: head.into(),
            belief: None,
            object_radius_m,
            noise: (pixel_noise_px > 0.0)
                .then(|| Normal::new(0.0, pixel_noise_px).expect("sigma > 0")),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6964_6561_6c63_616d),
        }
    }

    /// Measures with the cameras believed where `belief` puts them (pose errors).
    pub fn with_belief(mut self, belief: Option<crate::model::Belief>) -> Self {
        self.belief = belief;
        self
    }

    /// The cameras a measurement is made in: the poses believed, or the true ones.
    fn measured_eyes(&self, pose: &PairPose) -> [vision::head::EyePose; 2] {
        match &self.belief {
            Some(b) => b.eyes(pose),
            None => self.head.eyes(pose),
        }
    }

    fn jitter(&mut self) -> f64 {
        match &self.noise {
            Some(n) => n.sample(&mut self.rng),
            None => 0.0,
        }
    }

    /// The target's apparent radius in the left image, pixels.
    fn radius_px(&self, pose: &PairPose, object: &nalgebra::Point3<f64>) -> f64 {
        let left = self.head.eye(pose, Eye::Left);
        let range = (object - left.centre).norm();
        let f = self.head.intrinsics().focal_px(left.zoom);
        f * self.object_radius_m
            / (range * range - self.object_radius_m.powi(2))
                .max(1e-12)
                .sqrt()
    }

    /// A rectified rig's measurement: noise on the left image and the right column, the
    /// right row the left's (as a stereo matcher along rows finds it).
    fn rectified(&mut self, rig: &StereoRig, capture: &Capture) -> Measurement {
        let pose = &capture.pose.left;
        let mut l = rig
            .project(pose, Eye::Left, &capture.object)
            .expect("in view");
        let mut r = rig
            .project(pose, Eye::Right, &capture.object)
            .expect("in view");
        l.x += self.jitter();
        l.y += self.jitter();
        r.x += self.jitter();
        r.y = l.y;
        Measurement::from_stereo(
            &rig.intrinsics,
            pose.zoom,
            rig.baseline_m,
            l,
            Some(r),
            self.radius_px(&capture.pose, &capture.object),
            1.0,
        )
    }

    /// A pair whose cameras point apart: noise on both coordinates of both images, then the
    /// measurement as the pipeline makes it, on the pair rectified from the two poses and taken
    /// back to the real images (`None` if the poses cannot be rectified).
    fn unrectified(&mut self, capture: &Capture, truth: &FrameTruth) -> Option<Measurement> {
        let [Some(l), Some(r)] = truth.eyes_px else {
            return None;
        };
        let mut noisy = |p: Point2<f64>| Point2::new(p.x + self.jitter(), p.y + self.jitter());
        let (l, r) = (noisy(l), noisy(r));
        let k = *self.head.intrinsics();
        let eyes = self.measured_eyes(&capture.pose);
        let pair = vision::rectify::rectify(&eyes[0].pinhole(&k), &eyes[1].pinhole(&k)).ok()?;
        let to_rectified = |h: &nalgebra::Matrix3<f64>, p: Point2<f64>| {
            let q = h * p.to_homogeneous();
            Point2::new(q.x / q.z, q.y / q.z)
        };
        let rl = to_rectified(&pair.h_left, l);
        let mut rr = to_rectified(&pair.h_right, r);
        rr.y = rl.y;
        let rectified_zoom = pair.k[(0, 0)] / k.focal_wide_px;
        let radius_rectified = self.radius_px(&capture.pose, &capture.object) * pair.k[(0, 0)]
            / k.focal_px(eyes[0].zoom);
        let m = Measurement::from_stereo(
            &pair.intrinsics(&k),
            rectified_zoom,
            pair.baseline_m,
            rl,
            Some(rr),
            radius_rectified,
            1.0,
        );
        Some(vision::stages::rectify::measurement_in_real_images(
            &pair, &m, &eyes, &k,
        ))
    }
}

impl MeasurementSource for IdealCamera {
    fn name(&self) -> &str {
        "ideal"
    }

    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError> {
        let truth = FrameTruth::of(&self.head, &capture.pose, &capture.object);
        let measurement = match (truth.in_view, self.head) {
            (false, _) => None,
            (true, Head::Shared(rig)) => Some(self.rectified(&rig, capture)),
            (true, _) => self.unrectified(capture, &truth),
        };
        Ok(Observation {
            measurement,
            processing_s: None,
            stage_times_s: Vec::new(),
            truth,
            eyes: Some(self.measured_eyes(&capture.pose)),
        })
    }
}
