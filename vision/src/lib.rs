//! Vision side of avsim: the camera model, stereo frames, what a pipeline measures, and the
//! plugin stages that measure it. Knows nothing about motors or time steps.

pub mod camera;
pub mod frame;
pub mod measurement;
