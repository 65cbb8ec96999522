//! How the two cameras are carried, and where each one is and looks at one instant.
//!
//! Three heads (the paper's hardware and the two kinds users own):
//! * [`Head::Shared`]: one pan-tilt unit carrying a fixed rig, rectified by construction
//!   ([`StereoRig`]; both cameras share pan, tilt and zoom).
//! * [`Head::Independent`]: two pan-tilt-zoom cameras, each on its own mount (the paper's two
//!   Sony EVI-D70P): each has its own pan, tilt and zoom.
//! * [`Head::Vergence`]: one tilt axis (the bar joining the cameras) carrying two pan axes, one
//!   per camera (the KTH / Yorick / iCub-eye type); one zoom for both.
//!
//! Every consumer (the renderer, the ideal camera, the ground truth, rectification) asks a
//! head for an [`EyePose`], so that all of them agree on where a point lands.
//!
//! Conventions as [`crate::camera`]: a camera's pan turns about its mount's up axis (positive
//! to the right, seen from above), its tilt about the axis the pan carries (positive up); a
//! vergence head tilts its bar first and pans each camera about the tilted up axis.

use crate::camera::{Eye, HeadPose, Intrinsics, StereoRig};
use crate::measurement::Measurement;
use crate::rectify::PinholeCamera;
use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// The axis positions of both cameras at one instant (radians, zoom factor). A shared head
/// has `left == right`; a vergence head shares `tilt` and `zoom`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairPose {
    pub left: HeadPose,
    pub right: HeadPose,
}

impl PairPose {
    /// Both cameras at one pose (a shared head).
    pub fn shared(pose: HeadPose) -> Self {
        Self {
            left: pose,
            right: pose,
        }
    }

    /// One camera's axes.
    pub fn of(&self, eye: Eye) -> &HeadPose {
        match eye {
            Eye::Left => &self.left,
            Eye::Right => &self.right,
        }
    }
}

impl From<HeadPose> for PairPose {
    fn from(pose: HeadPose) -> Self {
        Self::shared(pose)
    }
}

/// Where one camera is and where it looks: its optical centre, its orientation and its zoom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EyePose {
    /// Optical centre, world metres.
    pub centre: Point3<f64>,
    /// Camera -> world rotation (columns: camera x right, y down, z forward, in the world).
    pub camera_to_world: Rotation3<f64>,
    /// Zoom factor (1 = wide).
    pub zoom: f64,
}

impl EyePose {
    /// A world point in this camera's coordinates.
    pub fn world_to_camera(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.camera_to_world.inverse() * (p - self.centre))
    }

    /// A world point in this camera's image (`None` behind it).
    pub fn project(&self, intrinsics: &Intrinsics, p: &Point3<f64>) -> Option<Point2<f64>> {
        intrinsics.project(self.zoom, &self.world_to_camera(p))
    }

    /// The optical axis in the world, a unit vector.
    pub fn gaze(&self) -> Vector3<f64> {
        self.camera_to_world * Vector3::z()
    }

    /// This camera as `K`, `R`, `t` (`x_cam = R X + t`, `K` in pixels at its zoom; the lens
    /// distortion of `intrinsics` is not part of a pinhole camera).
    pub fn pinhole(&self, intrinsics: &Intrinsics) -> PinholeCamera {
        let f = intrinsics.focal_px(self.zoom);
        let k = Matrix3::new(f, 0.0, intrinsics.cx, 0.0, f, intrinsics.cy, 0.0, 0.0, 1.0);
        let r = *self.camera_to_world.inverse().matrix();
        PinholeCamera {
            k,
            r,
            t: -(r * self.centre.coords),
        }
    }
}

/// A camera mount's place and orientation in the world: the pan-tilt unit's axes meet at
/// `position`; `yaw`, `pitch` and `roll` (radians) turn its zero pose (looking along `+Y`, up
/// `+Z`) about the world `Z`, then the mount's right axis, then its forward axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mount {
    pub position: Point3<f64>,
    pub yaw_rad: f64,
    pub pitch_rad: f64,
    pub roll_rad: f64,
}

impl Mount {
    /// Mount -> world rotation.
    pub fn rotation(&self) -> Rotation3<f64> {
        // Positive yaw turns right (clockwise from above), like pan: about -Z.
        Rotation3::from_axis_angle(&-Vector3::z_axis(), self.yaw_rad)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch_rad)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.roll_rad)
    }

    /// Whether the mount stands in its zero pose (its axes the world's).
    pub fn is_upright(&self) -> bool {
        self.yaw_rad == 0.0 && self.pitch_rad == 0.0 && self.roll_rad == 0.0
    }

    /// A world point in the frame of an upright mount at the same position: the point whose
    /// bearing from `position` is the pan and tilt that aim this mount's camera at `p`.
    pub fn upright_view(&self, p: &Point3<f64>) -> Point3<f64> {
        if self.is_upright() {
            *p
        } else {
            self.position + self.rotation().inverse() * (p - self.position)
        }
    }
}

/// How the two cameras are carried, with their common intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Head {
    /// One pan-tilt head carrying a rectified rig; [`PairPose::left`] is the head's pose.
    Shared(StereoRig),
    /// Two pan-tilt-zoom cameras on their own mounts.
    Independent {
        intrinsics: Intrinsics,
        left: Mount,
        right: Mount,
    },
    /// A bar of length `baseline_m` centred at `mount.position` (along the mount's right
    /// axis) that tilts, carrying one pan axis per camera.
    Vergence {
        intrinsics: Intrinsics,
        mount: Mount,
        baseline_m: f64,
    },
}

impl From<StereoRig> for Head {
    fn from(rig: StereoRig) -> Self {
        Head::Shared(rig)
    }
}

impl Head {
    /// The cameras' intrinsics at zoom 1 (both cameras share them).
    pub fn intrinsics(&self) -> &Intrinsics {
        match self {
            Head::Shared(rig) => &rig.intrinsics,
            Head::Independent { intrinsics, .. } | Head::Vergence { intrinsics, .. } => intrinsics,
        }
    }

    /// A shared head's rig (`None` for the heads whose cameras move apart).
    pub fn rig(&self) -> Option<&StereoRig> {
        match self {
            Head::Shared(rig) => Some(rig),
            _ => None,
        }
    }

    /// Whether the pair is rectified by construction (parallel optical axes on the baseline,
    /// one zoom: a shared head), so no image needs warping.
    pub fn is_rectified(&self) -> bool {
        matches!(self, Head::Shared(_))
    }

    /// The head's reference point: where a shared head's axes meet, the middle of a vergence
    /// bar, the midpoint of two independent mounts.
    pub fn centre(&self) -> Point3<f64> {
        match self {
            Head::Shared(rig) => rig.head_position,
            Head::Independent { left, right, .. } => {
                Point3::from(0.5 * (left.position.coords + right.position.coords))
            }
            Head::Vergence { mount, .. } => mount.position,
        }
    }

    /// Where camera `eye` is and looks at axis positions `pose`.
    pub fn eye(&self, pose: &PairPose, eye: Eye) -> EyePose {
        match self {
            Head::Shared(rig) => {
                let p = &pose.left;
                EyePose {
                    centre: rig.optical_centre(p, eye),
                    camera_to_world: p.camera_to_world(),
                    zoom: p.zoom,
                }
            }
            Head::Independent { left, right, .. } => {
                let (mount, p) = match eye {
                    Eye::Left => (left, &pose.left),
                    Eye::Right => (right, &pose.right),
                };
                let on_mount = p.camera_to_world();
                EyePose {
                    centre: mount.position,
                    camera_to_world: if mount.is_upright() {
                        on_mount
                    } else {
                        mount.rotation() * on_mount
                    },
                    zoom: p.zoom,
                }
            }
            Head::Vergence {
                mount, baseline_m, ..
            } => {
                let p = pose.of(eye);
                let to_world = mount.rotation();
                let bar = to_world * Vector3::x();
                let half = 0.5 * baseline_m;
                let centre = match eye {
                    Eye::Left => mount.position - bar * half,
                    Eye::Right => mount.position + bar * half,
                };
                EyePose {
                    centre,
                    camera_to_world: to_world * tilt_then_pan(pose.left.tilt, p.pan),
                    zoom: p.zoom,
                }
            }
        }
    }

    /// Both cameras' poses.
    pub fn eyes(&self, pose: &PairPose) -> [EyePose; 2] {
        [self.eye(pose, Eye::Left), self.eye(pose, Eye::Right)]
    }

    /// Where the two optical axes meet (the midpoint of their closest approach), when it lies
    /// ahead of both cameras: a vergence head's fixation point. `None` for parallel or
    /// diverging axes.
    pub fn fixation(&self, pose: &PairPose) -> Option<Point3<f64>> {
        let [l, r] = self.eyes(pose);
        let (gl, gr) = (l.gaze(), r.gaze());
        let w = l.centre - r.centre;
        let b = gl.dot(&gr);
        let denom = 1.0 - b * b;
        if denom <= 1e-15 {
            return None;
        }
        let (d, e) = (gl.dot(&w), gr.dot(&w));
        let s = (b * e - d) / denom;
        let u = (e - b * d) / denom;
        (s > 0.0 && u > 0.0)
            .then(|| Point3::from(0.5 * ((l.centre + gl * s).coords + (r.centre + gr * u).coords)))
    }

    /// The fixation point's depth in the left camera (as a measurement's `depth_m`): depth
    /// from the vergence angle, `B cos(pan_right) / sin(pan_left - pan_right)` on a vergence
    /// head at any tilt.
    pub fn fixation_depth_m(&self, pose: &PairPose) -> Option<f64> {
        let fixation = self.fixation(pose)?;
        Some(self.eye(pose, Eye::Left).world_to_camera(&fixation).z)
    }

    /// What camera `eye` saw of a pair's measurement `m` (taken at `pose`), for the law that
    /// moves that camera alone: the pixel error in its own image and the target in its own
    /// frame. A shared head's cameras move together, so its law gets `m` as it is (the
    /// cyclopean error); the right camera of the other heads sees nothing when the pair has no
    /// match.
    pub fn measurement_for(
        &self,
        eye: Eye,
        pose: &PairPose,
        m: &Measurement,
    ) -> Option<Measurement> {
        if self.is_rectified() {
            return Some(*m);
        }
        let k = self.intrinsics();
        let own_px = match eye {
            Eye::Left => m.left_px,
            Eye::Right => m.right_px?,
        };
        let mut seen = *m;
        seen.err_x_px = own_px.x - k.cx;
        seen.err_y_px = own_px.y - k.cy;
        if eye == Eye::Right {
            let [left, right] = self.eyes(pose);
            let focal_ratio = k.focal_px(right.zoom) / k.focal_px(left.zoom);
            seen.position_m = m.position_m.map(|x| {
                let world = left.centre + left.camera_to_world * x.coords;
                right.world_to_camera(&world)
            });
            // The target's apparent radius goes as f / range.
            let range_ratio = match (m.position_m, seen.position_m) {
                (Some(l), Some(r)) => l.coords.norm() / r.coords.norm(),
                _ => 1.0,
            };
            seen.radius_px = m.radius_px * focal_ratio * range_ratio;
        }
        Some(seen)
    }
}

/// Camera -> mount rotation of a camera that is tilted (about the mount's right axis) and then
/// panned about the tilted up axis: a vergence head's eye.
fn tilt_then_pan(tilt: f64, pan: f64) -> Rotation3<f64> {
    let (sp, cp) = pan.sin_cos();
    let (st, ct) = tilt.sin_cos();
    // After the tilt: right (1,0,0), forward (0,ct,st); the pan turns both about the tilted up.
    let forward = Vector3::new(sp, cp * ct, cp * st);
    let right = Vector3::new(cp, -sp * ct, -sp * st);
    let down = forward.cross(&right);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intrinsics() -> Intrinsics {
        Intrinsics::from_hfov(640, 480, 50f64.to_radians())
    }

    fn pose(pan: f64, tilt: f64, zoom: f64) -> HeadPose {
        HeadPose { pan, tilt, zoom }
    }

    #[test]
    fn a_shared_head_gives_the_rigs_own_geometry_bit_for_bit() {
        let rig = StereoRig {
            intrinsics: intrinsics(),
            baseline_m: 0.12,
            head_position: Point3::new(0.1, -0.2, 1.3),
        };
        let head = Head::Shared(rig);
        let p = pose(0.3, -0.2, 1.7);
        let object = Point3::new(1.0, 4.0, 1.9);
        for eye in [Eye::Left, Eye::Right] {
            let e = head.eye(&PairPose::shared(p), eye);
            assert_eq!(e.centre, rig.optical_centre(&p, eye));
            assert_eq!(
                e.world_to_camera(&object),
                rig.world_to_camera(&p, eye, &object)
            );
            assert_eq!(
                e.project(&rig.intrinsics, &object),
                rig.project(&p, eye, &object)
            );
        }
    }

    #[test]
    fn an_upright_independent_camera_is_a_shared_head_without_baseline() {
        let at = Point3::new(-0.15, 0.0, 1.2);
        let head = Head::Independent {
            intrinsics: intrinsics(),
            left: Mount {
                position: at,
                ..Mount::default()
            },
            right: Mount {
                position: Point3::new(0.15, 0.0, 1.2),
                ..Mount::default()
            },
        };
        let p = pose(-0.4, 0.25, 2.0);
        let e = head.eye(
            &PairPose {
                left: p,
                right: pose(0.0, 0.0, 1.0),
            },
            Eye::Left,
        );
        assert_eq!(e.centre, at);
        assert_eq!(e.camera_to_world, p.camera_to_world());
        assert_eq!(e.zoom, 2.0);
    }

    #[test]
    fn a_mounts_yaw_adds_to_the_pan() {
        let yawed = Mount {
            position: Point3::origin(),
            yaw_rad: 0.3,
            ..Mount::default()
        };
        let head = Head::Independent {
            intrinsics: intrinsics(),
            left: yawed,
            right: yawed,
        };
        let e = head.eye(&PairPose::shared(pose(0.2, 0.1, 1.0)), Eye::Left);
        let expected = pose(0.5, 0.1, 1.0).camera_to_world();
        assert!((e.camera_to_world.matrix() - expected.matrix()).norm() < 1e-12);
    }

    #[test]
    fn vergence_eyes_stay_on_the_bar_and_fixate_where_their_gazes_meet() {
        let head = Head::Vergence {
            intrinsics: intrinsics(),
            mount: Mount {
                position: Point3::new(0.0, 0.0, 1.0),
                ..Mount::default()
            },
            baseline_m: 0.2,
        };
        // A target 2 m ahead and 0.5 m up: tilt to it, each eye pans inward by atan(0.1/r).
        let target = Point3::new(0.0, 2.0, 1.5);
        let r = (2.0f64).hypot(0.5);
        let tilt = 0.5f64.atan2(2.0);
        let verge = 0.1f64.atan2(r);
        let p = PairPose {
            left: pose(verge, tilt, 1.0),
            right: pose(-verge, tilt, 1.0),
        };
        let [l, rr] = head.eyes(&p);
        assert!((l.centre - Point3::new(-0.1, 0.0, 1.0)).norm() < 1e-15);
        assert!((rr.centre - Point3::new(0.1, 0.0, 1.0)).norm() < 1e-15);
        for e in [l, rr] {
            let to = (target - e.centre).normalize();
            assert!((e.gaze() - to).norm() < 1e-12, "{:?} vs {to:?}", e.gaze());
            let px = e.project(&intrinsics(), &target).unwrap();
            assert!((px.x - 320.0).abs() < 1e-9 && (px.y - 240.0).abs() < 1e-9);
            // A proper rotation.
            let m = e.camera_to_world.matrix();
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-12);
            assert!((m.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn vergence_depth_is_the_law_of_sines_at_any_tilt() {
        let head = Head::Vergence {
            intrinsics: intrinsics(),
            mount: Mount {
                position: Point3::new(0.3, -0.1, 1.0),
                ..Mount::default()
            },
            baseline_m: 0.25,
        };
        for (pl, pr, tilt) in [(0.05, -0.04, 0.0), (0.2, 0.1, 0.3), (-0.1, -0.15, -0.2)] {
            let pose = PairPose {
                left: pose(pl, tilt, 1.0),
                right: pose(pr, tilt, 1.0),
            };
            let z = head.fixation_depth_m(&pose).unwrap();
            let expected = 0.25 * f64::cos(pr) / f64::sin(pl - pr);
            assert!((z - expected).abs() < 1e-12 * expected, "{z} vs {expected}");
            // The fixation point lies on both optical axes.
            let f = head.fixation(&pose).unwrap();
            for e in head.eyes(&pose) {
                let to = f - e.centre;
                assert!(e.gaze().cross(&to).norm() < 1e-12);
            }
        }
        let parallel = PairPose::shared(pose(0.1, 0.2, 1.0));
        assert_eq!(head.fixation(&parallel), None);
        let diverged = PairPose {
            left: pose(-0.1, 0.0, 1.0),
            right: pose(0.1, 0.0, 1.0),
        };
        assert_eq!(head.fixation_depth_m(&diverged), None);
    }

    #[test]
    fn a_pinhole_reprojects_as_the_eye_does() {
        let head = Head::Independent {
            intrinsics: intrinsics(),
            left: Mount {
                position: Point3::new(-0.2, 0.1, 1.1),
                yaw_rad: 0.1,
                pitch_rad: -0.05,
                roll_rad: 0.02,
            },
            right: Mount::default(),
        };
        let e = head.eye(&PairPose::shared(pose(0.2, -0.1, 1.5)), Eye::Left);
        let cam = e.pinhole(&intrinsics());
        let x = Point3::new(0.5, 3.0, 1.4);
        let h = cam.projection() * x.to_homogeneous();
        let px = e.project(&intrinsics(), &x).unwrap();
        assert!((h.x / h.z - px.x).abs() < 1e-9 && (h.y / h.z - px.y).abs() < 1e-9);
        assert!((cam.centre() - e.centre.coords).norm() < 1e-12);
    }
}
