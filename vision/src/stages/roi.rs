//! `kind = "roi"`: region-of-interest tracking (Fig. 1b of the paper). Later stages process only
//! a window around where the target should be, which is what makes a tracking frame an order of
//! magnitude cheaper than a search frame. When the target is lost, the next frame falls back to
//! the whole image.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "roi"
//! scale = 2.0              # window half-size = scale * radius + margin_px
//! margin_px = 10.0
//! min_half_size_px = 24.0
//! disparity_px = [0.0, 200.0]   # right window before a disparity is known: the left one
//!                                # shifted left by this range
//! disparity_margin_px = 6.0      # once tracked: last disparity +- (this + 20 % of it)
//! velocity = true          # constant angular velocity between frames
//! ```
//!
//! The prediction lives in head angles, not pixels: the last target position becomes a bearing
//! through the pose of its frame (`pan + atan((u - cx) / f)`, `tilt - atan((v - cy) / f)`), is
//! advanced by the bearing velocity, and goes back to pixels through the current frame's pose
//! and zoom. So a head that moved or zoomed between frames does not throw the window off.
//! (The few-centimetre offset of the left camera from the pan axis is neglected.)

use crate::camera::HeadPose;
use crate::frame::StereoFrame;
use crate::mask::Rect;
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, PipelineState, Prediction, Reads, Stage, StageContext, StageError};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default = "scale")]
    scale: f64,
    #[serde(default = "margin")]
    margin_px: f64,
    #[serde(default = "min_half")]
    min_half_size_px: f64,
    #[serde(default = "disparity")]
    disparity_px: [f64; 2],
    #[serde(default = "disparity_margin")]
    disparity_margin_px: f64,
    #[serde(default = "yes")]
    velocity: bool,
}

fn disparity_margin() -> f64 {
    6.0
}

fn scale() -> f64 {
    2.0
}
fn margin() -> f64 {
    10.0
}
fn min_half() -> f64 {
    24.0
}
fn disparity() -> [f64; 2] {
    [0.0, 200.0]
}
fn yes() -> bool {
    true
}

/// The kind.
pub struct Roi;

impl StageKind for Roi {
    fn name(&self) -> &'static str {
        "roi"
    }
    fn summary(&self) -> &'static str {
        "process only a window around the predicted target; whole frame after a loss"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        for (field, v) in [
            ("scale", p.scale),
            ("margin_px", p.margin_px),
            ("min_half_size_px", p.min_half_size_px),
            ("disparity_margin_px", p.disparity_margin_px),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(StageParamError::new(
                    field,
                    format!("must be a finite number >= 0, got {v}"),
                ));
            }
        }
        let [lo, hi] = p.disparity_px;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(StageParamError::new(
                "disparity_px",
                format!("must be [min, max] with min <= max, got [{lo}, {hi}]"),
            ));
        }
        Ok(Box::new(RoiStage {
            scale: p.scale,
            margin_px: p.margin_px,
            min_half_size_px: p.min_half_size_px,
            disparity_px: p.disparity_px,
            disparity_margin_px: p.disparity_margin_px,
            velocity: p.velocity,
            track: None,
            pending: None,
            searches: 0,
        }))
    }
}

#[derive(Debug, Clone, Copy)]
struct Track {
    frame: u64,
    /// Bearing of the target relative to the world (pan-like, tilt-like), rad.
    bearing: [f64; 2],
    /// Bearing change per frame, rad.
    rate: [f64; 2],
    radius_px: f64,
    /// Last measured disparity, pixels, when there was a match.
    disparity_px: Option<f64>,
    zoom: f64,
}

/// The tracker.
pub struct RoiStage {
    scale: f64,
    margin_px: f64,
    min_half_size_px: f64,
    disparity_px: [f64; 2],
    disparity_margin_px: f64,
    velocity: bool,
    track: Option<Track>,
    /// This frame's index and pose, for `end_frame`.
    pending: Option<(u64, HeadPose, f64, f64, f64)>,
    /// Frames processed on the whole image (no track).
    searches: u64,
}

impl RoiStage {
    /// Frames that fell back to the whole image since the last reset.
    pub fn full_frame_searches(&self) -> u64 {
        self.searches
    }
}

impl Stage for RoiStage {
    fn reads(
        &self,
        _frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        _state: &PipelineState,
    ) -> Reads {
        // The window comes from the track and the pose, not from pixels.
        Reads::NOTHING
    }

    fn process(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let k = &ctx.camera.intrinsics;
        let f = k.focal_px(frame.pose.zoom);
        self.pending = Some((ctx.frame_index, frame.pose, f, k.cx, k.cy));
        let Some(t) = self.track else {
            self.searches += 1;
            if let Some(h) = ctx.hint {
                state.prediction = Some(Prediction {
                    left_px: h,
                    radius_px: 0.0,
                });
            }
            return Ok(Flow::Continue);
        };
        let dt = ctx.frame_index.saturating_sub(t.frame) as f64;
        let rate = if self.velocity { t.rate } else { [0.0; 2] };
        let bp = t.bearing[0] + rate[0] * dt;
        let bt = t.bearing[1] + rate[1] * dt;
        let u = k.cx + f * (bp - frame.pose.pan).tan();
        let v = k.cy - f * (bt - frame.pose.tilt).tan();
        let radius = t.radius_px * frame.pose.zoom / t.zoom;
        let half = (self.scale * radius + self.margin_px).max(self.min_half_size_px);
        state.prediction = Some(Prediction {
            left_px: nalgebra::Point2::new(u, v),
            radius_px: radius,
        });
        match Rect::around(u, v, half, half, k.width, k.height) {
            Some(w) => {
                state.left.window = w;
                // The right window: where the disparity can put the target. Disparity scales
                // with the zoom (d = f T / Z); depth changes between frames are what the
                // margin is for.
                let [dmin, dmax] = match t.disparity_px {
                    Some(d) => {
                        let d = d * frame.pose.zoom / t.zoom;
                        let pad = self.disparity_margin_px + 0.2 * d.abs();
                        [
                            (d - pad).max(self.disparity_px[0]),
                            (d + pad).min(self.disparity_px[1]),
                        ]
                    }
                    None => self.disparity_px,
                };
                let x0 = (f64::from(w.x) - dmax).floor().max(0.0);
                let x1 = (f64::from(w.right()) - dmin).ceil().min(f64::from(k.width));
                state.right.window = if x1 > x0 {
                    Rect::new(x0 as u32, w.y, (x1 - x0) as u32, w.height)
                } else {
                    Rect::new(0, w.y, 0, w.height)
                };
            }
            // Predicted outside the image: search everything.
            None => self.searches += 1,
        }
        Ok(Flow::Continue)
    }

    fn end_frame(&mut self, state: &PipelineState) {
        let Some((index, pose, f, cx, cy)) = self.pending.take() else {
            return;
        };
        match (state.measurement, state.target_position()) {
            (Some(m), Some(p)) if f > 0.0 => {
                let bearing = [
                    pose.pan + ((p.x - cx) / f).atan(),
                    pose.tilt - ((p.y - cy) / f).atan(),
                ];
                let rate = match self.track {
                    Some(t) if index > t.frame => {
                        let n = (index - t.frame) as f64;
                        [
                            (bearing[0] - t.bearing[0]) / n,
                            (bearing[1] - t.bearing[1]) / n,
                        ]
                    }
                    _ => [0.0; 2],
                };
                self.track = Some(Track {
                    frame: index,
                    bearing,
                    rate,
                    radius_px: m.radius_px,
                    disparity_px: m.disparity_px,
                    zoom: pose.zoom,
                });
            }
            _ => self.track = None,
        }
    }

    fn reset(&mut self) {
        self.track = None;
        self.pending = None;
        self.searches = 0;
    }
}
