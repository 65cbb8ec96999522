//! `kind = "rectify"`: turns a pair whose cameras point apart (two pan-tilt-zoom cameras, a
//! vergence head) into a rectified pair, from the two cameras' poses at the frame
//! ([`StereoFrame::eyes`]), so that the stages after it (segmentation, components, stereo,
//! triangulation) work as on a rectified rig: a world point lands on the same row in both
//! images, and depth is `Z = f B / d`.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "rectify"   # first: every later stage sees the rectified images
//! ```
//!
//! The rectification is Fusiello, Trucco & Verri (2000) ([`crate::rectify`]): both cameras
//! turned about their own optical centres to one orientation whose x axis is the baseline,
//! with the mean of their intrinsics. Each rectified pixel takes the bilinear interpolation of
//! the real image at the point its homography maps back to (black outside the real image).
//! The rectified frame's zoom is the common focal length over the wide one, its eye poses the
//! rectified cameras'; [`PipelineState::rectification`] keeps the homographies and
//! projections so that a caller can map the result back to each real image and the world.
//! Reads the whole of both images (the warp moves pixels between rows).

use crate::camera::Intrinsics;
use crate::frame::StereoFrame;
use crate::head::EyePose;
use crate::measurement::Measurement;
use crate::rectify::{rectify, warp, Rectification, RectifyError};
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, PipelineState, Stage, StageContext, StageError};
use nalgebra::{Matrix3, Point2, Point3, Rotation3};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {}

/// The kind.
pub struct Rectify;

impl StageKind for Rectify {
    fn name(&self) -> &'static str {
        "rectify"
    }
    fn summary(&self) -> &'static str {
        "rectifies the pair from the two cameras' poses (Fusiello et al. 2000) for the later stages"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let _: Params = parse_params(params)?;
        Ok(Box::new(RectifyStage))
    }
}

/// Why a frame could not be rectified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RectifyStageError {
    /// The frame does not say where its cameras were (not a rendered frame).
    #[error("the frame carries no camera poses: rectify needs a source that knows them")]
    NoPoses,
    /// The two poses have no rectification.
    #[error(transparent)]
    Pair(#[from] RectifyError),
}

/// Writes `state.rectification` and the rectified images.
pub struct RectifyStage;

impl Stage for RectifyStage {
    fn process(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let pair = rectification_of(frame, &ctx.camera.intrinsics)
            .map_err(|e| StageError::Plugin(Box::new(e)))?;
        state.rectification = Some(pair);
        Ok(Flow::Continue)
    }

    fn images(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &PipelineState,
        out: &mut StereoFrame,
    ) -> bool {
        let Some(pair) = &state.rectification else {
            return false;
        };
        warp_frame(frame, pair, ctx.camera.intrinsics.focal_wide_px, out);
        true
    }
}

/// The rectification of `frame`'s pair from the camera poses it carries (`k`: the cameras'
/// intrinsics at zoom 1).
pub fn rectification_of(
    frame: &StereoFrame,
    k: &Intrinsics,
) -> Result<Rectification, RectifyStageError> {
    let eyes = frame.eyes.ok_or(RectifyStageError::NoPoses)?;
    Ok(rectify(&eyes[0].pinhole(k), &eyes[1].pinhole(k))?)
}

/// `frame` rectified by `pair` into `out`: both images warped, the pose's zoom the common
/// focal length over the wide one (`focal_wide_px`), the eye poses the rectified cameras'.
pub fn warp_frame(
    frame: &StereoFrame,
    pair: &Rectification,
    focal_wide_px: f64,
    out: &mut StereoFrame,
) {
    out.ensure_size(frame.width(), frame.height());
    warp(&frame.left, &mut out.left, &pair.h_left);
    warp(&frame.right, &mut out.right, &pair.h_right);
    out.t_capture_s = frame.t_capture_s;
    out.pose = frame.pose;
    out.pose.zoom = pair.k[(0, 0)] / focal_wide_px;
    let orientation = Rotation3::from_matrix_unchecked(pair.r.transpose());
    let eye = |centre: Point3<f64>| EyePose {
        centre,
        camera_to_world: orientation,
        zoom: out.pose.zoom,
    };
    out.eyes = frame.eyes.map(|[l, r]| [eye(l.centre), eye(r.centre)]);
}

/// A measurement made on the rectified pair `pair` (pixels of the rectified images, position in
/// the rectified left camera) in the real cameras `real` (intrinsics `k` at zoom 1): each image
/// position through its homography's inverse, the position in the real left camera (same
/// optical centre, turned back), the radius scaled by the real over the rectified focal length,
/// the errors the cyclopean mean of the real images' (the left image's alone without a match).
/// The disparity stays the rectified one, the one depth came from.
pub fn measurement_in_real_images(
    pair: &Rectification,
    m: &Measurement,
    real: &[EyePose; 2],
    k: &Intrinsics,
) -> Measurement {
    let back = |h: &Matrix3<f64>, p: &Point2<f64>| {
        let q = h.try_inverse()? * p.to_homogeneous();
        (q.z != 0.0).then(|| Point2::new(q.x / q.z, q.y / q.z))
    };
    let Some(left_px) = back(&pair.h_left, &m.left_px) else {
        return *m;
    };
    let right_px = m.right_px.and_then(|r| back(&pair.h_right, &r));
    let (err_x_px, err_y_px) = match right_px {
        Some(r) => (
            0.5 * (left_px.x + r.x) - k.cx,
            0.5 * (left_px.y + r.y) - k.cy,
        ),
        None => (left_px.x - k.cx, left_px.y - k.cy),
    };
    let position_m = m.position_m.map(|x| {
        let world = real[0].centre + pair.r.transpose() * x.coords;
        real[0].world_to_camera(&world)
    });
    Measurement {
        left_px,
        right_px,
        err_x_px,
        err_y_px,
        disparity_px: m.disparity_px,
        position_m,
        radius_px: m.radius_px * k.focal_px(real[0].zoom) / pair.k[(0, 0)],
        confidence: m.confidence,
    }
}
