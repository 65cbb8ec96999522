//! Binary masks, bit-packed: one bit per pixel, 64 pixels per word, rows padded to whole words.
//!
//! Why bits: the stages after segmentation (morphology, labelling) touch every pixel of the
//! window several times. With 64 pixels per machine word a 640-pixel row is 10 words, so an
//! erosion is a handful of shifts and ANDs per word and run extraction for labelling is
//! `trailing_zeros` over words. That is what makes the chain faster than the per-pixel
//! `GrayImage` versions in imageproc (which stay the reference in the tests).
//!
//! Invariant: bits at `x >= width` in the last word of a row are always zero, so whole-word
//! operations (counting, run extraction, comparisons) never see padding.

use image::GrayImage;

/// An axis-aligned pixel rectangle `[x, x + width) x [y, y + height)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Rect {
    pub fn new(x: u32, y: u32, width: u32, height: u32) -> Self {
        Self {
            x,
            y,
            width,
            height,
        }
    }

    /// The whole image.
    pub fn full(width: u32, height: u32) -> Self {
        Self::new(0, 0, width, height)
    }

    /// Rectangle from a centre and half-sizes (floating point, pixel-edge convention), clipped
    /// to an image of `width x height`; `None` if nothing is left.
    pub fn around(
        cx: f64,
        cy: f64,
        half_w: f64,
        half_h: f64,
        width: u32,
        height: u32,
    ) -> Option<Self> {
        if !(cx.is_finite() && cy.is_finite() && half_w.is_finite() && half_h.is_finite()) {
            return None;
        }
        let x0 = (cx - half_w).floor().max(0.0);
        let y0 = (cy - half_h).floor().max(0.0);
        let x1 = (cx + half_w).ceil().min(width as f64);
        let y1 = (cy + half_h).ceil().min(height as f64);
        (x1 > x0 && y1 > y0)
            .then(|| Self::new(x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32))
    }

    /// One past the last column.
    pub fn right(&self) -> u32 {
        self.x + self.width
    }

    /// One past the last row.
    pub fn bottom(&self) -> u32 {
        self.y + self.height
    }

    pub fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    pub fn is_empty(&self) -> bool {
        self.width == 0 || self.height == 0
    }

    /// Whether the rectangle is the whole of a `width x height` image.
    pub fn is_full(&self, width: u32, height: u32) -> bool {
        *self == Self::full(width, height)
    }
}

/// A bit-packed binary image (see the module docs for the layout).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct BitMask {
    width: u32,
    height: u32,
    words_per_row: usize,
    words: Vec<u64>,
}

impl BitMask {
    /// An all-zero mask.
    pub fn new(width: u32, height: u32) -> Self {
        let mut m = Self::default();
        m.reset(width, height);
        m
    }

    /// Makes the mask `width x height` and all zero, keeping the allocation when it suffices.
    pub fn reset(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.words_per_row = (width as usize).div_ceil(64);
        self.words.clear();
        self.words.resize(self.words_per_row * height as usize, 0);
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// The words of row `y`.
    pub fn row(&self, y: u32) -> &[u64] {
        let s = y as usize * self.words_per_row;
        &self.words[s..s + self.words_per_row]
    }

    /// The words of row `y`, mutable. Callers must keep the padding bits zero
    /// (see [`Self::tail_mask`]).
    pub fn row_mut(&mut self, y: u32) -> &mut [u64] {
        let s = y as usize * self.words_per_row;
        &mut self.words[s..s + self.words_per_row]
    }

    /// All words, row after row.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub(crate) fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// Valid bits of the last word of a row (all ones when the width is a multiple of 64).
    pub fn tail_mask(&self) -> u64 {
        tail_mask(self.width)
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        x < self.width && y < self.height && (self.row(y)[x as usize / 64] >> (x % 64)) & 1 == 1
    }

    pub fn set(&mut self, x: u32, y: u32, value: bool) {
        if x >= self.width || y >= self.height {
            return;
        }
        let w = &mut self.row_mut(y)[x as usize / 64];
        let bit = 1u64 << (x % 64);
        if value {
            *w |= bit;
        } else {
            *w &= !bit;
        }
    }

    /// `len` (at most 64) pixels of row `y` from column `x` on as bits (bit `i`: column
    /// `x + i`); columns and rows outside the mask read 0.
    pub fn bits(&self, x: i64, y: i64, len: u32) -> u64 {
        if y < 0 || y >= i64::from(self.height) || len == 0 {
            return 0;
        }
        let row = self.row(y as u32);
        let word = |k: i64| usize::try_from(k).ok().and_then(|k| row.get(k)).copied();
        let (k, offset) = (x.div_euclid(64), x.rem_euclid(64) as u32);
        let low = word(k).unwrap_or(0) >> offset;
        let high = match offset {
            0 => 0,
            _ => word(k + 1).unwrap_or(0) << (64 - offset),
        };
        // (Past the width the padding bits are zero.)
        (low | high) & (u64::MAX >> (64 - len.min(64)))
    }

    /// Number of set pixels.
    pub fn count_ones(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// From a grey image: non-zero is foreground (imageproc's convention).
    pub fn from_gray(img: &GrayImage) -> Self {
        let mut m = Self::new(img.width(), img.height());
        for (x, y, p) in img.enumerate_pixels() {
            if p[0] != 0 {
                m.set(x, y, true);
            }
        }
        m
    }

    /// To a grey image with foreground 255.
    pub fn to_gray(&self) -> GrayImage {
        GrayImage::from_fn(self.width, self.height, |x, y| {
            image::Luma([if self.get(x, y) { 255 } else { 0 }])
        })
    }
}

/// Valid bits of the last word of a row of `width` pixels.
pub(crate) fn tail_mask(width: u32) -> u64 {
    match width % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_get_and_padding() {
        let mut m = BitMask::new(70, 3);
        assert_eq!(m.words_per_row(), 2);
        m.set(69, 2, true);
        m.set(0, 0, true);
        m.set(70, 0, true); // outside: ignored
        assert!(m.get(69, 2) && m.get(0, 0) && !m.get(70, 0));
        assert_eq!(m.count_ones(), 2);
        assert_eq!(m.tail_mask(), (1 << 6) - 1);
        let g = m.to_gray();
        assert_eq!(BitMask::from_gray(&g), m);
    }

    #[test]
    fn bits_are_the_pixels_and_zero_outside() {
        let mut m = BitMask::new(150, 4);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for y in 0..4 {
            for x in 0..150 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                m.set(x, y, state % 3 == 0);
            }
        }
        for y in -2..6i64 {
            for x in -70..220i64 {
                for len in [1, 7, 31, 62, 63, 64] {
                    let want = (0..len).fold(0u64, |w, i| {
                        let (xx, yy) = (x + i64::from(i), y);
                        let inside = xx >= 0 && yy >= 0 && xx < 150 && yy < 4;
                        w | u64::from(inside && m.get(xx as u32, yy as u32)) << i
                    });
                    assert_eq!(m.bits(x, y, len), want, "x {x} y {y} len {len}");
                }
            }
        }
        assert_eq!(m.bits(0, 0, 0), 0);
    }

    #[test]
    fn rect_around_clips() {
        let r = Rect::around(5.0, 5.0, 10.0, 2.0, 100, 8).unwrap();
        assert_eq!(r, Rect::new(0, 3, 15, 4));
        assert!(Rect::around(-50.0, 5.0, 10.0, 2.0, 100, 8).is_none());
        assert!(Rect::around(f64::NAN, 5.0, 10.0, 2.0, 100, 8).is_none());
    }
}
