//! How the scenario's head carries its two cameras (`[head] kind`), validated.

use super::axis::Axes;
use nalgebra::Vector3;
use vision::camera::{HeadPose, StereoRig};
use vision::head::{EyePose, Head, Mount, PairPose};

/// The cameras and the axes that move them.
#[derive(Debug, Clone, PartialEq)]
pub enum HeadLayout {
    /// One pan-tilt-zoom unit carrying a rectified rig; the scenario's `axes` move it.
    Shared,
    /// Two pan-tilt-zoom cameras on their own mounts, left then right, each with its own
    /// axes (and, in the loop, its own outer law).
    Independent(Box<[CameraUnit; 2]>),
    /// A bar of length `camera.baseline_m` at the head's position that the tilt axis turns,
    /// carrying one pan axis per camera (one zoom for both); the scenario's `axes` are the bar's
    /// tilt, both pans and both zooms. Its laws drive version and vergence. `pose_error`: what
    /// the software gets wrong of the bar (its calibration; the pans' and the tilt's encoders).
    Vergence { pose_error: PoseError },
}

/// One camera of a head whose cameras move apart: its mount, its axes, and how wrong what the
/// software knows of its pose is.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraUnit {
    pub mount: Mount,
    pub axes: Axes,
    pub pose_error: PoseError,
}

/// What the software gets wrong about one camera's pose (`[cameras.*.pose_error]`): the mount's
/// calibration (its position and orientation as believed minus as built) and the encoders'
/// resolution (pan and tilt read in whole steps). The renderer draws from the true pose; the
/// rectification and triangulation work from the believed one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseError {
    pub position_m: Vector3<f64>,
    pub yaw_rad: f64,
    pub pitch_rad: f64,
    pub roll_rad: f64,
    /// Pan and tilt encoder step, rad (0: exact readings).
    pub encoder_step_rad: f64,
}

impl PoseError {
    pub fn is_none(&self) -> bool {
        *self == PoseError::default()
    }

    /// The mount as the software believes it.
    fn believed(&self, mount: &Mount) -> Mount {
        Mount {
            position: mount.position + self.position_m,
            yaw_rad: mount.yaw_rad + self.yaw_rad,
            pitch_rad: mount.pitch_rad + self.pitch_rad,
            roll_rad: mount.roll_rad + self.roll_rad,
        }
    }

    /// The axes as the encoders read them (pan and tilt to the nearest step).
    fn read(&self, pose: &HeadPose) -> HeadPose {
        let step = self.encoder_step_rad;
        let q = |x: f64| {
            if step > 0.0 {
                (x / step).round() * step
            } else {
                x
            }
        };
        HeadPose {
            pan: q(pose.pan),
            tilt: q(pose.tilt),
            zoom: pose.zoom,
        }
    }
}

/// Where the software believes a head's cameras are: the mounts as calibrated, the axes as
/// read (see [`PoseError`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Belief {
    head: Head,
    errors: [PoseError; 2],
}

impl Belief {
    /// Both cameras as believed at the true axis positions `pose`.
    pub fn eyes(&self, pose: &PairPose) -> [EyePose; 2] {
        let read = PairPose {
            left: self.errors[0].read(&pose.left),
            right: self.errors[1].read(&pose.right),
        };
        self.head.eyes(&read)
    }
}

impl HeadLayout {
    /// The head as the renderer, the ideal camera and rectification see it: `rig` (with its
    /// head position) for a shared head, its intrinsics for the others.
    pub fn head(&self, rig: &StereoRig) -> Head {
        match self {
            HeadLayout::Shared => Head::Shared(*rig),
            HeadLayout::Independent(units) => Head::Independent {
                intrinsics: rig.intrinsics,
                left: units[0].mount,
                right: units[1].mount,
            },
            HeadLayout::Vergence { .. } => Head::Vergence {
                intrinsics: rig.intrinsics,
                mount: vision::head::Mount {
                    position: rig.head_position,
                    ..Default::default()
                },
                baseline_m: rig.baseline_m,
            },
        }
    }

    /// Each camera's pose error, left then right (none for a shared head; a vergence head's
    /// bar error for both of its cameras).
    fn pose_errors(&self) -> Option<[PoseError; 2]> {
        match self {
            HeadLayout::Shared => None,
            HeadLayout::Independent(units) => Some([units[0].pose_error, units[1].pose_error]),
            HeadLayout::Vergence { pose_error } => Some([*pose_error; 2]),
        }
    }

    /// Whether one pan-tilt unit carries both cameras (today's head).
    pub fn is_shared(&self) -> bool {
        matches!(self, HeadLayout::Shared)
    }

    /// How many outer laws the loop runs: one for a shared head, one per camera for an
    /// independent one, version and vergence for a vergence head.
    pub fn law_count(&self) -> usize {
        match self {
            HeadLayout::Shared => 1,
            HeadLayout::Independent(_) | HeadLayout::Vergence { .. } => 2,
        }
    }

    /// What the software believes of the cameras' poses, when some camera has a pose error
    /// (`None`: it knows them exactly).
    pub fn belief(&self, rig: &StereoRig) -> Option<Belief> {
        let errors = self.pose_errors()?;
        if errors.iter().all(PoseError::is_none) {
            return None;
        }
        let head = match self.head(rig) {
            Head::Independent {
                intrinsics,
                left,
                right,
            } => Head::Independent {
                intrinsics,
                left: errors[0].believed(&left),
                right: errors[1].believed(&right),
            },
            Head::Vergence {
                intrinsics,
                mount,
                baseline_m,
            } => Head::Vergence {
                intrinsics,
                mount: errors[0].believed(&mount),
                baseline_m,
            },
            Head::Shared(_) => return None,
        };
        Some(Belief { head, errors })
    }

    /// The cameras that have a mount and axes of their own (an independent head's).
    pub fn units(&self) -> &[CameraUnit] {
        match self {
            HeadLayout::Shared | HeadLayout::Vergence { .. } => &[],
            HeadLayout::Independent(units) => &units[..],
        }
    }
}
