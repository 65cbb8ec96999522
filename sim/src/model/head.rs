//! How the scenario's head carries its two cameras (`[head] kind`), validated.

use super::axis::Axes;
use vision::camera::StereoRig;
use vision::head::{Head, Mount};

/// The cameras and the axes that move them.
#[derive(Debug, Clone, PartialEq)]
pub enum HeadLayout {
    /// One pan-tilt-zoom unit carrying a rectified rig; the scenario's `axes` move it.
    Shared,
    /// Two pan-tilt-zoom cameras on their own mounts, left then right, each with its own
    /// axes (and, in the loop, its own outer law).
    Independent(Box<[CameraUnit; 2]>),
}

/// One camera of a head whose cameras move apart: its mount and its axes.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraUnit {
    pub mount: Mount,
    pub axes: Axes,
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
        }
    }

    /// The cameras that have axes of their own (none for a shared head).
    pub fn units(&self) -> &[CameraUnit] {
        match self {
            HeadLayout::Shared => &[],
            HeadLayout::Independent(units) => &units[..],
        }
    }
}
