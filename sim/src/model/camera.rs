//! The stereo camera as the loop sees it: frame rate, rig, pixel noise, how frames are made.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Camera {
    pub model: CameraModelKind,
    /// How rendered frames are drawn (no effect on results; not serialised).
    #[serde(skip)]
    pub render: RenderMode,
    pub frame_rate_hz: f64,
    pub rig: vision::camera::StereoRig,
    pub pixel_noise_px: f64,
}

impl Camera {
    /// Frame period, s.
    pub fn frame_period_s(&self) -> f64 {
        1.0 / self.frame_rate_hz
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraModelKind {
    /// Analytic pinhole projection of the target centre.
    #[default]
    Ideal,
    /// Rendered frames.
    Rendered,
}

/// How a rendered camera draws its frames (`camera.render`). Both give the same pixels to
/// every stage, so the runs' results are the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderMode {
    /// Only the pixels the vision stages declare they read (the ROI windows, the stereo
    /// search band); a stage that declares nothing gets the whole frame.
    #[default]
    OnDemand,
    /// Every pixel of every frame, before the pipeline runs.
    Full,
}

/// Most memory a snapshot may take, bytes: the stereo pair, its marked copies, the side by
/// side image, the rectified pair and their PNG encodings, about
/// [`SNAPSHOT_BYTES_PER_PIXEL`] bytes per camera pixel (a 16384 x 16384 camera measured 5.5 GB
/// before the rectified pair was added: 24 bytes a pixel, plus 6 for the pair and their PNGs).
pub const MAX_SNAPSHOT_BYTES: u64 = 2 << 30;
pub const SNAPSHOT_BYTES_PER_PIXEL: u64 = 36;
