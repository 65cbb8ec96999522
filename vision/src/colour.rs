//! Colour models that classify an RGB pixel as target or not, and the fast row segmenter.
//!
//! Two models:
//! * [`HsvRange`]: hue/saturation/value box (hue may wrap through red). Shading of a matte ball
//!   changes mostly `V`, so an HSV box keeps the whole ball where an RGB distance would lose its
//!   dark side. The fast path is a 2^24-bit lookup table (2 MiB) filled from the reference
//!   predicate, block by block as colours appear, so the two can never disagree.
//! * [`ColourDistance`]: Euclidean RGB distance to a colour, `sum (c - c0)^2 <= t^2`; separable,
//!   so three 256-entry tables of squared differences make it exact in integers.
//!
//! Both write bit-packed rows ([`crate::mask::BitMask`]) for the window they are given.

use crate::mask::{BitMask, Rect};
use image::RgbImage;
use serde::{Deserialize, Serialize};
use std::sync::atomic::Ordering::{Acquire, Relaxed, Release};
use std::sync::atomic::{fence, AtomicU64, AtomicU8};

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

/// HSV tables by the bits of their range.
type LutMemo = std::sync::Mutex<Vec<([u64; 6], std::sync::Arc<ColourLut>)>>;

/// A two-level colour table for an HSV range, filled block by block from the reference
/// predicate the first time a pixel of the block is classified. `coarse` has one byte per
/// 8x8x8 block of colours (32 KiB, cache-resident) saying whether the whole block is out, in or
/// mixed, or not classified yet; `fine` has one bit per 24-bit colour (2 MiB, too big for the L1
/// cache, so a frame of varied background colours misses a lot), written for mixed blocks only:
/// only pixels there, on the colour boundary, read it.
///
/// A frame shows a few hundred blocks of the 32 768, so classifying them as they appear (512
/// evaluations each) costs a few milliseconds once instead of the ~70 ms of CPU that all 16 M
/// colours take; that time falls in the segment stage of the frames that first show a block.
/// Threads that classify the same block at once write the same bits.
#[derive(Debug)]
pub struct ColourLut {
    range: HsvRange,
    /// Rejects most pixels outside the range before the table is read, when the range bounds
    /// the saturation or the value.
    bounds: Option<SvBounds>,
    fine: Box<[AtomicU64]>,
    coarse: Box<[AtomicU8]>,
}

/// [`ColourLut::coarse`] states (zero, the allocator's, is "not classified").
const UNKNOWN: u8 = 0;
const OUT: u8 = 1;
const IN: u8 = 2;
const MIXED: u8 = 3;

impl ColourLut {
    fn new(range: HsvRange) -> Self {
        Self {
            range,
            bounds: SvBounds::of(&range),
            fine: bytemuck::zeroed_slice_box((1 << 24) / 64),
            coarse: bytemuck::zeroed_slice_box(1 << 15),
        }
    }

    #[inline(always)]
    fn bit(&self, p: &[u8]) -> u64 {
        let (r, g, b) = (usize::from(p[0]), usize::from(p[1]), usize::from(p[2]));
        let c = ((r >> 3) << 10) | ((g >> 3) << 5) | (b >> 3);
        let mut state = self.coarse[c].load(Relaxed);
        if state == UNKNOWN {
            state = self.classify(c);
        }
        match state {
            OUT => 0,
            IN => 1,
            _ => {
                // Orders the bits' load after the state's, which `classify` stored after them.
                fence(Acquire);
                let i = (r << 16) | (g << 8) | b;
                (self.fine[i >> 6].load(Relaxed) >> (i & 63)) & 1
            }
        }
    }

    /// Evaluates the predicate on the 512 colours of block `c` (red, green, blue: 5 bits each
    /// of its index), writes a mixed block's bits into `fine`, then its state; returns it.
    #[cold]
    #[inline(never)]
    fn classify(&self, c: usize) -> u8 {
        let (r5, g5, b5) = (c >> 10, (c >> 5) & 31, c & 31);
        // Per (red, green): the byte of the 8 blues, bit k for blue b5 * 8 + k.
        let mut bytes = [0u8; 64];
        for (k, byte) in bytes.iter_mut().enumerate() {
            let (r, g) = ((r5 * 8 + k / 8) as u8, (g5 * 8 + k % 8) as u8);
            for bit in 0..8 {
                if self.range.contains([r, g, (b5 * 8 + bit) as u8]) {
                    *byte |= 1 << bit;
                }
            }
        }
        let state = if bytes.iter().all(|&b| b == 0xff) {
            IN
        } else if bytes.iter().any(|&b| b != 0) {
            MIXED
        } else {
            OUT
        };
        if state == MIXED {
            for (k, &byte) in bytes.iter().enumerate() {
                let (r, g) = (r5 * 8 + k / 8, g5 * 8 + k % 8);
                // Colour (r, g, b5 * 8 + bit) is bit (b5 % 8) * 8 + bit of word (r, g, b5 / 8).
                let word = (r << 10) | (g << 2) | (b5 >> 3);
                self.fine[word].fetch_or(u64::from(byte) << (8 * (b5 & 7)), Relaxed);
            }
        }
        self.coarse[c].store(state, Release);
        state
    }
}

/// A necessary condition of an HSV range's saturation and value bounds, in 16-bit integers so
/// that a whole word of 64 pixels is tested in vector lanes: a pixel it rejects is outside the
/// range; one it keeps goes to the table. In a tracked window most pixels are background of low
/// saturation, so most never read the table.
///
/// With `M` and `m` a pixel's largest and smallest channel and `d = M - m`, the range needs
/// `v = M / 255` within its value bounds, exactly the integers `v_lo..=v_hi` (found with the
/// predicate's own arithmetic), and `s = d / M` within its saturation bounds, tested as
/// `256 d + 128 >= s_lo M` and `256 d <= s_hi M + 128` with `s_lo = floor(256 s_min)` and
/// `s_hi = ceil(256 s_max)`: half a count of slack, so no rounding of the predicate's `f64`
/// division can make it keep a pixel these reject.
#[derive(Debug, Clone, Copy)]
struct SvBounds {
    v_lo: u16,
    v_hi: u16,
    s_lo: u16,
    s_hi: u16,
}

impl SvBounds {
    /// The bounds of `range`, or `None` when they reject nothing (no saturation or value bound).
    fn of(range: &HsvRange) -> Option<Self> {
        let value = |m: u16| f64::from(m) / 255.0;
        let v_lo = (0..=255).find(|&m| value(m) >= range.v_min).unwrap_or(256);
        let v_hi = (0..=255)
            .rev()
            .find(|&m| value(m) <= range.v_max)
            .unwrap_or(0);
        let s_lo = (range.s_min * 256.0).floor().clamp(0.0, 256.0) as u16;
        let s_hi = (range.s_max * 256.0).ceil().clamp(0.0, 256.0) as u16;
        (v_lo > 0 || v_hi < 255 || s_lo > 0 || s_hi < 256).then_some(Self {
            v_lo,
            v_hi,
            s_lo,
            s_hi,
        })
    }

    /// Whether the pixel may be in the range.
    #[inline(always)]
    fn keeps(&self, p: &[u8]) -> bool {
        let (r, g, b) = (u16::from(p[0]), u16::from(p[1]), u16::from(p[2]));
        let (max, min) = (r.max(g).max(b), r.min(g).min(b));
        let d = 256 * (max - min);
        (self.v_lo <= max && max <= self.v_hi)
            & (d + 128 >= self.s_lo * max)
            & (d <= self.s_hi * max + 128)
    }

    /// [`Self::keeps_word`] compiled for AVX2 when the CPU has it (the same bits).
    #[inline(always)]
    fn keeps_word_best(&self, chunk: &[u8]) -> u64 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { self.keeps_word_avx2(chunk) };
        }
        self.keeps_word(chunk)
    }

    /// [`Self::keeps_word`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn keeps_word_avx2(&self, chunk: &[u8]) -> u64 {
        self.keeps_word(chunk)
    }

    /// Bit `i` set where pixel `i` of `chunk` (at most 64 RGB pixels) may be in the range.
    #[inline(always)]
    fn keeps_word(&self, chunk: &[u8]) -> u64 {
        let mut keep = [false; 64];
        for (k, p) in keep.iter_mut().zip(chunk.chunks_exact(3)) {
            *k = self.keeps(p);
        }
        keep.iter()
            .enumerate()
            .fold(0, |word, (i, &k)| word | u64::from(k) << i)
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
    /// LUT for an HSV range, filled on first use ([`ColourLut`]). Tables are memoised per range
    /// for the process, so that a sweep or a test suite that builds many pipelines with the same
    /// colour classifies each block once. The memo holds pure function values only, so it
    /// cannot change any result.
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
        let lut = std::sync::Arc::new(ColourLut::new(*range));
        let mut memo = MEMO.lock().unwrap_or_else(|e| e.into_inner());
        if memo.len() >= 8 {
            memo.remove(0);
        }
        memo.push((key, std::sync::Arc::clone(&lut)));
        Segmenter::Lut(lut)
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
                Segmenter::Lut(lut) => match &lut.bounds {
                    Some(bounds) => pack_kept(px, words, bounds, |p| lut.bit(p)),
                    None => pack(px, words, |p| lut.bit(p)),
                },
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

/// [`pack`] with a cheap necessary condition first: only the pixels `bounds` keeps are
/// classified (the others are 0).
#[inline(always)]
fn pack_kept(px: &[u8], words: &mut [u64], bounds: &SvBounds, f: impl Fn(&[u8]) -> u64) {
    for (word, chunk) in words.iter_mut().zip(px.chunks(64 * 3)) {
        let mut keep = bounds.keeps_word_best(chunk);
        let mut w = 0u64;
        while keep != 0 {
            let bit = keep.trailing_zeros() as usize;
            w |= f(&chunk[3 * bit..3 * bit + 3]) << bit;
            keep &= keep - 1;
        }
        *word = w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rayon::prelude::*;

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

    /// Ranges whose saturation and value bounds sit on and between the 8-bit steps.
    fn bounded_ranges() -> [HsvRange; 4] {
        let r = |s_min, s_max, v_min, v_max| HsvRange {
            h_min_deg: 0.0,
            h_max_deg: 360.0,
            s_min,
            s_max,
            v_min,
            v_max,
        };
        [
            r(0.45, 1.0, 0.12, 1.0),
            r(0.5, 0.75, 0.0, 1.0),
            r(0.0, 0.3, 0.2, 0.8),
            r(1.0 / 3.0, 2.0 / 3.0, 51.0 / 255.0, 204.0 / 255.0),
        ]
    }

    #[test]
    fn saturation_and_value_bounds_never_reject_a_colour_in_range() {
        for range in bounded_ranges() {
            let bounds = SvBounds::of(&range).expect("bounded");
            let (mut kept, mut inside) = (0u32, 0u32);
            for c in 0..1u32 << 24 {
                let p = [(c >> 16) as u8, (c >> 8) as u8, c as u8];
                let keeps = bounds.keeps(&p);
                assert!(keeps || !range.contains(p), "{range:?} rejects {p:?}");
                kept += u32::from(keeps);
                inside += u32::from(range.contains(p));
            }
            // Nearly exact: at most a few per cent kept that the range then rejects.
            assert!(
                kept < inside + inside / 25,
                "{range:?}: {kept} kept, {inside} inside"
            );
        }
        let all = HsvRange {
            s_min: 0.0,
            v_min: 0.0,
            ..bounded_ranges()[0]
        };
        assert!(SvBounds::of(&all).is_none(), "no bound, no test");
    }

    #[test]
    fn word_of_bounds_is_each_pixel_s_on_every_path() {
        let bounds = SvBounds::of(&bounded_ranges()[0]).expect("bounded");
        let mut state = 0x0bad_cafe_f00d_u64;
        for len in (0..=64).chain([64, 64, 64]) {
            let chunk: Vec<u8> = (0..3 * len)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    state as u8
                })
                .collect();
            let want = (0..len).fold(0u64, |w, i| {
                w | u64::from(bounds.keeps(&chunk[3 * i..3 * i + 3])) << i
            });
            assert_eq!(bounds.keeps_word(&chunk), want, "{len} pixels");
            assert_eq!(bounds.keeps_word_best(&chunk), want, "{len} pixels");
        }
    }

    #[test]
    fn hsv_lut_matches_reference_on_random_images() {
        // One LUT, many random pixels and windows (classifying their blocks as they appear).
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
        // Every colour once, from two threads at a time (blocks classified concurrently): the
        // table is the predicate, and every block is classified afterwards.
        let r = HsvRange { v_max: 0.9, ..r };
        let fresh = Segmenter::hsv(&r);
        let count: u64 = (0..=255u8)
            .into_par_iter()
            .map(|red| {
                let mut count = 0;
                for i in 0..1u32 << 16 {
                    let c = [red, (i >> 8) as u8, i as u8];
                    assert_eq!(fresh.contains(c), r.contains(c), "{c:?}");
                    count += u64::from(r.contains(c));
                }
                count
            })
            .sum();
        let Segmenter::Lut(lut) = &fresh else {
            unreachable!()
        };
        let states = |s: u8| lut.coarse.iter().filter(|c| c.load(Relaxed) == s).count();
        assert_eq!(states(UNKNOWN), 0);
        assert!(states(IN) > 0 && states(OUT) > 0 && states(MIXED) > 0);
        assert!(count > 0);
    }
}
