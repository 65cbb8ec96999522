//! A captured stereo pair: the unit of work that flows from the renderer (or a real camera) into
//! the vision pipeline.
//!
//! The buffers are meant to be reused frame after frame: a producer writes into an existing
//! `StereoFrame` of the right size without allocating (see [`StereoFrame::ensure_size`]).

use crate::camera::HeadPose;
use crate::head::EyePose;
use crate::mask::Rect;
use image::RgbImage;

/// The pixels a stage reads from each image in its next `process` call (see [`crate::stage::Stage::reads`]).
///
/// A frame whose pixels are produced on demand (a renderer drawing only what is read) makes
/// these rectangles final before the stage runs; pixels outside them may be unset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reads {
    /// Region of the left image, `None` for none of it.
    pub left: Option<Rect>,
    /// Region of the right image.
    pub right: Option<Rect>,
}

impl Reads {
    /// No pixel at all (a stage working on masks, blobs or the pose only).
    pub const NOTHING: Reads = Reads {
        left: None,
        right: None,
    };

    /// Both whole images: what a stage that does not say otherwise is given.
    pub fn whole(frame: &StereoFrame) -> Self {
        let r = Rect::full(frame.width(), frame.height());
        Self {
            left: Some(r),
            right: Some(r),
        }
    }

    /// True when nothing is read.
    pub fn is_nothing(&self) -> bool {
        let empty = |r: &Option<Rect>| r.is_none_or(|r| r.is_empty());
        empty(&self.left) && empty(&self.right)
    }
}

/// Left and right RGB images captured together, with the capture instant and the head pose.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoFrame {
    /// Image of the left camera (the one at `-T/2` along the head's right vector).
    pub left: RgbImage,
    /// Image of the right camera.
    pub right: RgbImage,
    /// Simulated capture instant, seconds (end of the exposure).
    pub t_capture_s: f64,
    /// Head pose during the capture (mean over the exposure when the head moves); the left
    /// camera's axes on a head whose cameras move apart.
    pub pose: HeadPose,
    /// Each camera's pose at that mean, when the source knows it (a rendered frame; what
    /// rectification warps by).
    pub eyes: Option<[EyePose; 2]>,
}

impl StereoFrame {
    /// A black frame of the given size, at time 0 with the default pose.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            left: RgbImage::new(width, height),
            right: RgbImage::new(width, height),
            t_capture_s: 0.0,
            pose: HeadPose::default(),
            eyes: None,
        }
    }

    /// Image width in pixels (both images have the same size).
    pub fn width(&self) -> u32 {
        self.left.width()
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.left.height()
    }

    /// Makes both images `width x height`, reallocating only when the size differs; the pixel
    /// contents are unspecified afterwards if a reallocation happened.
    pub fn ensure_size(&mut self, width: u32, height: u32) {
        for img in [&mut self.left, &mut self.right] {
            if img.dimensions() != (width, height) {
                *img = RgbImage::new(width, height);
            }
        }
    }
}

/// A stereo frame whose pixels may be produced only when a stage first reads them (a renderer
/// drawing on demand). [`crate::pipeline::Pipeline::process_on_demand`] makes each stage's
/// [`Reads`] final before the stage runs, and times that apart from the stage.
pub trait LazyFrame {
    /// The frame: size and pose always valid, pixels valid where materialised.
    fn frame(&self) -> &StereoFrame;
    /// Makes the pixels of `reads` final (those already made stay as they are).
    fn materialise(&mut self, reads: &Reads);
}

/// A frame whose pixels are all there already.
impl LazyFrame for StereoFrame {
    fn frame(&self) -> &StereoFrame {
        self
    }
    fn materialise(&mut self, _reads: &Reads) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ensure_size_keeps_the_buffers_when_the_size_matches() {
        let mut f = StereoFrame::new(8, 4);
        f.left.as_mut()[0] = 7;
        let ptr = f.left.as_ptr();
        f.ensure_size(8, 4);
        assert_eq!(f.left.as_ptr(), ptr);
        assert_eq!(f.left.as_raw()[0], 7);
        f.ensure_size(3, 5);
        assert_eq!(f.left.dimensions(), (3, 5));
        assert_eq!(f.right.dimensions(), (3, 5));
        assert_eq!((f.width(), f.height()), (3, 5));
    }
}
