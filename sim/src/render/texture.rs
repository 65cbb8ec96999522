//! Precomputed RGB textures and the value noise used to paint them.
//!
//! Textures are computed once when the renderer is built (lighting baked in), so a background
//! pixel costs one look-up per frame.

use super::noise::mix64;
use rayon::prelude::*;

/// An RGB texture, texel values in 8-bit units stored as `f32`-ready bytes.
#[derive(Debug, Clone)]
pub(crate) struct Texture {
    w: usize,
    h: usize,
    /// Row-major, `[r, g, b, _]` per texel.
    data: Vec<[u8; 4]>,
}

impl Texture {
    /// Texture of `w x h` texels whose texel `(i, j)` is `f(i, j)` (values 0..=255, clamped).
    pub(crate) fn from_fn(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3] + Sync) -> Self {
        let w = w.max(1);
        let h = h.max(1);
        let mut data = vec![[0u8; 4]; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            for (i, t) in row.iter_mut().enumerate() {
                let c = f(i, j);
                *t = [to_u8(c[0]), to_u8(c[1]), to_u8(c[2]), 0];
            }
        });
        Self { w, h, data }
    }

    /// Texture from an 8-bit RGB image.
    pub(crate) fn from_image(img: &image::RgbImage) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        Self::from_fn(w, h, |i, j| {
            let p = img.get_pixel(i as u32, j as u32).0;
            [p[0] as f32, p[1] as f32, p[2] as f32]
        })
    }

    pub(crate) fn width(&self) -> usize {
        self.w
    }

    pub(crate) fn height(&self) -> usize {
        self.h
    }

    /// Bilinear look-up at texel coordinates `(x, y)` (texel `(i, j)` centred at
    /// `(i + 0.5, j + 0.5)`), clamped to the border.
    #[inline]
    pub(crate) fn bilinear(&self, x: f32, y: f32) -> [f32; 3] {
        let xm = self.w as f32 - 1.0;
        let ym = self.h as f32 - 1.0;
        let x = (x - 0.5).clamp(0.0, xm);
        let y = (y - 0.5).clamp(0.0, ym);
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let x1 = (x0 + 1).min(self.w - 1);
        let y1 = (y0 + 1).min(self.h - 1);
        let r0 = y0 * self.w;
        let r1 = y1 * self.w;
        let (a, b, c, d) = (
            self.data[r0 + x0],
            self.data[r0 + x1],
            self.data[r1 + x0],
            self.data[r1 + x1],
        );
        let mut out = [0f32; 3];
        for k in 0..3 {
            let top = a[k] as f32 + fx * (b[k] as f32 - a[k] as f32);
            let bot = c[k] as f32 + fx * (d[k] as f32 - c[k] as f32);
            out[k] = top + fy * (bot - top);
        }
        out
    }
}

fn to_u8(x: f32) -> u8 {
    (x + 0.5) as u8
}

/// Uniform value in `[0, 1)` from integer lattice coordinates and a seed.
#[inline]
pub(crate) fn hash01(seed: u64, i: i64, j: i64) -> f64 {
    let h = mix64(
        seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ (i as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
            ^ (j as u64).wrapping_mul(0x1656_67b1_9e37_79f9),
    );
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in `[0, 1)` with unit lattice spacing.
pub(crate) fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (x - xi, y - yi);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (xi as i64, yi as i64);
    let a = hash01(seed, i, j);
    let b = hash01(seed, i + 1, j);
    let c = hash01(seed, i, j + 1);
    let d = hash01(seed, i + 1, j + 1);
    let top = a + sx * (b - a);
    let bot = c + sx * (d - c);
    top + sy * (bot - top)
}

/// Fractal sum of `octaves` value-noise layers, `[0, 1)`, features of size ~`scale`.
pub(crate) fn fbm(seed: u64, x: f64, y: f64, scale: f64, octaves: u32) -> f64 {
    let (mut sum, mut amp, mut norm, mut freq) = (0.0, 1.0, 0.0, 1.0 / scale);
    for o in 0..octaves {
        sum += amp * value_noise(seed.wrapping_add(o as u64 * 7919), x * freq, y * freq);
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookups_clamp_and_interpolate() {
        let t = Texture::from_fn(2, 1, |i, _| [i as f32 * 100.0, 0.0, 300.0]);
        assert_eq!(t.bilinear(-5.0, 9.0), [0.0, 0.0, 255.0]);
        assert_eq!(t.bilinear(1.5, 0.5), [100.0, 0.0, 255.0]);
        assert_eq!(t.bilinear(1.0, 0.5)[0], 50.0);
        assert_eq!(t.bilinear(100.0, -3.0)[0], 100.0);
        assert_eq!((t.width(), t.height()), (2, 1));
    }

    #[test]
    fn noise_is_deterministic_bounded_and_continuous() {
        for k in 0..200 {
            let x = k as f64 * 0.173;
            let v = fbm(3, x, 1.0 - x, 0.5, 4);
            assert!((0.0..1.0).contains(&v));
            assert_eq!(v, fbm(3, x, 1.0 - x, 0.5, 4));
            let near = value_noise(3, x + 1e-6, 2.0);
            assert!((near - value_noise(3, x, 2.0)).abs() < 1e-4);
        }
        assert_ne!(hash01(1, 2, 3), hash01(2, 2, 3));
    }
}
