//! What a run records (time-series decimation, plots, the animation) and the thresholds of
//! its stability verdict, in SI units.

use serde::Serialize;

/// Bounds of `log.animation_width_px`.
pub const MIN_EYE_WIDTH_PX: u32 = 16;
pub const MAX_EYE_WIDTH_PX: u32 = 2048;
/// Tallest eye image in the animation, pixels: a camera taller than it is wide is scaled to
/// fit (the eye then narrower than `log.animation_width_px`).
pub const MAX_EYE_HEIGHT_PX: u32 = 2048;
/// Default and bounds of `log.animation_max_frames`.
pub const DEFAULT_ANIMATION_MAX_FRAMES: u32 = 600;
pub const MAX_ANIMATION_MAX_FRAMES: u32 = 100_000;
/// Most animation pixels in all (frames x frame pixels, about a GiB before compression): a
/// run with large frames keeps fewer than `log.animation_max_frames`.
pub const MAX_ANIMATION_PIXELS: u64 = 1 << 30;

/// `[log]`, validated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Log {
    /// One time-series row every this many physics steps (>= 1).
    pub every_n_steps: u32,
    /// Plots beside the CSV files.
    pub plots: bool,
    /// `avsim run` writes `animation.gif`.
    pub animation: bool,
    /// One animation frame every this many camera frames (>= 1).
    pub animation_every_n_frames: u32,
    /// Width of each eye's image in the animation, pixels.
    pub animation_width_px: u32,
    /// Most animation frames; a longer run is decimated evenly.
    pub animation_max_frames: u32,
}

impl Default for Log {
    fn default() -> Self {
        Self {
            every_n_steps: 1,
            plots: true,
            animation: false,
            animation_every_n_frames: 1,
            animation_width_px: 320,
            animation_max_frames: DEFAULT_ANIMATION_MAX_FRAMES,
        }
    }
}

/// `[stability]`, validated: the thresholds of the run's verdict (`crate::stability`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityRules {
    /// Envelope growth rate above which the loop is called unstable, 1/s.
    pub growth_per_s: f64,
    /// Oscillations smaller than this are treated as settled, rad.
    pub settle_tol_rad: f64,
    /// Fraction of the judged window with an axis at a limit that, with a sustained
    /// oscillation, makes a limit cycle.
    pub saturation_fraction: f64,
    /// Fraction of lost frames in the judged window that counts as a lost target.
    pub lost_fraction: f64,
}

impl Default for StabilityRules {
    /// The file's defaults: 0.02 1/s, 0.05 deg, 25 %, 50 %.
    fn default() -> Self {
        Self {
            growth_per_s: 0.02,
            settle_tol_rad: 0.05_f64.to_radians(),
            saturation_fraction: 0.25,
            lost_fraction: 0.5,
        }
    }
}
