//! `kind = "triangulate"`: the pipeline's result. From the left target position and the stereo
//! match, eq. 8-11 of the paper (`X = x T/d, Y = y T/d, Z = f T/d`) through
//! [`Measurement::from_stereo`], so the ideal camera and the pipeline compute the pixel errors,
//! disparity and position the same way.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "triangulate"
//! mono_confidence = 0.5   # confidence factor when there is no stereo match (no depth)
//! ```
//!
//! Confidence is the target's circularity (a half-visible ball at the image border is less
//! trustworthy), times `mono_confidence` without a match.

use crate::frame::StereoFrame;
use crate::measurement::Measurement;
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, LostReason, PipelineState, Reads, Stage, StageContext, StageError};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default = "half")]
    mono_confidence: f64,
}

fn half() -> f64 {
    0.5
}

/// The kind.
pub struct Triangulate;

impl StageKind for Triangulate {
    fn name(&self) -> &'static str {
        "triangulate"
    }
    fn summary(&self) -> &'static str {
        "measurement from the target and its stereo match: pixel errors, disparity, X/Y/Z (eq. 8-11)"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        if !(0.0..=1.0).contains(&p.mono_confidence) {
            return Err(StageParamError::new(
                "mono_confidence",
                format!("must be in [0, 1], got {}", p.mono_confidence),
            ));
        }
        Ok(Box::new(TriangulateStage {
            mono_confidence: p.mono_confidence,
        }))
    }
}

/// Writes `state.measurement`.
pub struct TriangulateStage {
    pub mono_confidence: f64,
}

impl Stage for TriangulateStage {
    fn reads(
        &self,
        _frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        _state: &PipelineState,
    ) -> Reads {
        // Works on the match and the pose only.
        Reads::NOTHING
    }

    fn process(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let (Some(target), Some(left_px)) = (state.target, state.target_position()) else {
            return Ok(Flow::Lost(LostReason::NoTarget));
        };
        let right_px = state.stereo.map(|s| s.right_px);
        let mut confidence = target.circularity().clamp(0.0, 1.0);
        if right_px.is_none() {
            confidence *= self.mono_confidence;
        }
        // A rectified pair has its own principal point and baseline (its cameras' distance).
        let (k, baseline_m) = match &state.rectification {
            Some(r) => (r.intrinsics(&ctx.camera.intrinsics), r.baseline_m),
            None => (ctx.camera.intrinsics, ctx.camera.baseline_m),
        };
        state.measurement = Some(Measurement::from_stereo(
            &k,
            frame.pose.zoom,
            baseline_m,
            left_px,
            right_px,
            target.equivalent_radius(),
            confidence,
        ));
        Ok(Flow::Continue)
    }
}
