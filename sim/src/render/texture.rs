//! Precomputed RGB textures with mip levels, and the value noise used to paint them.
//!
//! Textures are computed once when the renderer is built (lighting baked in), so a background
//! pixel costs one filtered look-up per frame ([`super::sampler`]).

use super::noise::mix64;
use rayon::prelude::*;
use std::cell::Cell;
use std::sync::atomic::Ordering::{AcqRel, Acquire, Relaxed, Release};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize};
use std::sync::{Arc, OnceLock};

/// An RGB texture with its rip-map levels, texels packed as `r | g << 8 | b << 16`.
///
/// Level `(0, 0)` is the texture as painted (at least 2 x 2 texels). Level `(lx, ly)` is it
/// halved `lx` times across and `ly` times down (sizes rounded up, the odd edge texel
/// repeated), each halving a rounded two-texel box filter, down to 2 texels or [`MAX_LEVELS`]
/// levels per axis. The sampler picks a level per group of pixels so that a texel covers about
/// one pixel along each texture axis: minified walls neither alias nor thrash the cache, and a
/// floor seen at a grazing angle is filtered along its foreshortened direction only, so lines
/// receding from the camera stay as sharp as the pixels allow (a square mip chain would blur
/// them too).
///
/// The texels are painted in tiles of [`TILE`] x [`TILE`] level-0 texels, each with its part of
/// every level (a level texel halves texels of its own tile only: the tile's side is a multiple
/// of every level's scale). [`Texture::from_fn`] paints every tile at once; [`Texture::lazy`]
/// paints a tile when the sampler first reads it ([`Texture::ensure`]), with the same bits: a
/// texel is a function of its coordinates alone, whichever thread paints it, in whatever order.
pub(crate) struct Texture {
    /// Levels across.
    pub(super) nx: usize,
    /// Level `(lx, ly)` at `ly * nx + lx`.
    pub(super) levels: Vec<Level>,
    /// Every level's texels, row-major, level after level (then [`WINDOW_PAD`] and one level-0
    /// row of zeros). A texel is written once, by the painting of its tile, before that tile is
    /// marked painted; it is read only after (see [`Texture::ensure`]).
    pub(super) data: Box<[AtomicU32]>,
    /// The levels as the sampler's look-up tables (1 KiB: boxed, to keep textures small to move).
    pub(super) table: Box<LevelTable>,
    tiles: Tiles,
}

/// Level-0 texels per tile side (the coarsest level, 7, is 128 x coarser).
pub(super) const TILE: usize = 1 << (MAX_LEVELS - 1);

/// Paints the level-0 texels of a block: `paint(block, out)` writes texel `(i, j)` to
/// `out[(j - block.j0) * block.width() + i - block.i0]`. A texel must be a function of its
/// coordinates alone, whichever block it is painted in; painting a block at once lets a painter
/// share work between neighbouring texels (see [`super::room`]).
pub(crate) type Painter = Arc<dyn Fn(Block, &mut [[f32; 3]]) + Send + Sync>;

/// Columns `i0..i1` of rows `j0..j1` of level 0, inside the size asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Block {
    pub(crate) i0: usize,
    pub(crate) i1: usize,
    pub(crate) j0: usize,
    pub(crate) j1: usize,
}

impl Block {
    pub(crate) fn width(&self) -> usize {
        self.i1 - self.i0
    }

    pub(crate) fn len(&self) -> usize {
        self.width() * (self.j1 - self.j0)
    }
}

/// A painter of blocks from a painter of single texels.
pub(crate) fn texel_by_texel(
    f: impl Fn(usize, usize) -> [f32; 3] + Sync,
) -> impl Fn(Block, &mut [[f32; 3]]) + Sync {
    move |b: Block, out: &mut [[f32; 3]]| {
        for (j, row) in (b.j0..b.j1).zip(out.chunks_exact_mut(b.width())) {
            for (i, texel) in (b.i0..b.i1).zip(row) {
                *texel = f(i, j);
            }
        }
    }
}

/// Which tiles of a texture are painted.
struct Tiles {
    /// The size asked for (before raising to 2 x 2).
    asked: (usize, usize),
    /// Tiles across.
    across: usize,
    /// One per tile, row-major: set once the tile's texels are written.
    done: Box<[OnceLock<()>]>,
    /// Tiles painted so far; once all are, [`Texture::ensure`] returns at once.
    count: AtomicUsize,
    all: AtomicBool,
    /// What paints a tile of a lazy texture (`None`: painted at construction).
    painter: Option<Painter>,
}

impl std::fmt::Debug for Texture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Texture")
            .field("nx", &self.nx)
            .field("levels", &self.levels)
            .field("tiles", &self.tiles.done.len())
            .field("painted", &self.tiles.count.load(Relaxed))
            .finish_non_exhaustive()
    }
}

impl Clone for Texture {
    /// A copy with every tile painted (a lazy texture's missing tiles are painted first).
    fn clone(&self) -> Self {
        for k in 0..self.tiles.done.len() {
            self.ensure_tile(k);
        }
        Self {
            nx: self.nx,
            levels: self.levels.clone(),
            data: self
                .data
                .iter()
                .map(|t| AtomicU32::new(t.load(Relaxed)))
                .collect(),
            table: self.table.clone(),
            tiles: Tiles {
                asked: self.tiles.asked,
                across: self.tiles.across,
                done: self.tiles.done.clone(),
                count: AtomicUsize::new(self.tiles.done.len()),
                all: AtomicBool::new(true),
                painter: self.tiles.painter.clone(),
            },
        }
    }
}

/// One level: its size and where its texels start in [`Texture::data`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Level {
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) offset: usize,
}

/// Most levels per axis (level 7 is 128 x coarser than level 0).
pub(crate) const MAX_LEVELS: usize = 8;

/// Padding after a texture's last level, beyond one level-0 row, so that the sampler's three
/// row loads of a window stay inside its data.
const WINDOW_PAD: usize = 32;

/// Coordinates are clamped this far (level texels) inside the sampled range, so that the
/// fixed-point interpolation never steps outside it: 1/512 is 128 units of 16.16, and `f32`
/// rounding moves an interpolated coordinate by at most ~64 units on a [`MAX_SIDE`]-texel side.
pub(super) const EDGE: f32 = 1.0 / 512.0;

/// Largest texture side, texels: the sampler's 16.16 fixed-point coordinates must fit an `i32`
/// (defined with the scene, whose checks refuse larger images).
pub(crate) use crate::scenario::scene::MAX_SIDE;

/// Packs an 8-bit RGB triple.
#[inline]
pub(crate) fn pack(c: [u8; 3]) -> u32 {
    c[0] as u32 | (c[1] as u32) << 8 | (c[2] as u32) << 16
}

/// `x as u8` (truncated, saturating at 0 and 255, NaN to 0) written so that it vectorises: a
/// clamp, then an unchecked conversion of the value in range. (Rust's saturating float casts,
/// `as u8` or `as i32`, become a scalar conversion and two fix-ups per lane in the blend
/// kernels.)
#[inline(always)]
fn saturate_u8(x: f32) -> u8 {
    // Not `clamp`, which keeps a NaN: `max` makes it 0, so the value is finite and in 0..=255.
    #[allow(clippy::manual_clamp)]
    let clamped = x.max(0.0).min(255.0);
    // SAFETY: a finite value in 0..=255 truncates to an `i32` without overflow.
    unsafe { clamped.to_int_unchecked::<i32>() as u8 }
}

/// A channel value to 8 bits: `(x + 0.5) as u8`, the rounding of every paint, blend and average
/// (through [`saturate_u8`], so that it vectorises where a kernel's loop does).
#[inline(always)]
pub(crate) fn round_u8(x: f32) -> u8 {
    saturate_u8(x + 0.5)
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

/// Per-level constants of a texture, as tables the vector set-up can permute from. Level
/// `(lx, ly)` has the index `ly * MAX_LEVELS + lx` here.
#[derive(Debug, Clone)]
pub(crate) struct LevelTable {
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// `2^-l`.
    pub(super) scale: [f32; 16],
    /// Largest coordinate sampled (bilinear base) across at level `lx`: `w - 1 - EDGE`.
    pub(super) xmax: [f32; 16],
    /// The same down, at level `ly`.
    pub(super) ymax: [f32; 16],
    /// Width of the levels `(lx, _)`.
    pub(super) w: [i32; MAX_LEVELS],
    pub(super) offset: [usize; MAX_LEVELS * MAX_LEVELS],
    /// Largest top-left texel index, `w (h - 1) - 2`: the texels right of and below it exist.
    pub(super) limit: [u32; MAX_LEVELS * MAX_LEVELS],
}

impl LevelTable {
    /// Tables for `levels`, `nx` across and `ny` down (row-major by `ly`).
    fn new(levels: &[Level], nx: usize, ny: usize) -> Self {
        let mut t = Self {
            nx,
            ny,
            scale: [0.0; 16],
            xmax: [0.0; 16],
            ymax: [0.0; 16],
            w: [0; MAX_LEVELS],
            offset: [0; MAX_LEVELS * MAX_LEVELS],
            limit: [0; MAX_LEVELS * MAX_LEVELS],
        };
        for l in 0..MAX_LEVELS {
            t.scale[l] = 1.0 / (1u32 << l) as f32;
        }
        for ly in 0..ny {
            for lx in 0..nx {
                let lv = levels[ly * nx + lx];
                t.xmax[lx] = (lv.w - 1) as f32 - EDGE;
                t.ymax[ly] = (lv.h - 1) as f32 - EDGE;
                t.w[lx] = lv.w as i32;
                t.offset[ly * MAX_LEVELS + lx] = lv.offset;
                t.limit[ly * MAX_LEVELS + lx] = (lv.w * (lv.h - 1) - 2) as u32;
            }
        }
        t
    }
}

impl Texture {
    /// Texture of `w x h` texels whose texel `(i, j)` is `f(i, j)` (values 0..=255, clamped);
    /// sizes below 2 are raised to 2 (edge texels repeated), every tile painted now (in
    /// parallel). Panics on a side above [`MAX_SIDE`]: callers validate sizes first.
    pub(crate) fn from_fn(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3] + Sync) -> Self {
        let t = Self::unpainted(w, h, None);
        let paint = texel_by_texel(f);
        (0..t.tiles.done.len())
            .into_par_iter()
            .for_each(|k| t.paint_tile(k, &paint));
        t
    }

    /// As [`Self::from_fn`], but each tile is painted when the sampler first reads it.
    pub(crate) fn lazy(w: usize, h: usize, f: Painter) -> Self {
        Self::unpainted(w, h, Some(f))
    }

    /// The levels of a `w x h` texture, no tile painted.
    fn unpainted(w: usize, h: usize, painter: Option<Painter>) -> Self {
        assert!(
            w <= MAX_SIDE && h <= MAX_SIDE,
            "texture {w} x {h} too large"
        );
        let asked = (w.max(1), h.max(1));
        let (w, h) = (asked.0.max(2), asked.1.max(2));
        // Levels per axis: halve while 2 texels remain.
        let count = |n: usize| {
            (1..MAX_LEVELS)
                .take_while(|&l| n.div_ceil(1 << l) >= 2)
                .count()
                + 1
        };
        let (nx, ny) = (count(w), count(h));
        let mut levels: Vec<Level> = Vec::with_capacity(nx * ny);
        let mut len = 0;
        for ly in 0..ny {
            for lx in 0..nx {
                let (lw, lh) = (w.div_ceil(1 << lx), h.div_ceil(1 << ly));
                levels.push(Level {
                    w: lw,
                    h: lh,
                    offset: len,
                });
                len += lw * lh;
            }
        }
        // Allocated zeroed, not written: the pages of tiles never painted are never touched
        // (writing zeros over every level was most of a rendered run's page faults).
        let data = bytemuck::allocation::zeroed_slice_box::<AtomicU32>(len + w + WINDOW_PAD);
        let (across, down) = (w.div_ceil(TILE), h.div_ceil(TILE));
        Self {
            table: Box::new(LevelTable::new(&levels, nx, ny)),
            nx,
            levels,
            data,
            tiles: Tiles {
                asked,
                across,
                done: (0..across * down).map(|_| OnceLock::new()).collect(),
                count: AtomicUsize::new(0),
                all: AtomicBool::new(false),
                painter,
            },
        }
    }

    /// Paints tile `k` (row-major) with `f` unless it is painted: its level-0 texels, then its
    /// part of every other level, halving the level to the left across or the one above down
    /// (both already painted in this tile). Waits while another thread paints it.
    fn paint_tile(&self, k: usize, paint: &(dyn Fn(Block, &mut [[f32; 3]]) + Sync)) {
        self.tiles.done[k].get_or_init(|| {
            let (tx, ty) = (k % self.tiles.across, k / self.tiles.across);
            let (w0, h0) = self.tiles.asked;
            let put = |at: usize, v: u32| self.data[at].store(v, Relaxed);
            let get = |at: usize| self.data[at].load(Relaxed);
            for (l, lv) in self.levels.iter().enumerate() {
                let (lx, ly) = (l % self.nx, l / self.nx);
                let (sx, sy) = (TILE >> lx, TILE >> ly);
                let (i0, i1) = (tx * sx, ((tx + 1) * sx).min(lv.w));
                let (j0, j1) = (ty * sy, ((ty + 1) * sy).min(lv.h));
                if l == 0 {
                    // Texels past the size asked for (a side raised to 2) repeat its edge.
                    let asked = Block {
                        i0,
                        i1: i1.min(w0),
                        j0,
                        j1: j1.min(h0),
                    };
                    let mut texels = vec![[0f32; 3]; asked.len()];
                    paint(asked, &mut texels);
                    for j in j0..j1 {
                        let row = (j.min(h0 - 1) - j0) * asked.width();
                        for i in i0..i1 {
                            let c = texels[row + i.min(w0 - 1) - i0];
                            put(j * lv.w + i, pack(c.map(round_u8)));
                        }
                    }
                    continue;
                }
                let (src, across) = if lx > 0 {
                    (self.levels[l - 1], true)
                } else {
                    (self.levels[l - self.nx], false)
                };
                for j in j0..j1 {
                    for i in i0..i1 {
                        let ((x0, y0), (x1, y1)) = if across {
                            ((2 * i, j), ((2 * i + 1).min(src.w - 1), j))
                        } else {
                            ((i, 2 * j), (i, (2 * j + 1).min(src.h - 1)))
                        };
                        let at = |x: usize, y: usize| get(src.offset + y * src.w + x);
                        put(lv.offset + j * lv.w + i, mean2(at(x0, y0), at(x1, y1)));
                    }
                }
            }
            if self.tiles.count.fetch_add(1, AcqRel) + 1 == self.tiles.done.len() {
                self.tiles.all.store(true, Release);
            }
        });
    }

    /// Whether every tile is painted (then nothing needs [`Self::ensure`]).
    #[inline]
    pub(super) fn painted(&self) -> bool {
        self.tiles.all.load(Acquire)
    }

    /// Paints the tiles holding the texels of level `(lx, ly)` that a read of columns
    /// `x0..=x1` in rows `y0..=y1` of it touches, the part of a row past its end (`x1 >= w`)
    /// being the next row's start and rows past the level's last the next levels' data (so
    /// that a wide load is ordered after the painting of every texel it loads, used or not).
    /// The padding after the last level is never written.
    pub(super) fn ensure(
        &self,
        (lx, ly): (usize, usize),
        x0: usize,
        x1: usize,
        y0: usize,
        y1: usize,
    ) {
        if self.painted() {
            return;
        }
        let l = ly * self.nx + lx;
        let lv = self.levels[l];
        if x1 < lv.w && y1 < lv.h {
            // The common case: a rectangle inside the level.
            let (sx, sy) = (TILE >> lx, TILE >> ly);
            for ty in y0 / sy..=y1 / sy {
                for tx in x0 / sx..=x1 / sx {
                    self.ensure_tile(ty * self.tiles.across + tx);
                }
            }
            return;
        }
        for y in y0..=y1 {
            let start = lv.offset + y * lv.w + x0;
            self.ensure_run(l, start, start + (x1 - x0));
        }
    }

    /// Paints the tiles of the texels `a..=b` of `data`, which starts in level `l` or later.
    fn ensure_run(&self, mut l: usize, mut a: usize, b: usize) {
        while a <= b {
            while l < self.levels.len()
                && a >= self.levels[l].offset + self.levels[l].w * self.levels[l].h
            {
                l += 1;
            }
            let Some(lv) = self.levels.get(l) else {
                return;
            };
            let (y, x) = ((a - lv.offset) / lv.w, (a - lv.offset) % lv.w);
            let end = b.min(lv.offset + (y + 1) * lv.w - 1);
            let (lx, ly) = (l % self.nx, l / self.nx);
            let (sx, sy) = (TILE >> lx, TILE >> ly);
            for tx in x / sx..=(x + (end - a)) / sx {
                self.ensure_tile((y / sy) * self.tiles.across + tx);
            }
            a = end + 1;
        }
    }

    /// Paints tile `k` if it is not painted yet (a lazy texture's tiles only can be missing).
    #[inline]
    fn ensure_tile(&self, k: usize) {
        if self.tiles.done[k].get().is_none() {
            let f = self
                .tiles
                .painter
                .as_deref()
                .expect("a texture painted at construction has every tile");
            self.paint_tile(k, f);
        }
    }

    /// Texture from an 8-bit RGB image (at most [`MAX_SIDE`] on a side).
    pub(crate) fn from_image(img: &image::RgbImage) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        Self::from_fn(w, h, |i, j| {
            let p = img.get_pixel(i as u32, j as u32).0;
            [p[0] as f32, p[1] as f32, p[2] as f32]
        })
    }

    pub(crate) fn width(&self) -> usize {
        self.level(0, 0).w
    }

    pub(crate) fn height(&self) -> usize {
        self.level(0, 0).h
    }

    /// Level `(lx, ly)`.
    pub(super) fn level(&self, lx: usize, ly: usize) -> Level {
        self.levels[ly * self.nx + lx]
    }

    /// Texel `(i, j)` of level `(lx, ly)`.
    #[cfg(test)]
    pub(crate) fn texel(&self, (lx, ly): (usize, usize), i: usize, j: usize) -> u32 {
        let lv = self.level(lx, ly);
        self.ensure((lx, ly), i, i, j, j);
        self.data[lv.offset + j * lv.w + i].load(Relaxed)
    }
}

/// Rounded mean of two packed texels, per channel.
fn mean2(a: u32, b: u32) -> u32 {
    let ch = |s: u32| (((a >> s) & 0xff) + ((b >> s) & 0xff)).div_ceil(2);
    ch(0) | ch(8) << 8 | ch(16) << 16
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

/// The lattice cell of value noise last evaluated through one memo, and its corners' values:
/// texels painted along a row stay in one cell of the coarse octaves for many texels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lattice {
    key: Option<(u64, i64, i64)>,
    corners: [f64; 4],
}

impl Lattice {
    pub(crate) const EMPTY: Self = Self {
        key: None,
        corners: [0.0; 4],
    };
}

/// Smooth value noise in `[0, 1)` with unit lattice spacing. `memo` keeps the last cell's
/// corner hashes (any memo gives the same value; a shared one saves the hashing).
pub(crate) fn value_noise(memo: &Cell<Lattice>, seed: u64, x: f64, y: f64) -> f64 {
    let (xi, yi) = (floor(x), floor(y));
    let (fx, fy) = (x - xi, y - yi);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (xi as i64, yi as i64);
    let mut cell = memo.get();
    if cell.key != Some((seed, i, j)) {
        cell = Lattice {
            key: Some((seed, i, j)),
            corners: [
                hash01(seed, i, j),
                hash01(seed, i + 1, j),
                hash01(seed, i, j + 1),
                hash01(seed, i + 1, j + 1),
            ],
        };
        memo.set(cell);
    }
    let [a, b, c, d] = cell.corners;
    let top = a + sx * (b - a);
    let bot = c + sx * (d - c);
    top + sy * (bot - top)
}

/// Fractal sum of `octaves` value-noise layers, `[0, 1)`, features of size ~`scale`; one
/// memo per octave (`memo` has at least `octaves`).
pub(crate) fn fbm(
    memo: &[Cell<Lattice>],
    seed: u64,
    x: f64,
    y: f64,
    scale: f64,
    octaves: u32,
) -> f64 {
    let (mut sum, mut amp, mut norm, mut freq) = (0.0, 1.0, 0.0, 1.0 / scale);
    for (o, memo) in memo.iter().enumerate().take(octaves as usize) {
        let seed = seed.wrapping_add(o as u64 * 7919);
        sum += amp * value_noise(memo, seed, x * freq, y * freq);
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
    fn saturate_u8_is_the_cast() {
        let edges = [
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            0.0,
            -0.5,
            0.5,
        ]
        .into_iter()
        .chain([254.99, 255.0, 255.5, 256.0, 1e30, -1e30, f32::MIN_POSITIVE]);
        // And every 4,099th bit pattern: all signs, exponents, NaN payloads.
        let sweep = (0..=u32::MAX).step_by(4099).map(f32::from_bits);
        for x in edges.chain(sweep) {
            assert_eq!(saturate_u8(x), x as u8, "{x:e} ({:#x})", x.to_bits());
        }
    }

    #[test]
    fn each_level_halves_its_neighbour_across_or_down() {
        let t = Texture::from_fn(37, 10, |i, j| {
            let h = hash01(9, i as i64, j as i64) as f32;
            [255.0 * h, (i * 7 % 256) as f32, (j * 20) as f32]
        });
        let ny = t.levels.len() / t.nx;
        assert_eq!((t.nx, ny), (6, 4));
        let widths: Vec<_> = (0..t.nx).map(|lx| t.level(lx, 0).w).collect();
        let heights: Vec<_> = (0..ny).map(|ly| t.level(0, ly).h).collect();
        assert_eq!(
            (widths, heights),
            (vec![37, 19, 10, 5, 3, 2], vec![10, 5, 3, 2])
        );
        for ly in 0..ny {
            for lx in 0..t.nx {
                let lv = t.level(lx, ly);
                assert_eq!((lv.w, lv.h), (t.level(lx, 0).w, t.level(0, ly).h));
                if (lx, ly) == (0, 0) {
                    continue;
                }
                let (src, across) = if lx > 0 {
                    ((lx - 1, ly), true)
                } else {
                    ((0, ly - 1), false)
                };
                let (sw, sh) = (t.level(src.0, src.1).w, t.level(src.0, src.1).h);
                for j in 0..lv.h {
                    for i in 0..lv.w {
                        let (a, b) = if across {
                            (
                                t.texel(src, 2 * i, j),
                                t.texel(src, (2 * i + 1).min(sw - 1), j),
                            )
                        } else {
                            (
                                t.texel(src, i, 2 * j),
                                t.texel(src, i, (2 * j + 1).min(sh - 1)),
                            )
                        };
                        let (a, b) = (unpack(a), unpack(b));
                        let want: Vec<f32> = (0..3)
                            .map(|c| ((a[c] + b[c]) / 2.0 + 0.5).floor())
                            .collect();
                        assert_eq!(
                            unpack(t.texel((lx, ly), i, j)).to_vec(),
                            want,
                            "level ({lx}, {ly}) texel ({i}, {j})"
                        );
                    }
                }
            }
        }
        let tiny = Texture::from_fn(1, 1, |_, _| [300.0, 1.0, 2.0]);
        assert_eq!((tiny.width(), tiny.height(), tiny.levels.len()), (2, 2, 1));
        assert_eq!(unpack(tiny.texel((0, 0), 1, 1)), [255.0, 1.0, 2.0]);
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
        let fresh = || [const { Cell::new(Lattice::EMPTY) }; 4];
        let (shared, one) = (fresh(), Cell::new(Lattice::EMPTY));
        for k in 0..200 {
            let x = k as f64 * 0.173;
            let v = fbm(&shared, 3, x, 1.0 - x, 0.5, 4);
            assert!((0.0..1.0).contains(&v));
            // A memo only saves work: a fresh one gives the same bits.
            assert_eq!(v.to_bits(), fbm(&fresh(), 3, x, 1.0 - x, 0.5, 4).to_bits());
            let near = value_noise(&one, 3, x + 1e-6, 2.0);
            assert!((near - value_noise(&one, 3, x, 2.0)).abs() < 1e-4);
            let other_seed = value_noise(&one, 4, x, 2.0);
            let fresh_other = value_noise(&Cell::new(Lattice::EMPTY), 4, x, 2.0);
            assert_eq!(other_seed.to_bits(), fresh_other.to_bits());
        }
        assert_ne!(hash01(1, 2, 3), hash01(2, 2, 3));
    }
}
