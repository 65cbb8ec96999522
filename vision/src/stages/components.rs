//! `kind = "components"`: connected components of the masks with area, bounding box, centroid
//! and second moments.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "components"
//! connectivity = "8"   # "4" or "8"
//! min_area = 6         # smaller components are dropped, pixels
//! ```

use crate::frame::StereoFrame;
use crate::label::{Connectivity, Labeller};
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{Flow, LostReason, PipelineState, Reads, Stage, StageContext, StageError};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default)]
    connectivity: Connectivity,
    #[serde(default = "one")]
    min_area: u64,
}

fn one() -> u64 {
    1
}

/// The kind.
pub struct Components;

impl StageKind for Components {
    fn name(&self) -> &'static str {
        "components"
    }
    fn summary(&self) -> &'static str {
        "connected components with area, bounding box, centroid and moments (run-length union-find)"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        Ok(Box::new(ComponentsStage::new(p.connectivity, p.min_area)))
    }
}

/// Labels both masks.
pub struct ComponentsStage {
    connectivity: Connectivity,
    min_area: u64,
    labeller: Labeller,
}

impl ComponentsStage {
    pub fn new(connectivity: Connectivity, min_area: u64) -> Self {
        Self {
            connectivity,
            min_area,
            labeller: Labeller::default(),
        }
    }
}

impl Stage for ComponentsStage {
    fn reads(
        &self,
        _frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        _state: &PipelineState,
    ) -> Reads {
        // Works on the masks only.
        Reads::NOTHING
    }

    fn process(
        &mut self,
        _frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        for side in [&mut state.left, &mut state.right] {
            let origin = (side.window.x, side.window.y);
            self.labeller.label(
                &side.mask,
                origin,
                self.connectivity,
                self.min_area,
                &mut side.blobs,
            );
        }
        if state.left.blobs.is_empty() {
            return Ok(Flow::Lost(LostReason::NoBlob));
        }
        Ok(Flow::Continue)
    }
}
