//! How the outer laws map onto the cameras' axes: one law per camera that moves on its own (a
//! shared head's one, an independent head's two), or a vergence head's version and vergence
//! laws over its two pan axes, its one tilt and its one zoom.
//!
//! A vergence head's two pans are alike, so in version `v = (pan_left + pan_right) / 2` and
//! half-vergence `h = (pan_left - pan_right) / 2` they are two decoupled loops with the pan
//! axis' dynamics. The version law sees the cyclopean pixel error (the mean of the two images')
//! and also drives the tilt and the zoom; the vergence law sees half the disparity of the real
//! images, `(x_left - x_right) / 2`, which is zero when both optical axes pass through the
//! target. Each pan then goes to `v ± h`.

use crate::control::{OuterController, Setpoints};
use crate::model::HeadLayout;
use vision::camera::{Eye, HeadPose};
use vision::head::PairPose;
use vision::measurement::Measurement;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Coupling {
    /// Law `i` moves camera `i`'s pan, tilt and zoom (a shared head: one law, one camera).
    PerCamera,
    /// Law 0 moves version, tilt and zoom; law 1 half-vergence.
    VersionVergence,
}

/// The laws in order: `i` is a camera for [`Coupling::PerCamera`].
fn eye_of(i: usize) -> Eye {
    if i == 0 {
        Eye::Left
    } else {
        Eye::Right
    }
}

impl Coupling {
    pub fn of(layout: &HeadLayout) -> Self {
        match layout {
            HeadLayout::Vergence { .. } => Coupling::VersionVergence,
            HeadLayout::Shared | HeadLayout::Independent(_) => Coupling::PerCamera,
        }
    }

    /// The pose law `i` works in when the axes stand at `pose`.
    pub fn law_pose(self, i: usize, pose: &PairPose) -> HeadPose {
        match self {
            Coupling::PerCamera => *pose.of(eye_of(i)),
            Coupling::VersionVergence => {
                let (l, r) = (&pose.left, &pose.right);
                let sign = if i == 0 { 1.0 } else { -1.0 };
                HeadPose {
                    pan: 0.5 * (l.pan + sign * r.pan),
                    tilt: l.tilt,
                    zoom: l.zoom,
                }
            }
        }
    }

    /// What law `i` sees of a pair's measurement, from what each camera saw of it
    /// (`seen_by`, left then right: [`vision::head::Head::measurement_for`]); `None`: the target is lost to
    /// it (the vergence law needs both images).
    pub fn law_measurement(
        self,
        i: usize,
        seen_by: &[Option<Measurement>; 2],
    ) -> Option<Measurement> {
        match self {
            Coupling::PerCamera => seen_by[eye_of(i) as usize],
            Coupling::VersionVergence => {
                let left = seen_by[0]?;
                let right = seen_by[1];
                let mut seen = left;
                match (i, right) {
                    (0, Some(r)) => {
                        seen.err_x_px = 0.5 * (left.err_x_px + r.err_x_px);
                        seen.err_y_px = 0.5 * (left.err_y_px + r.err_y_px);
                    }
                    (0, None) => {}
                    (_, Some(r)) => {
                        seen.err_x_px = 0.5 * (left.err_x_px - r.err_x_px);
                        seen.err_y_px = 0.0;
                    }
                    (_, None) => return None,
                }
                Some(seen)
            }
        }
    }

    /// The setpoints of camera `eye`'s axes from the laws' (`laws` in order).
    pub fn axis_setpoints(self, eye: Eye, laws: &[OuterController]) -> Setpoints {
        match self {
            Coupling::PerCamera => laws[(eye as usize).min(laws.len() - 1)].setpoints(),
            Coupling::VersionVergence => {
                let version = laws[0].setpoints();
                let half_vergence = laws[1].setpoints().pan;
                let sign = if eye == Eye::Left { 1.0 } else { -1.0 };
                Setpoints {
                    pan: version.pan + sign * half_vergence,
                    ..version
                }
            }
        }
    }

    /// A vergence head's right camera stands at its own pan and the bar's tilt and zoom
    /// (its tilt and zoom axes are the left's twins: same model, same setpoints).
    pub fn pair_pose(self, left: HeadPose, right: HeadPose) -> PairPose {
        match self {
            Coupling::PerCamera => PairPose { left, right },
            Coupling::VersionVergence => PairPose {
                left,
                right: HeadPose {
                    pan: right.pan,
                    ..left
                },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_and_half_vergence_give_back_the_pans() {
        let pose = PairPose {
            left: HeadPose {
                pan: 0.3,
                tilt: 0.1,
                zoom: 2.0,
            },
            right: HeadPose {
                pan: 0.1,
                tilt: 0.1,
                zoom: 2.0,
            },
        };
        let c = Coupling::VersionVergence;
        let (v, h) = (c.law_pose(0, &pose), c.law_pose(1, &pose));
        assert!((v.pan - 0.2).abs() < 1e-16 && (h.pan - 0.1).abs() < 1e-16);
        assert_eq!((v.tilt, v.zoom), (0.1, 2.0));
        assert!((v.pan + h.pan - pose.left.pan).abs() < 1e-16);
        assert!((v.pan - h.pan - pose.right.pan).abs() < 1e-16);
    }
}
