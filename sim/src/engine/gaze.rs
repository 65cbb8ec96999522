//! The geometry every step records: the target's bearing and the gaze error. What did not
//! change since the last step is not computed again (a static target's bearing, the sine and
//! cosine of an axis at rest); the results are the same bits as computing them afresh.

use nalgebra::{Point3, Vector3};
use vision::camera::{bearing, HeadPose};

/// Angle between the gaze direction and the direction from the head to the object, rad.
pub fn gaze_error(pose: &HeadPose, head: &Point3<f64>, object: &Point3<f64>) -> f64 {
    angle_to(&pose.gaze(), head, object)
}

/// Angle between `gaze` and the direction from `head` to `object`, rad.
pub(super) fn angle_to(gaze: &Vector3<f64>, head: &Point3<f64>, object: &Point3<f64>) -> f64 {
    let to = object - head;
    // atan2 of the cross and dot products keeps precision near zero (acos does not).
    gaze.cross(&to).norm().atan2(gaze.dot(&to))
}

/// `sin_cos` of the angle last asked for.
#[derive(Debug, Clone, Copy)]
struct SinCos {
    angle: f64,
    sin_cos: (f64, f64),
}

impl SinCos {
    fn of(&mut self, angle: f64) -> (f64, f64) {
        if self.angle.to_bits() != angle.to_bits() {
            *self = Self {
                angle,
                sin_cos: angle.sin_cos(),
            };
        }
        self.sin_cos
    }
}

impl Default for SinCos {
    fn default() -> Self {
        Self {
            angle: f64::NAN,
            sin_cos: (f64::NAN, f64::NAN),
        }
    }
}

/// Bearing and gaze error of successive steps, with the last step's trigonometry kept.
#[derive(Debug, Clone)]
pub struct StepGeometry {
    object: Point3<f64>,
    bearing: (f64, f64),
    pan: SinCos,
    tilt: SinCos,
}

impl Default for StepGeometry {
    fn default() -> Self {
        Self {
            object: Point3::new(f64::NAN, f64::NAN, f64::NAN),
            bearing: (f64::NAN, f64::NAN),
            pan: SinCos::default(),
            tilt: SinCos::default(),
        }
    }
}

impl StepGeometry {
    /// Pan and tilt from the head to the object (as [`bearing`]).
    pub fn bearing(&mut self, head: &Point3<f64>, object: &Point3<f64>) -> (f64, f64) {
        if self.object != *object {
            self.object = *object;
            self.bearing = bearing(head, object);
        }
        self.bearing
    }

    /// The gaze error of `pose` (as [`gaze_error`]).
    pub fn gaze_error(&mut self, pose: &HeadPose, head: &Point3<f64>, object: &Point3<f64>) -> f64 {
        let (sp, cp) = self.pan.of(pose.pan);
        let (st, ct) = self.tilt.of(pose.tilt);
        // The same expression as `HeadPose::gaze`.
        angle_to(&Vector3::new(sp * ct, cp * ct, st), head, object)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_trigonometry_gives_the_same_bits_as_computing_afresh() {
        let head = Point3::new(0.0, 0.0, 1.2);
        let mut geometry = StepGeometry::default();
        let objects = [Point3::new(1.0, 5.0, 1.0), Point3::new(-2.0, 3.0, 2.0)];
        for k in 0..200 {
            let object = objects[k / 100];
            // Pan moves every step, tilt every 10th: both paths of the cache run.
            let pose = HeadPose {
                pan: 0.01 * k as f64,
                tilt: -0.02 * (k / 10) as f64,
                zoom: 1.0,
            };
            assert_eq!(
                geometry.gaze_error(&pose, &head, &object).to_bits(),
                gaze_error(&pose, &head, &object).to_bits()
            );
            assert_eq!(geometry.bearing(&head, &object), bearing(&head, &object));
        }
    }
}
