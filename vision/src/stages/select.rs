//! `kind = "select"`: picks the target among the left image's components.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "select"
//! by = "circular"          # largest | circular | nearest
//! min_area = 6             # pixels
//! max_area = 1e9           # pixels
//! min_circularity = 0.0    # see Blob::circularity
//! max_jump_px = 1e9        # nearest: farther than this from the prediction is not the target
//! ```
//!
//! `nearest` needs a prediction (from a `roi` stage or the caller's hint) and falls back to
//! `circular` without one; it is what keeps a tracker on its target when a same-coloured
//! distractor enters the view.

use crate::frame::StereoFrame;
use crate::label::Blob;
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, LostReason, PipelineState, Reads, Stage, StageContext, StageError};
use serde::Deserialize;

/// Selection rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectBy {
    /// Largest area.
    Largest,
    /// Highest `circularity * ln(1 + area)`: round, and not a speck.
    #[default]
    Circular,
    /// Closest centroid to the predicted position.
    Nearest,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default)]
    by: SelectBy,
    #[serde(default = "one")]
    min_area: u64,
    #[serde(default = "huge")]
    max_area: f64,
    #[serde(default)]
    min_circularity: f64,
    #[serde(default = "huge")]
    max_jump_px: f64,
}

fn one() -> u64 {
    1
}

fn huge() -> f64 {
    1e12
}

/// The kind.
pub struct Select;

impl StageKind for Select {
    fn name(&self) -> &'static str {
        "select"
    }
    fn summary(&self) -> &'static str {
        "choose the target component: largest, most circular, or nearest to the prediction"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        if !(0.0..=1.0).contains(&p.min_circularity) {
            return Err(StageParamError::new(
                "min_circularity",
                format!("must be in [0, 1], got {}", p.min_circularity),
            ));
        }
        if p.max_jump_px.is_nan() || p.max_jump_px <= 0.0 {
            return Err(StageParamError::new(
                "max_jump_px",
                format!("must be > 0, got {}", p.max_jump_px),
            ));
        }
        Ok(Box::new(SelectStage {
            by: p.by,
            min_area: p.min_area,
            max_area: p.max_area,
            min_circularity: p.min_circularity,
            max_jump_px: p.max_jump_px,
        }))
    }
}

/// Picks `state.target` from `state.left.blobs`.
pub struct SelectStage {
    pub by: SelectBy,
    pub min_area: u64,
    pub max_area: f64,
    pub min_circularity: f64,
    pub max_jump_px: f64,
}

fn circular_score(b: &Blob) -> f64 {
    b.circularity() * (1.0 + b.area as f64).ln()
}

impl Stage for SelectStage {
    fn reads(
        &self,
        _frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        _state: &PipelineState,
    ) -> Reads {
        // Works on the components only.
        Reads::NOTHING
    }

    fn process(
        &mut self,
        _frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let candidates = state.left.blobs.iter().filter(|b| {
            b.area >= self.min_area
                && (b.area as f64) <= self.max_area
                && b.circularity() >= self.min_circularity
        });
        let prediction = state.prediction.map(|p| p.left_px).or(ctx.hint);
        // Scores are "higher is better"; ties keep the earlier blob (raster order), so the
        // choice depends on the mask alone.
        let best = |score: &dyn Fn(&Blob) -> f64| {
            candidates
                .clone()
                .map(|b| (score(b), b))
                .filter(|(s, _)| s.is_finite())
                .fold(None::<(f64, &Blob)>, |acc, (s, b)| match acc {
                    Some((bs, _)) if bs >= s => acc,
                    _ => Some((s, b)),
                })
                .map(|(_, b)| *b)
        };
        let target = match (self.by, prediction) {
            (SelectBy::Largest, _) => best(&|b| b.area as f64),
            (SelectBy::Circular, _) | (SelectBy::Nearest, None) => best(&circular_score),
            (SelectBy::Nearest, Some(p)) => best(&|b| {
                let d = (b.centroid - p).norm();
                if d <= self.max_jump_px {
                    -d
                } else {
                    f64::NAN
                }
            }),
        };
        state.target = target;
        Ok(match target {
            Some(_) => Flow::Continue,
            None => Flow::Lost(LostReason::NoTarget),
        })
    }
}
