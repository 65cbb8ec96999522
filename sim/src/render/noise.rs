//! Counter-based sensor noise: the noise of a pixel depends only on (seed, frame, eye, pixel), so
//! a frame is the same whatever the thread count or the order in which rows are rendered.

use super::simd::{Rng, SimdLevel, Twin};

/// 64-bit finaliser of MurmurHash3: a cheap bijective mix with good avalanche.
#[inline]
pub(crate) fn mix64(mut x: u64) -> u64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^= x >> 33;
    x
}

/// Length of the noise table (a power of two).
const TABLE_LEN: usize = 1 << 16;
/// Consecutive channel values that share one hashed window of the table.
pub(crate) const BLOCK: usize = 64;

/// Gaussian sensor noise, cheap enough to add to every channel of every pixel.
///
/// A table holds the `(k + 0.5) / N` quantiles of `N(0, sigma^2)`, rounded to integers, in an
/// order shuffled by the seed. Each block of [`BLOCK`] consecutive channel values of an image
/// row reads a window of the table whose start is a hash of (seed, frame, eye, row, block): the
/// marginal of every value is the (rounded) Gaussian, blocks are independent windows, and adding
/// the noise is a vectorised saturating byte add. A block's pattern may recur elsewhere at a
/// random place, which no vision stage can exploit.
#[derive(Debug, Clone)]
pub(crate) struct GaussianNoise {
    /// `TABLE_LEN + BLOCK` values: the tail repeats the head so no window wraps.
    table: Vec<i16>,
    enabled: bool,
}

impl GaussianNoise {
    pub(crate) fn new(sigma: f64, seed: u64) -> Self {
        let mut table: Vec<i16> = (0..TABLE_LEN)
            .map(|k| {
                let p = (k as f64 + 0.5) / TABLE_LEN as f64;
                (sigma * inverse_normal_cdf(p)).round().clamp(-255.0, 255.0) as i16
            })
            .collect();
        // Fisher-Yates with a counter-based generator.
        let mut state = mix64(seed ^ 0x6a09_e667_f3bc_c909);
        for i in (1..TABLE_LEN).rev() {
            state = mix64(state.wrapping_add(i as u64));
            table.swap(i, (state % (i as u64 + 1)) as usize);
        }
        table.extend_from_within(..BLOCK);
        Self {
            table,
            enabled: sigma > 0.0,
        }
    }

    pub(crate) fn enabled(&self) -> bool {
        self.enabled
    }

    /// Key of one image of one frame.
    pub(crate) fn frame_key(seed: u64, frame_index: u64, eye: u64) -> u64 {
        mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(frame_index) ^ (eye << 62))
    }

    /// Adds the noise to the interleaved 8-bit channels of row `row` of the image keyed `key`,
    /// saturating at 0 and 255.
    pub(crate) fn add_to_row(&self, key: u64, row: u64, channels: &mut [u8]) {
        self.add_to_row_with(SimdLevel::best(), key, row, channels);
    }

    /// [`Self::add_to_row`] compiled for `level` (the same bits on every level). Panics if the
    /// level is not available here.
    pub(crate) fn add_to_row_with(
        &self,
        level: SimdLevel,
        key: u64,
        row: u64,
        channels: &mut [u8],
    ) {
        let row_key = mix64(key ^ row.wrapping_mul(0xd6e8_feb8_6659_fd93));
        match level.twin() {
            Twin::Scalar => self.add_blocks(row_key, channels, add_block),
            // The AVX2 twin serves AVX-512 too.
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `twin` checked that the level is available: the CPU has AVX2.
            _ => unsafe { self.add_to_row_avx2(row_key, channels) },
        }
    }

    /// [`Self::add_to_row`] on channels `c0..c1` of the row only (the same bits there): the
    /// blocks keep their place in the whole row, a block cut by the range adds its window's
    /// matching part.
    pub(crate) fn add_to_cols(
        &self,
        key: u64,
        row: u64,
        channels: &mut [u8],
        c0: usize,
        c1: usize,
    ) {
        let c1 = c1.min(channels.len());
        if c0 == 0 && c1 == channels.len() {
            self.add_to_row(key, row, channels);
            return;
        }
        let row_key = mix64(key ^ row.wrapping_mul(0xd6e8_feb8_6659_fd93));
        let mut c = c0;
        while c < c1 {
            let b = c / BLOCK;
            let end = ((b + 1) * BLOCK).min(c1);
            let start = (mix64(row_key.wrapping_add(b as u64)) as usize) & (TABLE_LEN - 1);
            let off = start + (c - b * BLOCK);
            add_block(&mut channels[c..end], &self.table[off..off + (end - c)]);
            c = end;
        }
    }

    /// The row's blocks, each with its window of the table, through `add` (the last block may
    /// be short).
    #[inline(always)]
    fn add_blocks(&self, row_key: u64, channels: &mut [u8], add: impl Fn(&mut [u8], &[i16])) {
        for (b, chunk) in channels.chunks_mut(BLOCK).enumerate() {
            let start = (mix64(row_key.wrapping_add(b as u64)) as usize) & (TABLE_LEN - 1);
            add(chunk, &self.table[start..start + chunk.len()]);
        }
    }

    /// [`Self::add_blocks`] with the AVX2 block kernel inlined: one call per row, so that the
    /// table loads of successive blocks overlap.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn add_to_row_avx2(&self, row_key: u64, channels: &mut [u8]) {
        self.add_blocks(row_key, channels, |chunk, window| {
            if chunk.len() == BLOCK {
                // SAFETY: the CPU supports AVX2 (this function's contract); both slices hold
                // `BLOCK` values.
                unsafe { add_block_avx2(chunk, window) }
            } else {
                add_block(chunk, window)
            }
        });
    }
}

/// `c + n` clamped to `0..=255`, per channel.
fn add_block(chunk: &mut [u8], window: &[i16]) {
    for (c, n) in chunk.iter_mut().zip(window) {
        *c = (*c as i16 + n).clamp(0, 255) as u8;
    }
}

/// [`add_block`] on one whole block: widen to 16 bits, add (no overflow: the sum is within
/// -255..=510), pack back with unsigned saturation (the clamp). Same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_block_avx2(chunk: &mut [u8], window: &[i16]) {
    use std::arch::x86_64::*;
    assert!(chunk.len() == BLOCK && window.len() == BLOCK);
    let (c, n) = (chunk.as_mut_ptr(), window.as_ptr());
    for h in (0..BLOCK).step_by(32) {
        // SAFETY: `h + 32 <= BLOCK`, the length of both slices (asserted).
        unsafe {
            let v = _mm256_loadu_si256(c.add(h) as *const __m256i);
            let lo = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(v));
            let hi = _mm256_cvtepu8_epi16(_mm256_extracti128_si256::<1>(v));
            let a = _mm256_add_epi16(lo, _mm256_loadu_si256(n.add(h) as *const __m256i));
            let b = _mm256_add_epi16(hi, _mm256_loadu_si256(n.add(h + 16) as *const __m256i));
            // `packus` interleaves the 128-bit lanes of `a` and `b`; put them back in order.
            let packed = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi16(a, b));
            _mm256_storeu_si256(c.add(h) as *mut __m256i, packed);
        }
    }
}

/// Compares [`GaussianNoise::add_to_row_with`] at `level` with the scalar twin, bit for bit,
/// on seeded random rows of every length modulo the block (short rows, a short last block) and
/// values near 0 and 255 (the saturation). Returns how many rows it compared, or the first
/// mismatch.
pub(crate) fn check_noise_kernel(level: SimdLevel) -> Result<usize, String> {
    let mut rng = Rng::new(7);
    let mut cases = 0;
    for (t, sigma) in [3.0, 20.0, 120.0].into_iter().enumerate() {
        let noise = GaussianNoise::new(sigma, rng.next_u64());
        for case in 0..150 {
            let key = GaussianNoise::frame_key(rng.next_u64(), case, case % 2);
            let width = match case % 3 {
                0 => 1 + case as usize,
                1 => BLOCK * (1 + rng.below(30)) + rng.below(3),
                _ => 1 + rng.below(4000),
            };
            let extreme = rng.below(3) == 0;
            let row: Vec<u8> = (0..width)
                .map(|_| match (extreme, rng.below(2)) {
                    (true, 0) => rng.below(4) as u8,
                    (true, _) => 252 + rng.below(4) as u8,
                    _ => rng.below(256) as u8,
                })
                .collect();
            let (mut want, mut got) = (row.clone(), row);
            noise.add_to_row_with(SimdLevel::Scalar, key, case, &mut want);
            noise.add_to_row_with(level, key, case, &mut got);
            if got != want {
                return Err(format!(
                    "noise, table {t} row {case} width {width}, {level:?}: differs from scalar"
                ));
            }
            cases += 1;
        }
    }
    Ok(cases)
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, relative error below
/// 1.2e-9 over (0, 1)).
pub(crate) fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p_low = 0.02425;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_and_scalar_noise_agree_bit_for_bit() {
        let n = GaussianNoise::new(20.0, 3);
        let key = GaussianNoise::frame_key(1, 2, 1);
        for width in [1, 63, 64, 100, 1920] {
            let row: Vec<u8> = (0..width).map(|k| (k * 37 % 256) as u8).collect();
            let (mut a, mut b) = (row.clone(), row);
            n.add_to_row(key, width as u64, &mut a);
            n.add_to_row_with(SimdLevel::Scalar, key, width as u64, &mut b);
            assert_eq!(a, b, "width {width}");
        }
        for level in SimdLevel::available() {
            let cases = check_noise_kernel(level).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(cases, 450, "{level:?}");
        }
    }

    #[test]
    fn noise_on_a_range_of_channels_is_the_whole_row_s_there() {
        let n = GaussianNoise::new(9.0, 4);
        let key = GaussianNoise::frame_key(3, 8, 1);
        let row: Vec<u8> = (0..1920).map(|k| (k * 53 % 256) as u8).collect();
        let mut whole = row.clone();
        n.add_to_row(key, 17, &mut whole);
        for (c0, c1) in [
            (0, 1920),
            (0, 5),
            (3, 64),
            (63, 65),
            (100, 777),
            (1900, 1920),
            (7, 7),
        ] {
            let mut part = row.clone();
            n.add_to_cols(key, 17, &mut part, c0, c1);
            assert_eq!(part[c0..c1], whole[c0..c1], "{c0}..{c1}");
            assert_eq!(part[..c0], row[..c0], "before {c0}");
            assert_eq!(part[c1..], row[c1..], "after {c1}");
        }
    }

    #[test]
    fn inverse_cdf_matches_known_quantiles() {
        assert!(inverse_normal_cdf(0.5).abs() < 1e-12);
        assert!((inverse_normal_cdf(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((inverse_normal_cdf(0.001) + 3.090_232_306_167_813).abs() < 1e-7);
    }

    #[test]
    fn noise_has_the_requested_moments_no_neighbour_correlation_and_depends_on_the_key() {
        let n = GaussianNoise::new(2.0, 5);
        let key = GaussianNoise::frame_key(7, 3, 0);
        let width = 3 * 640;
        let (mut s, mut s2, mut lag1, mut count) = (0f64, 0f64, 0f64, 0usize);
        let mut rows = Vec::new();
        for j in 0..200u64 {
            let mut row = vec![128u8; width];
            n.add_to_row(key, j, &mut row);
            let x: Vec<f64> = row.iter().map(|&c| c as f64 - 128.0).collect();
            for k in 0..width {
                s += x[k];
                s2 += x[k] * x[k];
                if k >= 3 {
                    lag1 += x[k] * x[k - 3];
                }
                count += 1;
            }
            rows.push(row);
        }
        let mean = s / count as f64;
        let var = s2 / count as f64 - mean * mean;
        // Rounding a N(0, 4) adds 1/12 to the variance.
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - (4.0 + 1.0 / 12.0)).abs() < 0.1, "variance {var}");
        assert!(
            (lag1 / count as f64 / var).abs() < 0.02,
            "neighbour correlation"
        );
        assert_ne!(rows[0], rows[1], "rows differ");
        let mut again = vec![128u8; width];
        n.add_to_row(key, 0, &mut again);
        assert_eq!(again, rows[0], "deterministic");
        let mut other = vec![128u8; width];
        n.add_to_row(GaussianNoise::frame_key(7, 4, 0), 0, &mut other);
        assert_ne!(other, rows[0], "next frame differs");
        let mut sat = vec![255u8, 0, 254, 1];
        GaussianNoise::new(20.0, 1).add_to_row(key, 0, &mut sat);
        assert!(!GaussianNoise::new(0.0, 1).enabled());
    }
}
