//! Measurement sources: what turns the world at a frame's capture time into a target
//! measurement. The ideal camera and the rendered frames through the vision pipeline answer
//! the same trait, so the loop does not change when the source does.

pub mod ideal;
pub mod interface;
pub mod make;
pub mod rendered;

pub use ideal::IdealCamera;
pub use interface::{
    Capture, FrameTruth, MeasurementSource, Observation, SourceView, WithLookback,
};
pub use make::make_source;
pub use rendered::RenderedPipelineSource;
