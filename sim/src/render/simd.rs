//! One SIMD dispatch for the renderer's vector kernels (issue 24).
//!
//! Every kernel with vector twins (the sampler's span, the blend of an object alone, the noise
//! add, the texel expansion) has one dispatcher taking a [`SimdLevel`]; the frame uses
//! [`SimdLevel::best`], detected once, and a test passes each of [`SimdLevel::available`] to
//! compare the twins with the scalar one (bit for bit: frames are identical on every CPU). A
//! kernel runs the highest twin it has at or below the level it is given.
//!
//! The AVX-512 twins are compiled when the machine building the crate has AVX-512 (so that its
//! own `cargo test` runs them), or with the `sim` crate's cargo feature `avx512` (`build.rs`);
//! without them the renderer is what it is on a CPU without AVX-512.
//! `simd_check::check_all` runs every comparison on every available level (the `simd_paths`
//! test prints what it covered).

use std::sync::OnceLock;

/// A set of CPU features the kernels are compiled for, in increasing order: each includes the
/// ones before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SimdLevel {
    /// No vector instructions: the reference twin every other is compared with.
    Scalar,
    /// AVX2 (x86-64).
    Avx2,
    /// AVX-512 F, BW, DQ and VL (plus AVX2): the sampler and the object blend.
    Avx512,
    /// [`Self::Avx512`] plus VBMI: the texel expansion's byte permutation.
    Avx512Vbmi,
}

/// Every level, lowest first.
pub const ALL_LEVELS: [SimdLevel; 4] = [
    SimdLevel::Scalar,
    SimdLevel::Avx2,
    SimdLevel::Avx512,
    SimdLevel::Avx512Vbmi,
];

impl SimdLevel {
    /// The lower-case name the test report uses.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
            Self::Avx512Vbmi => "avx512vbmi",
        }
    }

    /// Whether this build has the level's twins (the AVX-512 ones: see `build.rs`).
    pub fn compiled(self) -> bool {
        match self {
            Self::Scalar => true,
            Self::Avx2 => cfg!(target_arch = "x86_64"),
            Self::Avx512 | Self::Avx512Vbmi => {
                cfg!(all(target_arch = "x86_64", avx512_twins))
            }
        }
    }

    /// Whether this CPU has the level's features (whether or not they are compiled in).
    pub fn on_cpu(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            let avx512 = || {
                has!("avx2")
                    && has!("avx512f")
                    && has!("avx512bw")
                    && has!("avx512dq")
                    && has!("avx512vl")
            };
            match self {
                Self::Scalar => true,
                Self::Avx2 => has!("avx2"),
                Self::Avx512 => avx512(),
                Self::Avx512Vbmi => avx512() && has!("avx512vbmi"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Self::Scalar
        }
    }

    /// The highest level both compiled and on this CPU, detected once.
    pub fn best() -> Self {
        static BEST: OnceLock<SimdLevel> = OnceLock::new();
        *BEST.get_or_init(|| {
            ALL_LEVELS
                .into_iter()
                .take_while(|l| l.compiled() && l.on_cpu())
                .last()
                .unwrap_or(Self::Scalar)
        })
    }

    /// Whether a kernel may run at this level here (it is at most [`Self::best`]).
    pub fn is_available(self) -> bool {
        self <= Self::best()
    }

    /// The levels a kernel may run at here, lowest (scalar) first.
    pub fn available() -> Vec<Self> {
        ALL_LEVELS
            .into_iter()
            .filter(|l| l.is_available())
            .collect()
    }

    /// Panics unless the level [`Self::is_available`].
    #[inline]
    fn assert_available(self) {
        assert!(
            self.is_available(),
            "SIMD level {} is not available here",
            self.name()
        );
    }
}

/// The twin a kernel runs: the highest it has at or below a level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Twin {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(all(target_arch = "x86_64", avx512_twins))]
    Avx512,
}

impl SimdLevel {
    /// The twin of a kernel with AVX2 and AVX-512 (F, BW, DQ, VL) versions (a kernel with fewer
    /// runs its AVX2 twin for `Avx2` and up). Panics unless the level [`Self::is_available`]:
    /// the guard that keeps a twin the CPU lacks from running.
    #[inline]
    pub(crate) fn twin(self) -> Twin {
        self.assert_available();
        match self {
            Self::Scalar => Twin::Scalar,
            #[cfg(all(target_arch = "x86_64", avx512_twins))]
            Self::Avx512 | Self::Avx512Vbmi => Twin::Avx512,
            #[cfg(target_arch = "x86_64")]
            _ => Twin::Avx2,
            #[cfg(not(target_arch = "x86_64"))]
            _ => Twin::Scalar,
        }
    }
}

/// The covered paths, as the test report says them: e.g. `scalar, avx2 (avx512, avx512vbmi:
/// not available on this CPU)`.
pub fn coverage_line() -> String {
    let names: Vec<&str> = SimdLevel::available()
        .into_iter()
        .map(SimdLevel::name)
        .collect();
    let mut line = names.join(", ");
    let mut why = vec![];
    for l in ALL_LEVELS.into_iter().filter(|l| !l.is_available()) {
        let reason = match (l.compiled(), l.on_cpu()) {
            (false, true) => "compiled out: built with AVSIM_AVX512=off or on a CPU without it (this one has it: --features sim/avx512)",
            (false, false) => "compiled out, and not available on this CPU",
            _ => "not available on this CPU",
        };
        why.push(format!("{}: {reason}", l.name()));
    }
    if !why.is_empty() {
        line += &format!(" ({})", why.join("; "));
    }
    line
}

/// Pixels a kernel's loop body takes at once: one AVX-512 register of `f32`s (two of AVX2).
pub(crate) const LANES: usize = 16;

/// Runs `$body` on the slice `$a` (and `$b` beside it, of at least its length) in blocks of
/// [`LANES`] items, with `$k0` the block's first index and `$x` (`$y`) the block as
/// `&mut [_; LANES]`; the last, short block is padded with defaults and copied back. Every item
/// then goes through the same fully vectorised body, not a scalar remainder loop, and since a
/// kernel computes each lane alone, the padding changes no bit of the real items. (A macro, not
/// a function taking a closure: a closure is a function of its own, compiled without the
/// calling twin's target features unless it happens to be inlined.)
macro_rules! in_blocks {
    ($a:expr, |$k0:ident, $x:ident| $body:block) => {{
        let a = $a;
        let mut blocks = a.chunks_exact_mut($crate::render::simd::LANES);
        let mut $k0 = 0usize;
        for block in &mut blocks {
            let $x: &mut [_; $crate::render::simd::LANES] =
                block.try_into().expect("a block of LANES");
            $body
            $k0 += $crate::render::simd::LANES;
        }
        let rest = blocks.into_remainder();
        if !rest.is_empty() {
            let mut block = [Default::default(); $crate::render::simd::LANES];
            block[..rest.len()].copy_from_slice(rest);
            {
                let $x = &mut block;
                $body
            }
            rest.copy_from_slice(&block[..rest.len()]);
        }
    }};
    ($a:expr, $b:expr, |$k0:ident, $x:ident, $y:ident| $body:block) => {{
        let (a, b) = ($a, $b);
        let n = a.len();
        let b = &mut b[..n];
        let mut blocks_a = a.chunks_exact_mut($crate::render::simd::LANES);
        let mut blocks_b = b.chunks_exact_mut($crate::render::simd::LANES);
        let mut $k0 = 0usize;
        for (block_a, block_b) in (&mut blocks_a).zip(&mut blocks_b) {
            let $x: &mut [_; $crate::render::simd::LANES] =
                block_a.try_into().expect("a block of LANES");
            let $y: &mut [_; $crate::render::simd::LANES] =
                block_b.try_into().expect("a block of LANES");
            $body
            $k0 += $crate::render::simd::LANES;
        }
        let (rest_a, rest_b) = (blocks_a.into_remainder(), blocks_b.into_remainder());
        if !rest_a.is_empty() {
            let mut block_a = [Default::default(); $crate::render::simd::LANES];
            let mut block_b = [Default::default(); $crate::render::simd::LANES];
            block_a[..rest_a.len()].copy_from_slice(rest_a);
            block_b[..rest_b.len()].copy_from_slice(rest_b);
            {
                let ($x, $y) = (&mut block_a, &mut block_b);
                $body
            }
            rest_a.copy_from_slice(&block_a[..rest_a.len()]);
            rest_b.copy_from_slice(&block_b[..rest_b.len()]);
        }
    }};
}
pub(crate) use in_blocks;

/// A small deterministic generator (SplitMix64) for the kernels' seeded comparisons.
#[derive(Debug, Clone)]
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed ^ 0x853c_49e6_748f_ea9b)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (`n > 0`).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// One kernel's comparison with its scalar twin at one level.
#[derive(Debug, Clone)]
pub struct KernelCheck {
    pub kernel: &'static str,
    pub level: SimdLevel,
    /// Cases compared, or the first mismatch.
    pub result: Result<usize, String>,
}
