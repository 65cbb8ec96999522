//! Binary morphology on bit-packed masks: erosion, dilation, opening, closing with a square
//! (chessboard, imageproc's `Norm::LInf`) or diamond (city-block, `Norm::L1`) structuring
//! element of radius `k`.
//!
//! Semantics are imageproc's (`imageproc::morphology::{erode, dilate}`): a pixel survives
//! erosion iff every pixel of the image within distance `k` is foreground, and is set by
//! dilation iff some pixel of the image within distance `k` is foreground. Pixels outside the
//! image do not count either way. One documented difference: imageproc's distance transform
//! saturates at `min(width + height, 255)`, so on a mask with no background (erosion) or no
//! foreground (dilation) and `k >= min(width + height, 255)` it returns the opposite of the
//! input; here such a mask is left as it is, which is what the definition says.
//!
//! Why it is fast: the square is separable (a horizontal segment then a vertical one), and a
//! horizontal segment on 64-pixel words is `2k` shifted ANDs (ORs); a vertical one is an AND
//! (OR) of `2k + 1` rows. The diamond is `k` crosses (`k`-fold Minkowski sum), and erosion by
//! a cross is the AND of a radius-1 horizontal and vertical erosion. The clipping at the image
//! border composes correctly because lattice paths between two pixels stay inside their
//! bounding box, hence inside the image.

use crate::mask::{tail_mask, BitMask};
use serde::{Deserialize, Serialize};

/// Shape of the structuring element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// `(2k+1) x (2k+1)` square: chessboard distance, imageproc `Norm::LInf`, OpenCV `MORPH_RECT`.
    #[default]
    Square,
    /// City-block ball: imageproc `Norm::L1`, OpenCV `MORPH_CROSS` for `k = 1`.
    Diamond,
}

/// Largest radius the word-shift implementation supports.
pub const MAX_RADIUS: u32 = 63;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Op {
    Erode,
    Dilate,
}

/// Two scratch masks, kept between frames so that no call allocates.
#[derive(Debug, Clone, Default)]
pub struct MorphScratch {
    tmp: BitMask,
    tmp2: BitMask,
}

/// Horizontal pass of radius `k` over every row of `src` into `dst` (same size). The words
/// are read in place, each with its neighbours: a copy into a padded row, read back at once
/// by wider loads, stalled on the store forwarding of every row.
fn horizontal(src: &BitMask, dst: &mut BitMask, k: u32, op: Op) {
    let wpr = src.words_per_row();
    let tail = src.tail_mask();
    // Outside the image: ones for erosion (does not erode), zeros for dilation.
    let fill = if op == Op::Erode { u64::MAX } else { 0 };
    for y in 0..src.height() {
        let row = src.row(y);
        // Word `i` of the row, `fill` outside it; for erosion the padding bits count as set.
        let word = |i: usize| match row.get(i) {
            Some(&w) if op == Op::Erode && i == wpr - 1 => w | !tail,
            Some(&w) => w,
            None => fill,
        };
        let out = dst.row_mut(y);
        for (i, o) in out.iter_mut().enumerate() {
            let (prev, cur, next) = (i.checked_sub(1).map_or(fill, word), word(i), word(i + 1));
            *o = if k == 1 {
                // The common radius, without the loop.
                let from_left = (cur << 1) | (prev >> 63);
                let from_right = (cur >> 1) | (next << 63);
                match op {
                    Op::Erode => cur & from_left & from_right,
                    Op::Dilate => cur | from_left | from_right,
                }
            } else {
                let mut acc = cur;
                for s in 1..=k {
                    // Pixel x takes the value of x - s (`from_left`) and of x + s (`from_right`).
                    let from_left = (cur << s) | (prev >> (64 - s));
                    let from_right = (cur >> s) | (next << (64 - s));
                    match op {
                        Op::Erode => acc &= from_left & from_right,
                        Op::Dilate => acc |= from_left | from_right,
                    }
                }
                acc
            };
        }
        out[wpr - 1] &= tail;
    }
}

/// Vertical pass of radius `k`: row `y` of `dst` is the AND (OR) of rows `y-k..=y+k` of `src`
/// that exist.
fn vertical(src: &BitMask, dst: &mut BitMask, k: u32, op: Op) {
    let h = src.height();
    let wpr = src.words_per_row();
    let (s, d) = (src.words(), dst.words_mut());
    for y in 0..h {
        let lo = y.saturating_sub(k) as usize;
        let hi = (y + k).min(h - 1) as usize;
        let out = &mut d[y as usize * wpr..(y as usize + 1) * wpr];
        out.copy_from_slice(&s[lo * wpr..(lo + 1) * wpr]);
        for yy in lo + 1..=hi {
            let r = &s[yy * wpr..(yy + 1) * wpr];
            match op {
                Op::Erode => out.iter_mut().zip(r).for_each(|(o, w)| *o &= w),
                Op::Dilate => out.iter_mut().zip(r).for_each(|(o, w)| *o |= w),
            }
        }
    }
}

fn apply(mask: &mut BitMask, shape: Shape, k: u32, op: Op, s: &mut MorphScratch) {
    if k == 0 || mask.width() == 0 || mask.height() == 0 {
        return;
    }
    let k = k.min(MAX_RADIUS);
    let (w, h) = (mask.width(), mask.height());
    s.tmp.reset(w, h);
    match shape {
        Shape::Square => {
            horizontal(mask, &mut s.tmp, k, op);
            vertical(&s.tmp, mask, k, op);
        }
        Shape::Diamond => {
            s.tmp2.reset(w, h);
            for _ in 0..k {
                horizontal(mask, &mut s.tmp, 1, op);
                vertical(mask, &mut s.tmp2, 1, op);
                let combine = |a: &mut u64, b: &u64| match op {
                    Op::Erode => *a &= b,
                    Op::Dilate => *a |= b,
                };
                s.tmp
                    .words_mut()
                    .iter_mut()
                    .zip(s.tmp2.words())
                    .for_each(|(a, b)| combine(a, b));
                std::mem::swap(mask, &mut s.tmp);
            }
        }
    }
    debug_assert!(padding_is_clear(mask));
}

fn padding_is_clear(mask: &BitMask) -> bool {
    let wpr = mask.words_per_row();
    let tail = tail_mask(mask.width());
    (0..mask.height()).all(|y| mask.row(y)[wpr - 1] & !tail == 0)
}

/// Erosion in place.
pub fn erode(mask: &mut BitMask, shape: Shape, k: u32, s: &mut MorphScratch) {
    apply(mask, shape, k, Op::Erode, s);
}

/// Dilation in place.
pub fn dilate(mask: &mut BitMask, shape: Shape, k: u32, s: &mut MorphScratch) {
    apply(mask, shape, k, Op::Dilate, s);
}

/// Opening (erosion then dilation): removes specks smaller than the element.
pub fn open(mask: &mut BitMask, shape: Shape, k: u32, s: &mut MorphScratch) {
    erode(mask, shape, k, s);
    dilate(mask, shape, k, s);
}

/// Closing (dilation then erosion): fills holes and gaps smaller than the element.
pub fn close(mask: &mut BitMask, shape: Shape, k: u32, s: &mut MorphScratch) {
    dilate(mask, shape, k, s);
    erode(mask, shape, k, s);
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::GrayImage;
    use imageproc::distance_transform::Norm;
    use proptest::prelude::*;

    fn norm(shape: Shape) -> Norm {
        match shape {
            Shape::Square => Norm::LInf,
            Shape::Diamond => Norm::L1,
        }
    }

    /// imageproc's result, except in its documented saturation case (see the module docs),
    /// where the definition says the mask is unchanged.
    fn reference(img: &GrayImage, shape: Shape, k: u8, op: Op) -> GrayImage {
        let (w, h) = img.dimensions();
        let saturated = u32::from(k) >= (w + h).min(255);
        let any_bg = img.pixels().any(|p| p[0] == 0);
        let any_fg = img.pixels().any(|p| p[0] != 0);
        match op {
            Op::Erode if saturated && !any_bg => img.clone(),
            Op::Dilate if saturated && !any_fg => img.clone(),
            Op::Erode => imageproc::morphology::erode(img, norm(shape), k),
            Op::Dilate => imageproc::morphology::dilate(img, norm(shape), k),
        }
    }

    fn mask_strategy() -> impl Strategy<Value = GrayImage> {
        // Sizes include 1xN, Nx1 and widths around word boundaries; densities from empty to full.
        (1u32..140, 1u32..40, 0u32..=4).prop_flat_map(|(w, h, density)| {
            proptest::collection::vec(0u32..4, (w * h) as usize).prop_map(move |v| {
                GrayImage::from_fn(w, h, |x, y| {
                    let r = v[(y * w + x) as usize];
                    let on = match density {
                        0 => false,
                        4 => true,
                        d => r < d,
                    };
                    image::Luma([if on { 255 } else { 0 }])
                })
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn erode_and_dilate_match_imageproc(
            img in mask_strategy(),
            k in 0u8..6,
            diamond in any::<bool>(),
        ) {
            let shape = if diamond { Shape::Diamond } else { Shape::Square };
            let mut s = MorphScratch::default();
            for op in [Op::Erode, Op::Dilate] {
                let mut m = BitMask::from_gray(&img);
                apply(&mut m, shape, u32::from(k), op, &mut s);
                let want = reference(&img, shape, k, op);
                prop_assert_eq!(m.to_gray(), want, "{:?} {:?} k={}", shape, op as u8, k);
            }
        }

        #[test]
        fn open_and_close_match_imageproc(img in mask_strategy(), k in 1u8..4) {
            let mut s = MorphScratch::default();
            let mut m = BitMask::from_gray(&img);
            open(&mut m, Shape::Square, u32::from(k), &mut s);
            let e = reference(&img, Shape::Square, k, Op::Erode);
            prop_assert_eq!(m.to_gray(), reference(&e, Shape::Square, k, Op::Dilate));
            let mut m = BitMask::from_gray(&img);
            close(&mut m, Shape::Square, u32::from(k), &mut s);
            let d = reference(&img, Shape::Square, k, Op::Dilate);
            prop_assert_eq!(m.to_gray(), reference(&d, Shape::Square, k, Op::Erode));
        }
    }

    #[test]
    fn opening_removes_a_speck_and_keeps_a_block() {
        let mut m = BitMask::new(20, 10);
        m.set(2, 2, true);
        for y in 3..8 {
            for x in 10..16 {
                m.set(x, y, true);
            }
        }
        let mut s = MorphScratch::default();
        open(&mut m, Shape::Square, 1, &mut s);
        assert!(!m.get(2, 2));
        assert_eq!(m.count_ones(), 30);
    }
}
