//! Synthetic stereo renderer: what the two cameras of the head see, with exact ground truth.
//!
//! A [`SceneConfig`] (the scenario's `[scene]` table) describes the target sphere, the light,
//! the background (a procedural room or a picture at infinity), distractor objects and the
//! sensor (noise, exposure). A [`Renderer`] draws a [`vision::frame::StereoFrame`] for a list of
//! [`ExposureSample`]s using the same [`vision::camera`] model as the ideal measurement, and
//! returns the [`GroundTruth`]: where the target really is in each image, including the true
//! centroid of its (elliptical, off-axis) disk.
//!
//! With `camera.model = "rendered"` the engine renders every frame and hands it to the vision
//! pipeline (`crate::rendered`). `crate::snapshot` renders one instant of a run (`avsim render`),
//! [`annotate`] marks the truth on the images.
//!
//! Cost is kept to a few nanoseconds per pixel: background textures are precomputed with the
//! lighting baked in and kept as rip-map levels (`texture.rs`); walls are planes whose texture
//! coordinates are projective-linear along a row, sampled exactly every 16 pixels and
//! interpolated between (`sampler.rs`: one of the simplifications, at most a third of a texel off
//! on real views); objects are evaluated only inside their bounding boxes, one object alone on a
//! stretch of row in one vectorised pass; noise is a counter-based hash into a Gaussian table.
//! See `BENCHMARKS.md` for the measured figures.

pub mod annotate;
mod backdrop;
mod conic;
mod error;
mod noise;
mod objects;
mod renderer;
mod room;
mod sampler;
pub mod simd;
#[doc(hidden)]
pub mod simd_check;
mod texture;
mod truth;

pub use crate::scenario::scene::{
    BackgroundConfig, BoxDistractor, Distractor, ImageBackdropConfig, LightConfig, PlainConfig,
    Rgb8, RoomConfig, SceneConfig, SensorConfig, SphereDistractor, TargetConfig,
    DEFAULT_TARGET_RADIUS_M, MAX_BLUR_SAMPLES, MAX_DISTRACTORS,
};
pub use conic::{Ellipse, SphereImage};
pub use error::RenderError;
pub use renderer::{mean_pose, ExposureSample, Renderer};
pub use truth::{EyeTruth, GroundTruth};
