//! Counter-based sensor noise: the noise of a pixel depends only on (seed, frame, eye, pixel), so
//! a frame is the same whatever the thread count or the order in which rows are rendered.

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

/// Bits per table index; three indices come from one 64-bit hash.
const INDEX_BITS: u32 = 12;
const TABLE_LEN: usize = 1 << INDEX_BITS;

/// Gaussian noise by table look-up: the table holds the `(k + 0.5) / N` quantiles of
/// `N(0, sigma^2)`, so a uniform index gives an (exactly symmetric, 4096-level) Gaussian sample.
#[derive(Debug, Clone)]
pub(crate) struct GaussianNoise {
    table: Box<[f32; TABLE_LEN]>,
    enabled: bool,
}

impl GaussianNoise {
    pub(crate) fn new(sigma: f64) -> Self {
        let mut table = Box::new([0f32; TABLE_LEN]);
        for (k, t) in table.iter_mut().enumerate() {
            let p = (k as f64 + 0.5) / TABLE_LEN as f64;
            *t = (sigma * inverse_normal_cdf(p)) as f32;
        }
        Self {
            table,
            enabled: sigma > 0.0,
        }
    }

    pub(crate) fn enabled(&self) -> bool {
        self.enabled
    }

    /// Key of one image of one frame; combine with the pixel index in [`Self::rgb`].
    pub(crate) fn frame_key(seed: u64, frame_index: u64, eye: u64) -> u64 {
        mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(frame_index) ^ (eye << 62))
    }

    /// Noise for the three channels of pixel `index` of the image with key `key`.
    #[inline]
    pub(crate) fn rgb(&self, key: u64, index: u64) -> [f32; 3] {
        let h = mix64(key.wrapping_add(index.wrapping_mul(0x9e37_79b9_7f4a_7c15)));
        let m = (TABLE_LEN - 1) as u64;
        [
            self.table[(h & m) as usize],
            self.table[((h >> INDEX_BITS) & m) as usize],
            self.table[((h >> (2 * INDEX_BITS)) & m) as usize],
        ]
    }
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
    fn inverse_cdf_matches_known_quantiles() {
        assert!(inverse_normal_cdf(0.5).abs() < 1e-12);
        assert!((inverse_normal_cdf(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((inverse_normal_cdf(0.001) + 3.090_232_306_167_813).abs() < 1e-7);
    }

    #[test]
    fn samples_have_the_requested_moments_and_depend_on_the_key() {
        let n = GaussianNoise::new(2.0);
        let key = GaussianNoise::frame_key(7, 3, 0);
        let (mut s, mut s2, mut count) = (0f64, 0f64, 0usize);
        for i in 0..100_000u64 {
            for x in n.rgb(key, i) {
                s += x as f64;
                s2 += (x as f64).powi(2);
                count += 1;
            }
        }
        let mean = s / count as f64;
        let sd = (s2 / count as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((sd - 2.0).abs() < 0.02, "sd {sd}");
        let other = GaussianNoise::frame_key(7, 4, 0);
        assert_ne!(n.rgb(key, 5), n.rgb(other, 5));
        assert_ne!(key, GaussianNoise::frame_key(7, 3, 1));
        assert_eq!(n.rgb(key, 5), n.rgb(key, 5));
        assert!(!GaussianNoise::new(0.0).enabled());
    }
}
