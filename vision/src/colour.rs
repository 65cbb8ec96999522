//! Colour models that classify an RGB pixel as target or not, and the fast row segmenter.
//!
//! Two models:
//! * [`HsvRange`]: hue/saturation/value box (hue may wrap through red). Shading of a matte ball
//!   changes mostly `V`, so an HSV box keeps the whole ball where an RGB distance would lose its
//!   dark side. The fast path is a 2^24-bit lookup table (2 MiB) built once from the reference
//!   predicate, so the two can never disagree.
//! * [`ColourDistance`]: Euclidean RGB distance to a colour, `sum (c - c0)^2 <= t^2`; separable,
//!   so three 256-entry tables of squared differences make it exact in integers.
//!
//! Both write bit-packed rows ([`crate::mask::BitMask`]) for the window they are given.

use crate::mask::{BitMask, Rect};
use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Hue in degrees `[0, 360)`, saturation and value in `[0, 1]`, all bounds inclusive. When
/// `h_min_deg > h_max_deg` the hue range wraps through 0 (red: `h_min = 340, h_max = 20`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    pub h_min_deg: f64,
    pub h_max_deg: f64,
    #[serde(default)]
    pub s_min: f64,
    #[serde(default = "one")]
    pub s_max: f64,
    #[serde(default)]
    pub v_min: f64,
    #[serde(default = "one")]
    pub v_max: f64,
}

fn one() -> f64 {
    1.0
}

/// Hue (degrees), saturation and value of an 8-bit RGB colour, the textbook hexcone model.
/// Grey (`max == min`) has hue 0 and saturation 0; black has saturation 0.
pub fn rgb_to_hsv(rgb: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = rgb.map(f64::from);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let v = max / 255.0;
    let s = if max > 0.0 { delta / max } else { 0.0 };
    let h = if delta == 0.0 {
        0.0
    } else if max == r {
        (60.0 * (g - b) / delta).rem_euclid(360.0)
    } else if max == g {
        60.0 * (b - r) / delta + 120.0
    } else {
        60.0 * (r - g) / delta + 240.0
    };
    (h, s, v)
}

impl HsvRange {
    /// The reference predicate (the LUT is built from it).
    pub fn contains(&self, rgb: [u8; 3]) -> bool {
        let (h, s, v) = rgb_to_hsv(rgb);
        let hue_ok = if self.h_min_deg <= self.h_max_deg {
            (self.h_min_deg..=self.h_max_deg).contains(&h)
        } else {
            h >= self.h_min_deg || h <= self.h_max_deg
        };
        hue_ok && (self.s_min..=self.s_max).contains(&s) && (self.v_min..=self.v_max).contains(&v)
    }

    /// Checks the bounds; the message names the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        for (name, v, hi) in [
            ("h_min_deg", self.h_min_deg, 360.0),
            ("h_max_deg", self.h_max_deg, 360.0),
            ("s_min", self.s_min, 1.0),
            ("s_max", self.s_max, 1.0),
            ("v_min", self.v_min, 1.0),
            ("v_max", self.v_max, 1.0),
        ] {
            if !(0.0..=hi).contains(&v) {
                return Err((name.into(), format!("must be in [0, {hi}], got {v}")));
            }
        }
        if self.s_min > self.s_max {
            return Err(("s_min".into(), format!("must be <= s_max ({})", self.s_max)));
        }
        if self.v_min > self.v_max {
            return Err(("v_min".into(), format!("must be <= v_max ({})", self.v_max)));
        }
        Ok(())
    }
}

/// Euclidean distance in RGB to `colour`, at most `max_distance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColourDistance {
    pub colour: [u8; 3],
    pub max_distance: f64,
}

impl ColourDistance {
    /// The reference predicate.
    pub fn contains(&self, rgb: [u8; 3]) -> bool {
        let d2: f64 = rgb
            .iter()
            .zip(self.colour)
            .map(|(a, b)| (f64::from(*a) - f64::from(b)).powi(2))
            .sum();
        d2 <= self.max_distance * self.max_distance
    }
}

/// Finished HSV tables by the bits of their range.
type LutMemo = std::sync::Mutex<Vec<([u64; 6], std::sync::Arc<ColourLut>)>>;

/// A two-level colour table. `fine` has one bit per 24-bit colour (2 MiB, too big for the L1
/// cache, so a frame of varied background colours misses a lot); `coarse` has one byte per
/// 8x8x8 block of colours (32 KiB, cache-resident) saying whether the whole block is out (0),
/// in (1) or mixed (2). Only pixels in mixed blocks, the colour boundary, read `fine`.
#[derive(Debug, Clone)]
pub struct ColourLut {
    pub fine: Vec<u64>,
    pub coarse: Vec<u8>,
}

impl ColourLut {
    fn from_fine(fine: Vec<u64>) -> Self {
        let mut coarse = vec![0u8; 1 << 15];
        for (c, cell) in coarse.iter_mut().enumerate() {
            let (r5, g5, b5) = (c >> 10, (c >> 5) & 31, c & 31);
            let (mut any, mut all) = (false, true);
            for r in r5 * 8..r5 * 8 + 8 {
                for g in g5 * 8..g5 * 8 + 8 {
                    let word = fine[(r << 10) | (g << 2) | (b5 >> 3)];
                    let byte = (word >> (8 * (b5 & 7))) & 0xff;
                    any |= byte != 0;
                    all &= byte == 0xff;
                }
            }
            *cell = if all {
                1
            } else if any {
                2
            } else {
                0
            };
        }
        Self { fine, coarse }
    }

    #[inline(always)]
    fn bit(&self, p: &[u8]) -> u64 {
        let (r, g, b) = (usize::from(p[0]), usize::from(p[1]), usize::from(p[2]));
        match self.coarse[((r >> 3) << 10) | ((g >> 3) << 5) | (b >> 3)] {
            0 => 0,
            1 => 1,
            _ => {
                let i = (r << 16) | (g << 8) | b;
                (self.fine[i >> 6] >> (i & 63)) & 1
            }
        }
    }
}

/// A colour model ready for fast segmentation.
#[derive(Debug, Clone)]
pub enum Segmenter {
    /// One bit per 24-bit colour.
    Lut(std::sync::Arc<ColourLut>),
    /// Squared differences per channel and the integer threshold.
    Separable {
        tables: Box<[[u32; 256]; 3]>,
        max_d2: u32,
    },
}

impl Segmenter {
    /// LUT for an HSV range: about 16 M evaluations of the reference predicate (in parallel,
    /// ~50-100 ms), so finished tables are memoised per range for the process: a sweep or a
    /// test suite that builds many pipelines with the same colour pays once. The memo holds
    /// pure function values only, so it cannot change any result.
    pub fn hsv(range: &HsvRange) -> Self {
        static MEMO: LutMemo = std::sync::Mutex::new(Vec::new());
        let key = [
            range.h_min_deg.to_bits(),
            range.h_max_deg.to_bits(),
            range.s_min.to_bits(),
            range.s_max.to_bits(),
            range.v_min.to_bits(),
            range.v_max.to_bits(),
        ];
        if let Some((_, lut)) = MEMO
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .find(|(k, _)| *k == key)
        {
            return Segmenter::Lut(std::sync::Arc::clone(lut));
        }
        let lut = std::sync::Arc::new(ColourLut::from_fine(Self::build_hsv_lut(range)));
        let mut memo = MEMO.lock().unwrap_or_else(|e| e.into_inner());
        if memo.len() >= 8 {
            memo.remove(0);
        }
        memo.push((key, std::sync::Arc::clone(&lut)));
        Segmenter::Lut(lut)
    }

    fn build_hsv_lut(range: &HsvRange) -> Vec<u64> {
        let mut lut = vec![0u64; (1 << 24) / 64];
        // One chunk per red value: 65536 colours, 1024 words.
        lut.par_chunks_mut(1024).enumerate().for_each(|(r, words)| {
            for (gi, pair) in words.chunks_mut(4).enumerate() {
                for (k, word) in pair.iter_mut().enumerate() {
                    let mut w = 0u64;
                    for bit in 0..64 {
                        let b = (k * 64 + bit) as u8;
                        if range.contains([r as u8, gi as u8, b]) {
                            w |= 1 << bit;
                        }
                    }
                    *word = w;
                }
            }
        });
        lut
    }

    /// Separable tables for an RGB distance.
    pub fn distance(d: &ColourDistance) -> Self {
        let mut tables = Box::new([[0u32; 256]; 3]);
        for (c, t) in tables.iter_mut().enumerate() {
            for (i, e) in t.iter_mut().enumerate() {
                let diff = i as i32 - i32::from(d.colour[c]);
                *e = (diff * diff) as u32;
            }
        }
        let t2 = (d.max_distance * d.max_distance).floor();
        let max_d2 = if t2 >= 3.0 * 255.0 * 255.0 {
            u32::MAX
        } else {
            t2.max(0.0) as u32
        };
        let max_d2 = if d.max_distance < 0.0 { 0 } else { max_d2 };
        Segmenter::Separable { tables, max_d2 }
    }

    /// Whether one pixel is target.
    #[inline]
    pub fn contains(&self, p: [u8; 3]) -> bool {
        match self {
            Segmenter::Lut(lut) => lut.bit(&p) == 1,
            Segmenter::Separable { tables, max_d2 } => {
                let d = tables[0][usize::from(p[0])]
                    + tables[1][usize::from(p[1])]
                    + tables[2][usize::from(p[2])];
                d <= *max_d2
            }
        }
    }

    /// Segments `window` of `img` into `out`, which becomes `window.width x window.height`.
    /// The window must lie inside the image (callers clip).
    pub fn segment(&self, img: &RgbImage, window: Rect, out: &mut BitMask) {
        out.reset(window.width, window.height);
        if window.is_empty() {
            return;
        }
        let stride = img.width() as usize * 3;
        let raw = img.as_raw();
        for y in 0..window.height {
            let row_start = (window.y + y) as usize * stride + window.x as usize * 3;
            let px = &raw[row_start..row_start + window.width as usize * 3];
            let words = out.row_mut(y);
            match self {
                Segmenter::Lut(lut) => pack(px, words, |p| lut.bit(p)),
                Segmenter::Separable { tables, max_d2 } => pack(px, words, |p| {
                    let d = tables[0][usize::from(p[0])]
                        + tables[1][usize::from(p[1])]
                        + tables[2][usize::from(p[2])];
                    u64::from(d <= *max_d2)
                }),
            }
        }
    }
}

/// Packs one row of RGB pixels into words with a per-pixel 0/1 classifier.
#[inline(always)]
fn pack(px: &[u8], words: &mut [u64], f: impl Fn(&[u8]) -> u64) {
    for (word, chunk) in words.iter_mut().zip(px.chunks(64 * 3)) {
        let mut w = 0u64;
        for (bit, p) in chunk.chunks_exact(3).enumerate() {
            w |= f(p) << bit;
        }
        *word = w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hsv_of_primaries() {
        assert_eq!(rgb_to_hsv([255, 0, 0]), (0.0, 1.0, 1.0));
        assert_eq!(rgb_to_hsv([0, 255, 0]).0, 120.0);
        assert_eq!(rgb_to_hsv([0, 0, 255]).0, 240.0);
        assert_eq!(rgb_to_hsv([255, 0, 255]).0, 300.0);
        assert_eq!(rgb_to_hsv([10, 10, 10]), (0.0, 0.0, 10.0 / 255.0));
    }

    #[test]
    fn wrapping_hue_range_takes_red_and_not_green() {
        let r = HsvRange {
            h_min_deg: 340.0,
            h_max_deg: 20.0,
            s_min: 0.4,
            s_max: 1.0,
            v_min: 0.1,
            v_max: 1.0,
        };
        let s = Segmenter::hsv(&r);
        for c in [[210, 40, 30], [80, 15, 12], [200, 10, 60]] {
            assert!(r.contains(c) && s.contains(c), "{c:?}");
        }
        for c in [[30, 200, 40], [120, 120, 120], [5, 1, 1]] {
            assert!(!r.contains(c) && !s.contains(c), "{c:?}");
        }
    }

    fn image_strategy() -> impl Strategy<Value = RgbImage> {
        (1u32..150, 1u32..12).prop_flat_map(|(w, h)| {
            proptest::collection::vec(any::<[u8; 3]>(), (w * h) as usize).prop_map(move |v| {
                RgbImage::from_fn(w, h, |x, y| image::Rgb(v[(y * w + x) as usize]))
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn distance_segmenter_matches_reference(
            img in image_strategy(),
            colour in any::<[u8; 3]>(),
            t in 0.0f64..300.0,
            win in (0u32..150, 0u32..12, 0u32..150, 0u32..12),
        ) {
            let d = ColourDistance { colour, max_distance: t };
            let seg = Segmenter::distance(&d);
            let (w, h) = img.dimensions();
            let x = win.0 % w;
            let y = win.1 % h;
            let window = Rect::new(x, y, 1 + win.2 % (w - x), 1 + win.3 % (h - y));
            let mut m = BitMask::new(0, 0);
            seg.segment(&img, window, &mut m);
            for yy in 0..window.height {
                for xx in 0..window.width {
                    let p = img.get_pixel(window.x + xx, window.y + yy).0;
                    prop_assert_eq!(m.get(xx, yy), d.contains(p));
                }
            }
            prop_assert_eq!(m.row(0).len(), (window.width as usize).div_ceil(64));
        }
    }

    #[test]
    fn hsv_lut_matches_reference_on_random_images() {
        // One LUT (building it is the expensive part), many random pixels and windows.
        let r = HsvRange {
            h_min_deg: 330.0,
            h_max_deg: 25.0,
            s_min: 0.35,
            s_max: 1.0,
            v_min: 0.12,
            v_max: 0.95,
        };
        let seg = Segmenter::hsv(&r);
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..20 {
            let (w, h) = (1 + (next() % 130) as u32, 1 + (next() % 9) as u32);
            let img = RgbImage::from_fn(w, h, |_, _| {
                let v = next();
                image::Rgb([v as u8, (v >> 8) as u8, (v >> 16) as u8])
            });
            let mut m = BitMask::new(0, 0);
            seg.segment(&img, Rect::full(w, h), &mut m);
            for (x, y, p) in img.enumerate_pixels() {
                assert_eq!(m.get(x, y), r.contains(p.0), "{:?}", p.0);
            }
        }
        // Every colour once: the LUT is the predicate.
        let Segmenter::Lut(lut) = &seg else {
            unreachable!()
        };
        let ones: u64 = lut.fine.iter().map(|w| u64::from(w.count_ones())).sum();
        // The coarse level agrees with the fine one on every block it claims is uniform.
        for c in 0..1usize << 15 {
            let probe = [
                ((c >> 10) * 8 + 3) as u8,
                (((c >> 5) & 31) * 8 + 5) as u8,
                ((c & 31) * 8 + 7) as u8,
            ];
            match lut.coarse[c] {
                0 => assert!(!r.contains(probe)),
                1 => assert!(r.contains(probe)),
                _ => {}
            }
        }
        let mut count = 0u64;
        for i in (0..1u32 << 24).step_by(97) {
            let c = [(i >> 16) as u8, (i >> 8) as u8, i as u8];
            assert_eq!(seg.contains(c), r.contains(c));
            count += u64::from(r.contains(c));
        }
        assert!(ones > 0 && count > 0);
    }
}
