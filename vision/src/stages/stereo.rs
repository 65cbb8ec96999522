//! `kind = "stereo"`: correspondence of the target along the epipolar line. The rig is
//! rectified, so the epipolar line of a left pixel is the same row of the right image and the
//! match is `x_R = x_L - d` with `d >= 0`.
//!
//! ```toml
//! [[vision.stages]]
//! kind = "stereo"
//! disparity_px = [0.0, 400.0]   # admissible disparities
//! max_row_offset_px = 2.0       # plus 10 % of the radius: centroid rows must agree this well
//! max_area_ratio = 2.0          # areas of the two blobs may differ by this factor
//! refine = "sad"                # centroid | sad
//! sad_radius_px = 2             # sad: integer disparities tried around the centroid one
//! required = false              # true: no match = lost frame; false: mono measurement
//! ```
//!
//! Matching: among the right components on the target's rows with an admissible disparity and a
//! similar area, the one with the lowest `|dy| + radius * |ln(area ratio)|`. Its centroid gives
//! a sub-pixel disparity (moments average the edge pixels). `refine = "sad"` then takes the sum
//! of absolute differences of grey levels (R+G+B) over the target's pixels and a one-pixel ring,
//! at integer disparities around that value, and fits a parabola through the minimum and its
//! neighbours: `d = d0 + (S(-1) - S(+1)) / (2 (S(-1) - 2 S(0) + S(+1)))`. The ring makes the
//! anti-aliased edge count, which a binary centroid cannot see. If the minimum is at the end of
//! the searched range, or the window leaves either image, the centroid disparity is kept.

use crate::frame::StereoFrame;
use crate::label::Blob;
use crate::mask::Rect;
use crate::registry::{parse_params, StageKind, StageParamError};
use crate::stage::{
    Flow, ImageState, LostReason, PipelineState, Reads, Stage, StageContext, StageError,
    StereoMatch,
};
use image::RgbImage;
use nalgebra::Point2;
use serde::Deserialize;

/// How the disparity of the matched blobs is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refine {
    /// Difference of the blob centroids.
    Centroid,
    /// Parabolic fit of the SAD around the centroid disparity.
    #[default]
    Sad,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default = "disparity")]
    disparity_px: [f64; 2],
    #[serde(default = "two")]
    max_row_offset_px: f64,
    #[serde(default = "two")]
    max_area_ratio: f64,
    #[serde(default)]
    refine: Refine,
    #[serde(default = "sad_radius")]
    sad_radius_px: u32,
    #[serde(default)]
    required: bool,
}

fn disparity() -> [f64; 2] {
    [0.0, 400.0]
}
fn two() -> f64 {
    2.0
}
fn sad_radius() -> u32 {
    2
}

/// The kind.
pub struct Stereo;

impl StageKind for Stereo {
    fn name(&self) -> &'static str {
        "stereo"
    }
    fn summary(&self) -> &'static str {
        "match the target in the right image on the same rows; sub-pixel disparity (centroid or SAD parabola)"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        let [lo, hi] = p.disparity_px;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return Err(StageParamError::new(
                "disparity_px",
                format!("must be [min, max] with 0 <= min <= max, got [{lo}, {hi}]"),
            ));
        }
        if !(p.max_row_offset_px >= 0.0 && p.max_row_offset_px.is_finite()) {
            return Err(StageParamError::new(
                "max_row_offset_px",
                format!("must be a finite number >= 0, got {}", p.max_row_offset_px),
            ));
        }
        if !(p.max_area_ratio >= 1.0 && p.max_area_ratio.is_finite()) {
            return Err(StageParamError::new(
                "max_area_ratio",
                format!("must be a finite number >= 1, got {}", p.max_area_ratio),
            ));
        }
        if !(1..=16).contains(&p.sad_radius_px) {
            return Err(StageParamError::new(
                "sad_radius_px",
                format!("must be in 1..=16, got {}", p.sad_radius_px),
            ));
        }
        Ok(Box::new(StereoStage {
            disparity_px: p.disparity_px,
            max_row_offset_px: p.max_row_offset_px,
            max_area_ratio: p.max_area_ratio,
            refine: p.refine,
            sad_radius_px: p.sad_radius_px,
            required: p.required,
            sad: Vec::new(),
            left_grey: Vec::new(),
            weight: Vec::new(),
            right_grey: Vec::new(),
        }))
    }
}

/// The matcher.
pub struct StereoStage {
    pub disparity_px: [f64; 2],
    pub max_row_offset_px: f64,
    pub max_area_ratio: f64,
    pub refine: Refine,
    pub sad_radius_px: u32,
    pub required: bool,
    /// Scratch of [`Self::sad_disparity`]: the sums per tested disparity, and one row of the
    /// left region's grey levels, its weights (all ones for a pixel that takes part, else
    /// zero) and the right region's grey levels.
    sad: Vec<u64>,
    left_grey: Vec<u32>,
    weight: Vec<u32>,
    right_grey: Vec<u32>,
}

impl StereoStage {
    fn best_match(&self, target: &Blob, right: &[Blob]) -> Option<(Blob, f64)> {
        let r = target.equivalent_radius();
        let tol = self.max_row_offset_px + 0.1 * r;
        let [dmin, dmax] = self.disparity_px;
        right
            .iter()
            .filter_map(|b| {
                let dy = (b.centroid.y - target.centroid.y).abs();
                let d = target.centroid.x - b.centroid.x;
                let ratio = b.area as f64 / target.area as f64;
                let ok = dy <= tol
                    && (dmin..=dmax).contains(&d)
                    && ratio <= self.max_area_ratio
                    && ratio >= 1.0 / self.max_area_ratio;
                ok.then(|| (*b, dy + r * ratio.ln().abs()))
            })
            .fold(None, |acc: Option<(Blob, f64)>, (b, c)| match acc {
                Some((_, bc)) if bc <= c => acc,
                _ => Some((b, c)),
            })
    }

    /// The pixels the SAD refinement reads for `target` at the centroid disparity: the target's
    /// box and a one-pixel ring in the left image, and those rows shifted by every tested
    /// disparity in the right one, as `(x0, y0, x1, y1)` each (half-open); `None` when a
    /// tested position leaves either image (then no SAD is computed).
    fn sad_regions(
        &self,
        width: u32,
        height: u32,
        target: &Blob,
        d_centroid: f64,
    ) -> Option<([i64; 4], [i64; 4])> {
        let (w, h) = (i64::from(width), i64::from(height));
        let rad = i64::from(self.sad_radius_px);
        let d0 = d_centroid.round() as i64;
        let b = target.bbox;
        let (x0, y0) = (i64::from(b.x) - 1, i64::from(b.y) - 1);
        let (x1, y1) = (i64::from(b.right()) + 1, i64::from(b.bottom()) + 1);
        // Every tested position must stay inside both images.
        if x0 < 0
            || y0 < 0
            || x1 > w
            || y1 > h
            || x0 - (d0 + rad + 1) < 0
            || x1 - (d0 - rad - 1) > w
        {
            return None;
        }
        let n = 2 * rad + 3;
        let d_lo = d0 - rad - 1;
        // Right region columns: x - d for x in [x0, x1), d in [d_lo, d_lo + n).
        let rx0 = x0 - (d_lo + n - 1);
        let rw = (x1 - x0) + n - 1;
        Some(([x0, y0, x1, y1], [rx0, y0, rx0 + rw, y1]))
    }

    /// Sub-pixel disparity by a parabola through the SAD minimum, or `None` when the minimum
    /// is not bracketed or the window does not fit.
    fn sad_disparity(
        &mut self,
        left: &RgbImage,
        right: &RgbImage,
        mask: &ImageState,
        target: &Blob,
        d_centroid: f64,
    ) -> Option<f64> {
        let ([x0, y0, x1, y1], [rx0, ..]) =
            self.sad_regions(left.width(), left.height(), target, d_centroid)?;
        let rad = i64::from(self.sad_radius_px);
        let d0 = d_centroid.round() as i64;
        // The pixels that take part: the target's mask pixels and a one-pixel ring (4-neighbours
        // of the mask), found from the mask's words. Every tested disparity is then a dense,
        // vectorised pass over each row: the absolute differences of all the row's left
        // pixels, weighted by 0 or all ones, against the right row shifted.
        let (win, mask) = (mask.window, &mask.mask);
        let (lr, rr) = (left.as_raw(), right.as_raw());
        let stride = left.width() as usize * 3;
        let grey = |raw: &[u8], x: i64, y: i64| {
            let i = y as usize * stride + x as usize * 3;
            u32::from(raw[i]) + u32::from(raw[i + 1]) + u32::from(raw[i + 2])
        };
        let n = (2 * rad + 3) as usize;
        let d_lo = d0 - rad - 1;
        let width = (x1 - x0) as usize;
        self.sad.clear();
        self.sad.resize(n, 0);
        self.left_grey.resize(width, 0);
        self.weight.resize(width, 0);
        self.right_grey.resize(width + n - 1, 0);
        let (mx, my) = (i64::from(win.x), i64::from(win.y));
        for y in y0..y1 {
            let mut any = false;
            for (c, weights) in self.weight.chunks_mut(62).enumerate() {
                // Columns x0 + 62 c .. of this row and their neighbours, in mask coordinates.
                let (x, yy, len) = (x0 + 62 * c as i64 - mx, y - my, weights.len() as u32);
                // Bit i: column i - 1 of the chunk, so bits i, i + 1, i + 2 are its left
                // neighbour, itself and its right neighbour.
                let row = mask.bits(x - 1, yy, len + 2);
                let vertical = mask.bits(x, yy - 1, len) | mask.bits(x, yy + 1, len);
                let taking = (row | row >> 1 | row >> 2 | vertical) & (u64::MAX >> (64 - len));
                any |= taking != 0;
                for (i, w) in weights.iter_mut().enumerate() {
                    *w = 0u32.wrapping_sub(((taking >> i) & 1) as u32);
                }
            }
            if !any {
                continue;
            }
            for (i, g) in self.left_grey.iter_mut().enumerate() {
                *g = grey(lr, x0 + i as i64, y);
            }
            for (i, g) in self.right_grey.iter_mut().enumerate() {
                *g = grey(rr, rx0 + i as i64, y);
            }
            // Disparity d_lo + k matches left column x0 + i with right column x0 + i - d_lo - k,
            // index i + n - 1 - k of the right row. Summed in `u32` lanes while the row's sum
            // cannot overflow them (terms below 2^10; any frame's row), else in `u64`.
            let narrow = width < 1 << 22;
            for (k, sad) in self.sad.iter_mut().enumerate() {
                let right = &self.right_grey[n - 1 - k..][..width];
                let pixels = self.left_grey.iter().zip(right).zip(&self.weight);
                let terms = pixels.map(|((&l, &r), &w)| l.abs_diff(r) & w);
                *sad += if narrow {
                    u64::from(terms.sum::<u32>())
                } else {
                    terms.map(u64::from).sum()
                };
            }
        }
        let (kmin, _) = self.sad.iter().enumerate().min_by_key(|(_, s)| **s)?;
        if kmin == 0 || kmin == n - 1 {
            return None;
        }
        let (sm, s0, sp) = (
            self.sad[kmin - 1] as f64,
            self.sad[kmin] as f64,
            self.sad[kmin + 1] as f64,
        );
        let denom = sm - 2.0 * s0 + sp;
        if denom <= 0.0 {
            return None;
        }
        let delta = 0.5 * (sm - sp) / denom;
        Some((d_lo + kmin as i64) as f64 + delta)
    }
}

impl Stage for StereoStage {
    fn reads(&self, frame: &StereoFrame, _ctx: &StageContext<'_>, state: &PipelineState) -> Reads {
        // Only the SAD refinement reads pixels: the regions `sad_disparity` reads, for the
        // match `process` will find.
        let (Refine::Sad, Some(target)) = (self.refine, state.target) else {
            return Reads::NOTHING;
        };
        let Some((right_blob, _)) = self.best_match(&target, &state.right.blobs) else {
            return Reads::NOTHING;
        };
        let d_centroid = target.centroid.x - right_blob.centroid.x;
        let rect = |[x0, y0, x1, y1]: [i64; 4]| {
            Some(Rect::new(
                x0 as u32,
                y0 as u32,
                (x1 - x0) as u32,
                (y1 - y0) as u32,
            ))
        };
        match self.sad_regions(frame.width(), frame.height(), &target, d_centroid) {
            Some((l, r)) => Reads {
                left: rect(l),
                right: rect(r),
            },
            None => Reads::NOTHING,
        }
    }

    fn process(
        &mut self,
        frame: &StereoFrame,
        _ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let Some(target) = state.target else {
            return Ok(Flow::Lost(LostReason::NoTarget));
        };
        let left_px = state.target_position().unwrap_or(target.centroid);
        let Some((right_blob, cost)) = self.best_match(&target, &state.right.blobs) else {
            return Ok(if self.required {
                Flow::Lost(LostReason::NoMatch)
            } else {
                Flow::Continue
            });
        };
        let d_centroid = target.centroid.x - right_blob.centroid.x;
        let disparity_px = match self.refine {
            Refine::Centroid => d_centroid,
            Refine::Sad => self
                .sad_disparity(&frame.left, &frame.right, &state.left, &target, d_centroid)
                .unwrap_or(d_centroid),
        };
        state.stereo = Some(StereoMatch {
            right_blob,
            right_px: Point2::new(left_px.x - disparity_px, right_blob.centroid.y),
            disparity_px,
            cost,
        });
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mask::BitMask;

    /// The SAD sums by their definition: every pixel of the target's box and ring whose mask
    /// bit or a 4-neighbour's is set, against the right pixel `disparity` to its left.
    fn reference_sad(
        left: &RgbImage,
        right: &RgbImage,
        mask: &ImageState,
        [x0, y0, x1, y1]: [i64; 4],
        disparities: std::ops::Range<i64>,
    ) -> Vec<u64> {
        let on = |x: i64, y: i64| {
            let (mx, my) = (x - i64::from(mask.window.x), y - i64::from(mask.window.y));
            mx >= 0 && my >= 0 && mask.mask.get(mx as u32, my as u32)
        };
        let grey = |img: &RgbImage, x: i64, y: i64| {
            img.get_pixel(x as u32, y as u32)
                .0
                .iter()
                .map(|&c| u64::from(c))
                .sum::<u64>()
        };
        disparities
            .map(|d| {
                let mut sum = 0;
                for y in y0..y1 {
                    for x in x0..x1 {
                        if on(x, y) || on(x - 1, y) || on(x + 1, y) || on(x, y - 1) || on(x, y + 1)
                        {
                            sum += grey(left, x, y).abs_diff(grey(right, x - d, y));
                        }
                    }
                }
                sum
            })
            .collect()
    }

    #[test]
    fn dense_sad_rows_give_the_sums_of_their_definition() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (w, h) = (200, 70);
        for case in 0..12 {
            let left = RgbImage::from_fn(w, h, |_, _| image::Rgb([0, 1, 2].map(|_| next() as u8)));
            let right = RgbImage::from_fn(w, h, |_, _| image::Rgb([0, 1, 2].map(|_| next() as u8)));
            // The box starts at the window's edge in half the cases (its ring leaves the mask),
            // and is up to 130 columns wide (several 62-column chunks).
            let bbox = Rect::new(60 + (next() % 5) as u32, 8, 10 + (next() % 120) as u32, 30);
            let window = if case % 2 == 0 {
                Rect::new(bbox.x, bbox.y, bbox.width, bbox.height)
            } else {
                Rect::new(bbox.x - 3, 2, bbox.width + 6, 60)
            };
            let mut mask = BitMask::new(window.width, window.height);
            for y in 0..window.height {
                for x in 0..window.width {
                    mask.set(x, y, next() % 4 == 0);
                }
            }
            let state = ImageState {
                window,
                mask,
                blobs: vec![],
            };
            let target = Blob {
                area: 1,
                bbox,
                centroid: Point2::new(100.0, 20.0),
                cov: [1.0, 0.0, 1.0],
                first_pixel: 0,
            };
            let mut stage = StereoStage {
                disparity_px: [0.0, 100.0],
                max_row_offset_px: 2.0,
                max_area_ratio: 2.0,
                refine: Refine::Sad,
                sad_radius_px: 1 + (case % 4) as u32,
                required: false,
                sad: vec![],
                left_grey: vec![],
                weight: vec![],
                right_grey: vec![],
            };
            let d_centroid = 20.3 + case as f64;
            let (boxes, _) = stage.sad_regions(w, h, &target, d_centroid).expect("fits");
            let rad = i64::from(stage.sad_radius_px);
            let d_lo = d_centroid.round() as i64 - rad - 1;
            let want = reference_sad(&left, &right, &state, boxes, d_lo..d_lo + 2 * rad + 3);
            let _ = stage.sad_disparity(&left, &right, &state, &target, d_centroid);
            assert_eq!(stage.sad, want, "case {case}");
        }
    }
}
