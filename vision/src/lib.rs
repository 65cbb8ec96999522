//! Vision side of avsim: the camera model, stereo frames, what a pipeline measures, and the
//! plugin stages that measure it. Knows nothing about motors or time steps.
//!
//! * [`head`]: the three heads (shared, independent, vergence) and each camera's pose.
//! * [`stage`]: the [`stage::Stage`] trait and the [`stage::PipelineState`] stages share.
//! * [`registry`]: stage kinds by name, as `kind = "..."` in a scenario refers to them.
//! * [`pipeline`]: stages built from `[[vision.stages]]` tables, run and timed per frame.
//! * [`stages`]: the built-in kinds (segment, morphology, components, select, roi, stereo,
//!   triangulate, external).
//! * Fast paths with imageproc as their reference in tests: [`colour`] (segmentation LUTs),
//!   [`morph`] (bit-packed morphology), [`label`] (run-length connected components).

pub mod camera;
pub mod colour;
pub mod frame;
pub mod head;
pub mod label;
pub mod mask;
pub mod measurement;
pub mod morph;
pub mod pipeline;
pub mod rectify;
pub mod registry;
pub mod stage;
pub mod stage_kind;
pub mod stages;
pub mod synth;
