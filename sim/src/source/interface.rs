//! What a measurement source is: the trait that turns the world at a frame's capture time
//! into a target measurement, what it is handed (the capture) and what it answers (the
//! observation with its ground truth).

use crate::SimError;
use nalgebra::{Point2, Point3};
use vision::camera::{Eye, Intrinsics};
use vision::head::{Head, PairPose};
use vision::measurement::Measurement;

/// The world as a camera sees it at one frame's capture.
pub struct Capture<'a> {
    pub frame: u64,
    pub t_s: f64,
    pub object: Point3<f64>,
    /// Both cameras' axes (one pose twice for a shared head).
    pub pose: PairPose,
    /// Object centre at any time (for exposure sampling).
    pub object_at: &'a dyn Fn(f64) -> Point3<f64>,
    /// Both cameras' axes at any earlier time of the run (for exposure sampling).
    pub pose_at: &'a dyn Fn(f64) -> PairPose,
}

/// Ground truth of one frame, from the analytic camera model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTruth {
    /// Cyclopean pixel error of the object centre from the principal point.
    pub err_x_px: f64,
    pub err_y_px: f64,
    /// Object depth in the left camera, m.
    pub depth_m: f64,
    /// Object centre in front of both cameras and inside both images.
    pub in_view: bool,
    /// The object centre in each image, left then right (`None` behind the camera).
    pub eyes_px: [Option<Point2<f64>>; 2],
}

impl FrameTruth {
    /// Truth from the analytic projection of the object centre.
    pub fn of(head: &Head, pose: &PairPose, object: &Point3<f64>) -> Self {
        let [left, right] = head.eyes(pose);
        let k = head.intrinsics();
        let depth_m = left.world_to_camera(object).z;
        Self::from_points(
            k,
            [left.project(k, object), right.project(k, object)],
            depth_m,
        )
    }

    /// Truth from the object centre's image in each camera (`eyes_px`) and its depth.
    pub fn from_points(k: &Intrinsics, eyes_px: [Option<Point2<f64>>; 2], depth_m: f64) -> Self {
        match eyes_px {
            [Some(l), Some(r)] => FrameTruth {
                err_x_px: 0.5 * (l.x + r.x) - k.cx,
                err_y_px: 0.5 * (l.y + r.y) - k.cy,
                depth_m,
                in_view: k.in_image(&l) && k.in_image(&r),
                eyes_px,
            },
            _ => FrameTruth {
                err_x_px: f64::NAN,
                err_y_px: f64::NAN,
                depth_m,
                in_view: false,
                eyes_px,
            },
        }
    }

    /// The object centre's pixel error in camera `eye`'s image (NaN when it has none).
    pub fn eye_err_px(&self, k: &Intrinsics, eye: Eye) -> (f64, f64) {
        let p = match eye {
            Eye::Left => self.eyes_px[0],
            Eye::Right => self.eyes_px[1],
        };
        p.map_or((f64::NAN, f64::NAN), |p| (p.x - k.cx, p.y - k.cy))
    }
}

/// What a source reports for one frame.
#[derive(Debug, Clone)]
pub struct Observation {
    /// `None` when the target was not found.
    pub measurement: Option<Measurement>,
    /// Wall-clock processing time of the pipeline, s, when the source is timed.
    pub processing_s: Option<f64>,
    /// Per-stage wall-clock times, s, in pipeline order.
    pub stage_times_s: Vec<(String, f64)>,
    pub truth: FrameTruth,
    /// The cameras the measurement's `position_m` is in (its left one), when they are not the
    /// head's at the capture pose: the poses believed, at an exposure's mean time. `None`: the
    /// head's at the capture.
    pub eyes: Option<[vision::head::EyePose; 2]>,
}

/// Something that measures the target in a frame.
pub trait MeasurementSource: Send {
    /// Short name for logs (`ideal`, `rendered+pipeline`, ...).
    fn name(&self) -> &str;
    /// Measures the target in the frame captured now.
    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError>;
    /// How far before a capture `Capture::pose_at` is asked for, s (an exposure); the loop
    /// keeps that much pose history.
    fn lookback_s(&self) -> f64 {
        0.0
    }
    /// What the source last saw, for observers that draw it (an animation): the rendered
    /// pair and the pipeline after the last frame. `None` for sources without images.
    fn last_view(&self) -> Option<SourceView<'_>> {
        None
    }
    /// Makes the last frame whole for [`Self::last_view`] (a source that draws only what its
    /// pipeline reads draws the rest); called before an observer that reads frames sees it.
    fn complete_frame(&mut self) {}
}

/// The last frame a source rendered and the pipeline state that measured it.
pub struct SourceView<'a> {
    pub frame: &'a vision::frame::StereoFrame,
    pub pipeline: &'a vision::pipeline::Pipeline,
    /// The renderer's ground truth of that frame (per eye), when the source knows it.
    pub truth: Option<&'a crate::render::GroundTruth>,
}

/// A source whose captures look back at least `lookback_s` (an exposure), so the loop keeps
/// that much pose history; it measures as the source it wraps.
pub struct WithLookback {
    inner: Box<dyn MeasurementSource>,
    lookback_s: f64,
}

impl WithLookback {
    pub fn new(inner: Box<dyn MeasurementSource>, lookback_s: f64) -> Self {
        Self { inner, lookback_s }
    }
}

impl MeasurementSource for WithLookback {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn observe(&mut self, capture: &Capture) -> Result<Observation, SimError> {
        self.inner.observe(capture)
    }
    fn complete_frame(&mut self) {
        self.inner.complete_frame()
    }
    fn lookback_s(&self) -> f64 {
        // A NaN stays NaN (`f64::max` would drop it), so the loop refuses it.
        let inner = self.inner.lookback_s();
        if self.lookback_s.is_nan() || self.lookback_s > inner {
            self.lookback_s
        } else {
            inner
        }
    }
}
