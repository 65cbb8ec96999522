//! Precomputed RGB textures and the value noise used to paint them.
//!
//! Textures are computed once when the renderer is built (lighting baked in), so a background
//! pixel costs one look-up per frame.

use super::noise::mix64;
use rayon::prelude::*;

/// An RGB texture, texels packed as `r | g << 8 | b << 16`, at least 2 x 2 texels.
#[derive(Debug, Clone)]
pub(crate) struct Texture {
    w: usize,
    h: usize,
    /// Row-major texels, padded to a power-of-two length so that a masked index needs no bounds
    /// check in the sampling loop.
    data: Vec<u32>,
}

/// Texture coordinates along a span of pixels: `x(u) = x0 + (xa + xu u) / (b + m u)`, same for
/// `y`, in texels (texel `(i, j)` centred at `(i + 0.5, j + 0.5)`), at pixel centres `u`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Projective {
    pub(crate) b: f32,
    pub(crate) m: f32,
    pub(crate) x0: f32,
    pub(crate) xa: f32,
    pub(crate) xu: f32,
    pub(crate) y0: f32,
    pub(crate) ya: f32,
    pub(crate) yu: f32,
}

/// Packs an 8-bit RGB triple.
#[inline]
pub(crate) fn pack(c: [u8; 3]) -> u32 {
    c[0] as u32 | (c[1] as u32) << 8 | (c[2] as u32) << 16
}

/// Unpacks a texel into `f32` channels.
#[inline]
pub(crate) fn unpack(t: u32) -> [f32; 3] {
    [
        (t & 0xff) as f32,
        ((t >> 8) & 0xff) as f32,
        ((t >> 16) & 0xff) as f32,
    ]
}

impl Texture {
    /// Texture of `w x h` texels whose texel `(i, j)` is `f(i, j)` (values 0..=255, clamped);
    /// sizes below 2 are raised to 2 (edge texels repeated).
    pub(crate) fn from_fn(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3] + Sync) -> Self {
        let (w0, h0) = (w.max(1), h.max(1));
        let (w, h) = (w0.max(2), h0.max(2));
        let mut data = vec![0u32; (w * h).next_power_of_two()];
        data[..w * h]
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(j, row)| {
                for (i, t) in row.iter_mut().enumerate() {
                    let c = f(i.min(w0 - 1), j.min(h0 - 1));
                    *t = pack([to_u8(c[0]), to_u8(c[1]), to_u8(c[2])]);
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

    /// Bilinear look-up at texel coordinates `(x, y)`, clamped to the border; the reference for
    /// [`Self::sample_span`].
    #[cfg(test)]
    pub(crate) fn bilinear(&self, x: f32, y: f32) -> [f32; 3] {
        let mut out = [0u32];
        let p = Projective {
            b: 1.0,
            m: 0.0,
            x0: x,
            xa: 0.0,
            xu: 0.0,
            y0: y,
            ya: 0.0,
            yu: 0.0,
        };
        self.sample_span(&p, 0, &mut out);
        unpack(out[0])
    }

    /// Writes the bilinearly filtered texels along a span into `out`, whose element `k` is the
    /// pixel centred at `u = i0 + k + 0.5`. Weights are 8-bit fixed point. On CPUs with AVX2
    /// eight pixels go at once with gathers; the integer and `f32` operations are the same, in
    /// the same order, so both paths give the same bits.
    pub(crate) fn sample_span(&self, p: &Projective, i0: usize, out: &mut [u32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut done = 0;
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512bw")
            {
                // SAFETY: the CPU supports AVX-512F and BW, checked just above.
                done = unsafe { self.sample_span_avx512(p, i0, out) };
            }
            // SAFETY: the CPU supports AVX2, checked above.
            done += unsafe { self.sample_span_avx2(p, i0 + done, &mut out[done..]) };
            self.sample_span_scalar(p, i0 + done, &mut out[done..]);
            return;
        }
        self.sample_span_scalar(p, i0, out);
    }

    fn sample_span_scalar(&self, p: &Projective, i0: usize, out: &mut [u32]) {
        let data = &self.data[..];
        let mask = data.len() - 1;
        let w = self.w;
        let (xmax, ymax) = self.max_coords();
        for (k, o) in out.iter_mut().enumerate() {
            let u = (i0 + k) as f32 + 0.5;
            let inv = 1.0 / (p.b + p.m * u);
            // `max` first: a NaN coordinate becomes 0 instead of propagating.
            let x = (p.x0 + (p.xa + p.xu * u) * inv - 0.5).max(0.0).min(xmax);
            let y = (p.y0 + (p.ya + p.yu * u) * inv - 0.5).max(0.0).min(ymax);
            let (xf, yf) = (x.floor(), y.floor());
            let fx = small_int((x - xf) * 256.0);
            let fy = small_int((y - yf) * 256.0);
            let i00 = small_int(yf) as usize * w + small_int(xf) as usize;
            let top = lerp(data[i00 & mask], data[(i00 + 1) & mask], fx);
            let bot = lerp(data[(i00 + w) & mask], data[(i00 + w + 1) & mask], fx);
            *o = lerp(top, bot, fy);
        }
    }

    /// Largest texel coordinates sampled, so that the texel to the right and below exist.
    fn max_coords(&self) -> (f32, f32) {
        ((self.w - 1) as f32 - 1e-3, (self.h - 1) as f32 - 1e-3)
    }

    /// The AVX-512 twin of [`Self::sample_span_scalar`], sixteen pixels at once (the AVX2
    /// kernel on twice the lanes: same operations, same bits); the last, partial group is
    /// computed whole into a scratch and copied (a pixel depends only on its own `u`). Returns
    /// how many pixels it wrote: all of them.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn sample_span_avx512(&self, p: &Projective, i0: usize, out: &mut [u32]) -> usize {
        use std::arch::x86_64::*;
        let (xmax, ymax) = self.max_coords();
        let data = self.data.as_ptr() as *const i32;
        let mask = _mm512_set1_epi32((self.data.len() - 1) as i32);
        let w = _mm512_set1_epi32(self.w as i32);
        let one_i = _mm512_set1_epi32(1);
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let (half, zero) = (_mm512_set1_ps(0.5), _mm512_setzero_ps());
        let (one, s256) = (_mm512_set1_ps(1.0), _mm512_set1_ps(256.0));
        let (b, m) = (_mm512_set1_ps(p.b), _mm512_set1_ps(p.m));
        let (x0, xa, xu) = (
            _mm512_set1_ps(p.x0),
            _mm512_set1_ps(p.xa),
            _mm512_set1_ps(p.xu),
        );
        let (y0, ya, yu) = (
            _mm512_set1_ps(p.y0),
            _mm512_set1_ps(p.ya),
            _mm512_set1_ps(p.yu),
        );
        let (xmax, ymax) = (_mm512_set1_ps(xmax), _mm512_set1_ps(ymax));
        let coord = |c0, ca, cu, u, inv, cmax| {
            // c0 + (ca + cu u) inv - 0.5, then max(0) (NaN -> 0) and min(cmax), as in scalar.
            let c = _mm512_sub_ps(
                _mm512_add_ps(
                    c0,
                    _mm512_mul_ps(_mm512_add_ps(ca, _mm512_mul_ps(cu, u)), inv),
                ),
                half,
            );
            _mm512_min_ps(_mm512_max_ps(c, zero), cmax)
        };
        let lerp16 = |a: __m512i, b: __m512i, f: __m512i| {
            let g = _mm512_sub_epi32(_mm512_set1_epi32(256), f);
            let (g2, f2) = (
                _mm512_or_si512(g, _mm512_slli_epi32::<16>(g)),
                _mm512_or_si512(f, _mm512_slli_epi32::<16>(f)),
            );
            let rb_mask = _mm512_set1_epi32(0x00ff_00ff);
            let low = _mm512_set1_epi32(0x0000_00ff);
            let rb = _mm512_add_epi32(
                _mm512_add_epi32(
                    _mm512_mullo_epi16(_mm512_and_si512(a, rb_mask), g2),
                    _mm512_mullo_epi16(_mm512_and_si512(b, rb_mask), f2),
                ),
                _mm512_set1_epi32(0x0080_0080),
            );
            let ga = _mm512_and_si512(_mm512_srli_epi32::<8>(a), low);
            let gb = _mm512_and_si512(_mm512_srli_epi32::<8>(b), low);
            let gg = _mm512_add_epi32(
                _mm512_add_epi32(_mm512_mullo_epi16(ga, g), _mm512_mullo_epi16(gb, f)),
                _mm512_set1_epi32(0x0000_0080),
            );
            _mm512_or_si512(
                _mm512_and_si512(_mm512_srli_epi32::<8>(rb), rb_mask),
                _mm512_and_si512(gg, _mm512_set1_epi32(0x0000_ff00)),
            )
        };
        let group = |k: usize| {
            let idx = _mm512_add_epi32(_mm512_set1_epi32((i0 + k) as i32), lane);
            let u = _mm512_add_ps(_mm512_cvtepi32_ps(idx), half);
            let inv = _mm512_div_ps(one, _mm512_add_ps(b, _mm512_mul_ps(m, u)));
            let x = coord(x0, xa, xu, u, inv, xmax);
            let y = coord(y0, ya, yu, u, inv, ymax);
            // Round toward -inf, no exception: `floor`.
            let xf = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(x);
            let yf = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(y);
            // Default rounding (nearest even), as `small_int`.
            let fx = _mm512_cvtps_epi32(_mm512_mul_ps(_mm512_sub_ps(x, xf), s256));
            let fy = _mm512_cvtps_epi32(_mm512_mul_ps(_mm512_sub_ps(y, yf), s256));
            let i00 = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_cvttps_epi32(yf), w),
                _mm512_cvttps_epi32(xf),
            );
            let i10 = _mm512_add_epi32(i00, one_i);
            let i01 = _mm512_add_epi32(i00, w);
            let i11 = _mm512_add_epi32(i01, one_i);
            // SAFETY: every index is masked to below `data.len()` (a power of two).
            let gather =
                |i| unsafe { _mm512_i32gather_epi32::<4>(_mm512_and_si512(i, mask), data) };
            let top = lerp16(gather(i00), gather(i10), fx);
            let bot = lerp16(gather(i01), gather(i11), fx);
            lerp16(top, bot, fy)
        };
        let n = out.len();
        let mut k = 0;
        while k + 16 <= n {
            // SAFETY: `k + 16 <= out.len()`.
            unsafe { _mm512_storeu_si512(out.as_mut_ptr().add(k) as *mut _, group(k)) };
            k += 16;
        }
        if k < n {
            let mut tail = [0u32; 16];
            // SAFETY: `tail` holds 16 texels.
            unsafe { _mm512_storeu_si512(tail.as_mut_ptr() as *mut _, group(k)) };
            out[k..].copy_from_slice(&tail[..n - k]);
        }
        n
    }

    /// The AVX2 twin of [`Self::sample_span_scalar`] for the first `8 * (out.len() / 8)` pixels;
    /// returns how many it wrote.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sample_span_avx2(&self, p: &Projective, i0: usize, out: &mut [u32]) -> usize {
        use std::arch::x86_64::*;
        let full = out.len() / 8 * 8;
        let (xmax, ymax) = self.max_coords();
        let data = self.data.as_ptr() as *const i32;
        let mask = _mm256_set1_epi32((self.data.len() - 1) as i32);
        let w = _mm256_set1_epi32(self.w as i32);
        let one_i = _mm256_set1_epi32(1);
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (half, zero) = (_mm256_set1_ps(0.5), _mm256_setzero_ps());
        let (one, s256) = (_mm256_set1_ps(1.0), _mm256_set1_ps(256.0));
        let (b, m) = (_mm256_set1_ps(p.b), _mm256_set1_ps(p.m));
        let (x0, xa, xu) = (
            _mm256_set1_ps(p.x0),
            _mm256_set1_ps(p.xa),
            _mm256_set1_ps(p.xu),
        );
        let (y0, ya, yu) = (
            _mm256_set1_ps(p.y0),
            _mm256_set1_ps(p.ya),
            _mm256_set1_ps(p.yu),
        );
        let (xmax, ymax) = (_mm256_set1_ps(xmax), _mm256_set1_ps(ymax));
        let coord = |c0, ca, cu, u, inv, cmax| {
            // c0 + (ca + cu u) inv - 0.5, then max(0) (NaN -> 0) and min(cmax), as in scalar.
            let c = _mm256_sub_ps(
                _mm256_add_ps(
                    c0,
                    _mm256_mul_ps(_mm256_add_ps(ca, _mm256_mul_ps(cu, u)), inv),
                ),
                half,
            );
            _mm256_min_ps(_mm256_max_ps(c, zero), cmax)
        };
        // 16-bit multiplies (one micro-op, unlike 32-bit ones): red and blue sit in separate
        // 16-bit halves, green is moved to the low half; no product exceeds 16 bits, so this is
        // the scalar `lerp` exactly.
        let lerp8 = |a: __m256i, b: __m256i, f: __m256i| {
            let g = _mm256_sub_epi32(_mm256_set1_epi32(256), f);
            let (g2, f2) = (
                _mm256_or_si256(g, _mm256_slli_epi32::<16>(g)),
                _mm256_or_si256(f, _mm256_slli_epi32::<16>(f)),
            );
            let rb_mask = _mm256_set1_epi32(0x00ff_00ff);
            let low = _mm256_set1_epi32(0x0000_00ff);
            let rb = _mm256_add_epi32(
                _mm256_add_epi32(
                    _mm256_mullo_epi16(_mm256_and_si256(a, rb_mask), g2),
                    _mm256_mullo_epi16(_mm256_and_si256(b, rb_mask), f2),
                ),
                _mm256_set1_epi32(0x0080_0080),
            );
            let ga = _mm256_and_si256(_mm256_srli_epi32::<8>(a), low);
            let gb = _mm256_and_si256(_mm256_srli_epi32::<8>(b), low);
            let gg = _mm256_add_epi32(
                _mm256_add_epi32(_mm256_mullo_epi16(ga, g), _mm256_mullo_epi16(gb, f)),
                _mm256_set1_epi32(0x0000_0080),
            );
            _mm256_or_si256(
                _mm256_and_si256(_mm256_srli_epi32::<8>(rb), rb_mask),
                _mm256_and_si256(gg, _mm256_set1_epi32(0x0000_ff00)),
            )
        };
        for k in (0..full).step_by(8) {
            let idx = _mm256_add_epi32(_mm256_set1_epi32((i0 + k) as i32), lane);
            let u = _mm256_add_ps(_mm256_cvtepi32_ps(idx), half);
            let inv = _mm256_div_ps(one, _mm256_add_ps(b, _mm256_mul_ps(m, u)));
            let x = coord(x0, xa, xu, u, inv, xmax);
            let y = coord(y0, ya, yu, u, inv, ymax);
            let (xf, yf) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
            // Default rounding (nearest even), as `small_int`.
            let fx = _mm256_cvtps_epi32(_mm256_mul_ps(_mm256_sub_ps(x, xf), s256));
            let fy = _mm256_cvtps_epi32(_mm256_mul_ps(_mm256_sub_ps(y, yf), s256));
            let i00 = _mm256_add_epi32(
                _mm256_mullo_epi32(_mm256_cvttps_epi32(yf), w),
                _mm256_cvttps_epi32(xf),
            );
            let i10 = _mm256_add_epi32(i00, one_i);
            let i01 = _mm256_add_epi32(i00, w);
            let i11 = _mm256_add_epi32(i01, one_i);
            // SAFETY: every index is masked to below `data.len()` (a power of two).
            let gather =
                |i| unsafe { _mm256_i32gather_epi32::<4>(data, _mm256_and_si256(i, mask)) };
            let top = lerp8(gather(i00), gather(i10), fx);
            let bot = lerp8(gather(i01), gather(i11), fx);
            let px = lerp8(top, bot, fy);
            // SAFETY: `k + 8 <= full <= out.len()`.
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().add(k) as *mut __m256i, px) };
        }
        full
    }
}

/// `(1 - f/256) a + (f/256) b` per 8-bit channel of packed texels, rounded; `f` in `0..=256`.
/// Red and blue share one multiply (16-bit fields), green has its own.
#[inline(always)]
fn lerp(a: u32, b: u32, f: u32) -> u32 {
    let g = 256 - f;
    let rb = ((a & 0x00ff_00ff) * g + (b & 0x00ff_00ff) * f + 0x0080_0080) >> 8;
    let gg = ((a & 0x0000_ff00) * g + (b & 0x0000_ff00) * f + 0x0000_8000) >> 8;
    (rb & 0x00ff_00ff) | (gg & 0x0000_ff00)
}

/// `v` rounded to the nearest integer, for `0 <= v < 2^22`: adding 2^23 puts the integer in
/// the low mantissa bits.
#[inline(always)]
fn small_int(v: f32) -> u32 {
    (v + 8_388_608.0).to_bits() - 0x4b00_0000
}

fn to_u8(x: f32) -> u8 {
    (x + 0.5) as u8
}

/// `x.floor()` without the libm call that baseline x86-64 makes of it (texture painting calls
/// it tens of millions of times); exact for `|x| < 2^53`.
#[inline]
pub(crate) fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x.rem_euclid(p)` for `p > 0`, via [`floor`].
#[inline]
pub(crate) fn wrap(x: f64, p: f64) -> f64 {
    x - floor(x / p) * p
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
    let (xi, yi) = (floor(x), floor(y));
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
        assert_eq!((t.width(), t.height()), (2, 2), "raised to 2 x 2");
        assert_eq!(t.bilinear(-5.0, 9.0), [0.0, 0.0, 255.0]);
        assert_eq!(t.bilinear(1.5, 0.5), [100.0, 0.0, 255.0]);
        assert_eq!(t.bilinear(1.0, 0.5)[0], 50.0);
        assert_eq!(t.bilinear(1.25, 1.0)[0], 75.0);
        assert_eq!(t.bilinear(100.0, -3.0)[0], 100.0);
        assert_eq!(t.bilinear(f32::NAN, 0.5)[0], 0.0);
        assert_eq!(unpack(pack([1, 2, 3])), [1.0, 2.0, 3.0]);
    }

    /// The vector path must give the scalar path's bits (frames identical on every CPU).
    #[test]
    fn vector_and_scalar_spans_agree_bit_for_bit() {
        let t = Texture::from_fn(37, 23, |i, j| {
            let h = hash01(9, i as i64, j as i64) as f32;
            [255.0 * h, 255.0 * (1.0 - h), (i * 7 % 256) as f32]
        });
        for case in 0..200u64 {
            let r = |k| hash01(case, k, 0) as f32;
            let p = Projective {
                b: 0.2 + r(0),
                m: (r(1) - 0.5) * 0.01,
                x0: 40.0 * r(2) - 5.0,
                xa: r(3) * 20.0 - 10.0,
                xu: (r(4) - 0.5) * 0.3,
                y0: 30.0 * r(5) - 5.0,
                ya: r(6) * 10.0 - 5.0,
                yu: (r(7) - 0.5) * 0.2,
            };
            let i0 = (r(8) * 100.0) as usize;
            let n = 1 + (r(9) * 60.0) as usize;
            let mut fast = vec![0u32; n];
            let mut slow = vec![0u32; n];
            t.sample_span(&p, i0, &mut fast);
            t.sample_span_scalar(&p, i0, &mut slow);
            assert_eq!(fast, slow, "case {case}");
            // Each vector kernel alone (the dispatcher mixes them by span length).
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut v = slow.clone();
                // SAFETY: AVX2 checked just above.
                let done = unsafe { t.sample_span_avx2(&p, i0, &mut v) };
                assert_eq!(v, slow, "case {case}, AVX2 ({done} pixels)");
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                {
                    v.fill(0);
                    // SAFETY: AVX-512F and BW checked just above.
                    let done = unsafe { t.sample_span_avx512(&p, i0, &mut v) };
                    assert_eq!((done, &v), (n, &slow), "case {case}, AVX-512");
                }
            }
        }
    }

    #[test]
    fn fast_floor_and_wrap_match_std() {
        for k in -2000..2000 {
            let x = k as f64 * 0.37 + 0.001 * (k % 7) as f64;
            assert_eq!(floor(x), x.floor(), "{x}");
            // Equal modulo the period (at a multiple of it, 0 and 0.45 are both right).
            let d = (wrap(x, 0.45) - x.rem_euclid(0.45)).abs();
            assert!(d.min((0.45 - d).abs()) < 1e-12, "{x}");
        }
        assert_eq!(floor(-3.0), -3.0);
        assert_eq!(floor(2.0), 2.0);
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
