//! The stereo renderer: background, objects, motion blur and sensor noise into a
//! [`StereoFrame`], plus the exact [`GroundTruth`] of the target.
//!
//! Work is split in bands of rows, each with its own scratch rows; every pixel's value depends
//! only on its coordinates, the scene and (seed, frame index), so the result is bit-identical for
//! any thread count. Nothing is allocated per frame once the renderer has seen the largest
//! number of exposure samples.

use super::backdrop::{Backdrop, Background};
use super::conic::SphereImage;
use super::noise::GaussianNoise;
use super::objects::{BlendSpan, CamLight, Hit, Pinhole, RowSpans, ViewGeom, ViewObject};
use super::room::{Room, RowRays};
use super::simd::{Rng, SimdLevel, Twin};
use super::texture::{pack, round_u8, unpack, Texture, MAX_SIDE};
use super::truth::{EyeTruthAcc, GroundTruth};
use super::RenderError;
use crate::scenario::scene::{
    BackgroundConfig, Distractor, SceneConfig, SceneError, MAX_DISTRACTORS,
};
use nalgebra::{Point3, Rotation3, Vector3};
use rayon::prelude::*;
use std::path::Path;
use vision::camera::{Eye, HeadPose, Intrinsics};
use vision::frame::StereoFrame;
use vision::head::{Head, PairPose};
use vision::mask::Rect;

/// Where the target is and where the head points at one instant of the exposure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExposureSample {
    /// Centre of the target sphere, world metres.
    pub object: Point3<f64>,
    /// Each camera's axes (pan, tilt, zoom); [`PairPose::shared`] for a shared head.
    pub pose: PairPose,
}

/// Rows per parallel work item.
const BAND_ROWS: usize = 16;

/// Most distractors a scene may have (plus the target: the per-pixel hit list is on the stack).
const MAX_OBJECTS: usize = MAX_DISTRACTORS + 1;

/// One camera at one exposure sample.
#[derive(Debug, Clone, Default)]
struct EyeView {
    valid: bool,
    /// World ray through pixel position `(u, v)`: `a + u bu + v bv`.
    a: Vector3<f64>,
    bu: Vector3<f64>,
    bv: Vector3<f64>,
    centre: Vector3<f64>,
    pin: Option<Pinhole>,
    objects: Vec<ViewObject>,
}

/// Scratch of one band of rows.
#[derive(Debug, Clone, Default)]
struct Band {
    /// Packed colours of one row for one exposure sample.
    px: Vec<u32>,
    /// The same row as 8-bit channels (motion blur only).
    rgb: Vec<u8>,
    /// Sum of `rgb` over the exposure samples (at most 64 * 255: fits).
    acc: Vec<u16>,
    /// Per-pixel coverage of a sphere blended alone, and the objects of the row being shaded.
    scratch: RowScratch,
    /// Rendered coverage of the target and its part hidden by distractors, pixels.
    coverage: f64,
    hidden: f64,
}

/// A distractor ready to project.
#[derive(Debug, Clone, Copy)]
enum Prop {
    Sphere {
        centre: Point3<f64>,
        radius: f64,
        colour: [u8; 3],
    },
    Box {
        centre: Vector3<f64>,
        yaw: Rotation3<f64>,
        half: Vector3<f64>,
        colour: [u8; 3],
    },
}

/// Renders stereo frames of one scene seen by the two cameras of one head.
#[derive(Debug)]
pub struct Renderer {
    head: Head,
    width: usize,
    height: usize,
    seed: u64,
    target_radius: f64,
    target_colour: [u8; 3],
    to_light: Vector3<f64>,
    ambient: f64,
    intensity: f64,
    antialias: bool,
    props: Vec<Prop>,
    background: Background,
    noise: GaussianNoise,
    /// One entry per exposure sample, both eyes; grows, never shrinks.
    views: Vec<[EyeView; 2]>,
    /// Left eye's bands, then the right eye's.
    bands: Vec<Band>,
    /// The frame [`Renderer::prepare`] set up, drawn on demand: exposure samples and frame
    /// index. `None` when the last frame was drawn whole.
    pending: Option<(usize, u64)>,
    /// Per eye and row, the column tiles of the pending frame already drawn (bit `t`: columns
    /// `t * tile..(t + 1) * tile`).
    drawn: [Vec<u64>; 2],
    /// Columns per tile: at most 64 tiles a row.
    tile: usize,
    /// Per row, the columns to draw in each eye (scratch of [`Renderer::materialise`]).
    jobs: Vec<[(usize, usize); 2]>,
    average: Average,
}

/// Columns of each eye to draw, per row; `None`: every row whole.
type Jobs<'a> = Option<&'a [[(usize, usize); 2]]>;

impl Renderer {
    /// A renderer for `scene` seen by `head` (a [`vision::camera::StereoRig`] is a shared head); `seed` drives
    /// the sensor noise. A backdrop image path is resolved against the working directory.
    pub fn new(scene: &SceneConfig, head: impl Into<Head>, seed: u64) -> Result<Self, RenderError> {
        Self::with_asset_root(scene, head, seed, Path::new(""))
    }

    /// As [`Self::new`], resolving a backdrop image path against `root`.
    pub fn with_asset_root(
        scene: &SceneConfig,
        head: impl Into<Head>,
        seed: u64,
        root: &Path,
    ) -> Result<Self, RenderError> {
        let head = head.into();
        scene.validate_for(&head)?;
        let k = head.intrinsics();
        let background = match &scene.background {
            BackgroundConfig::Room(cfg) => Background::Room(Room::shared(cfg, &scene.light)),
            BackgroundConfig::Image(cfg) => {
                let path = root.join(&cfg.path);
                let img = image::open(&path)
                    .map_err(|source| RenderError::BackdropImage {
                        path: path.clone(),
                        source,
                    })?
                    .to_rgb8();
                let (w, h) = img.dimensions();
                if w.max(h) as usize > MAX_SIDE {
                    return Err(SceneError::field(
                        "scene.background.path",
                        format!(
                            "{} is {w} x {h} pixels, more than {MAX_SIDE} on a side: scale it down",
                            path.display()
                        ),
                    )
                    .into());
                }
                Background::Backdrop(Backdrop::new(
                    Texture::from_image(&img),
                    cfg.hfov_deg.to_radians(),
                ))
            }
            BackgroundConfig::Plain(p) => Background::Plain(pack(p.colour)),
        };
        let props = scene
            .distractors
            .iter()
            .map(|d| match *d {
                Distractor::Sphere(s) => Prop::Sphere {
                    centre: Point3::from(s.position_m),
                    radius: s.radius_m,
                    colour: s.colour,
                },
                Distractor::Box(b) => Prop::Box {
                    centre: Vector3::from(b.position_m),
                    yaw: Rotation3::from_axis_angle(&Vector3::z_axis(), b.yaw_deg.to_radians()),
                    half: Vector3::from(b.size_m) * 0.5,
                    colour: b.colour,
                },
            })
            .collect();
        let (width, height) = (k.width as usize, k.height as usize);
        let bands_per_eye = height.div_ceil(BAND_ROWS);
        let band = Band {
            px: vec![0; width],
            rgb: vec![0; 3 * width],
            acc: vec![0; 3 * width],
            scratch: RowScratch {
                alpha: vec![0.0; width],
                act: Box::default(),
            },
            ..Band::default()
        };
        let mut views = Vec::with_capacity(scene.sensor.blur_samples as usize);
        views.resize_with(scene.sensor.blur_samples as usize, || {
            let v = EyeView {
                objects: Vec::with_capacity(1 + scene.distractors.len()),
                ..EyeView::default()
            };
            [v.clone(), v]
        });
        Ok(Self {
            head,
            width,
            height,
            seed,
            target_radius: scene.target.radius(),
            target_colour: scene.target.colour,
            to_light: -Vector3::from(scene.light.direction).normalize(),
            ambient: scene.light.ambient,
            intensity: scene.light.intensity,
            antialias: scene.antialias,
            props,
            background,
            noise: GaussianNoise::new(scene.sensor.noise_sigma, seed),
            views,
            bands: vec![band; 2 * bands_per_eye],
            pending: None,
            drawn: [vec![0; height], vec![0; height]],
            tile: width.div_ceil(64).max(16),
            jobs: vec![[(0, 0); 2]; height],
            average: Average::new(),
        })
    }

    /// The head this renderer draws for.
    pub fn head(&self) -> &Head {
        &self.head
    }

    /// The cameras' intrinsics at zoom 1.
    pub fn intrinsics(&self) -> &Intrinsics {
        self.head.intrinsics()
    }

    /// Renders the exposure `samples` (one sample: no motion blur; several: their average) into
    /// `out` and returns the target's ground truth. The noise is seeded by (seed, `frame_index`).
    ///
    /// `out` is resized to the rig's image size if needed (the only allocation); its `pose` is
    /// set to the mean pose over the samples, `t_capture_s` is left to the caller. No samples
    /// give a black frame and an empty truth.
    pub fn render(
        &mut self,
        samples: &[ExposureSample],
        frame_index: u64,
        out: &mut StereoFrame,
    ) -> GroundTruth {
        self.pending = None;
        let Some(acc) = self.set_up(samples, out) else {
            return GroundTruth::default();
        };
        self.render_bands(samples.len(), frame_index, out, None);
        self.truth(&acc, samples.len())
    }

    /// Sets up the frame [`Self::render`] would draw and returns the same ground truth, but
    /// draws no pixel yet: [`Self::materialise`] draws the regions asked for, each pixel with
    /// the bits the whole render gives it. The target's rendered coverage (part of the truth)
    /// is found from the objects alone, on the rows the target may cover.
    pub fn prepare(
        &mut self,
        samples: &[ExposureSample],
        frame_index: u64,
        out: &mut StereoFrame,
    ) -> GroundTruth {
        self.pending = None;
        let Some(acc) = self.set_up(samples, out) else {
            return GroundTruth::default();
        };
        let n = samples.len();
        self.coverage_pass(n);
        for d in &mut self.drawn {
            d.fill(0);
        }
        self.pending = Some((n, frame_index));
        self.truth(&acc, n)
    }

    /// Draws the pixels of `left` and `right` (rectangles of the two images, clipped to them)
    /// that the frame set up by [`Self::prepare`] does not have yet; nothing after
    /// [`Self::render`]. Work goes by rows, in tiles of columns; rows are drawn in parallel
    /// when there are many.
    pub fn materialise(&mut self, out: &mut StereoFrame, left: Option<Rect>, right: Option<Rect>) {
        let Some((n, frame_index)) = self.pending else {
            return;
        };
        let (w, h, tile) = (self.width, self.height, self.tile);
        let mut work = 0;
        for row in &mut self.jobs {
            *row = [(0, 0); 2];
        }
        for (e, rect) in [left, right].into_iter().enumerate() {
            let Some(r) = rect else { continue };
            let (x0, x1) = ((r.x as usize).min(w), (r.right() as usize).min(w));
            let (y0, y1) = ((r.y as usize).min(h), (r.bottom() as usize).min(h));
            if x0 >= x1 {
                continue;
            }
            let (t0, t1) = (x0 / tile, x1.div_ceil(tile));
            let want = tile_bits(t0, t1);
            for j in y0..y1 {
                let missing = want & !self.drawn[e][j];
                if missing == 0 {
                    continue;
                }
                // One stretch per row, from the first missing tile to the last (tiles drawn
                // again in between get the same bits).
                let (a, b) = (
                    missing.trailing_zeros() as usize,
                    64 - missing.leading_zeros() as usize,
                );
                let cols = (a * tile, (b * tile).min(w));
                self.jobs[j][e] = cols;
                self.drawn[e][j] |= tile_bits(a, b);
                work += cols.1 - cols.0;
            }
        }
        if work > 0 {
            let jobs = std::mem::take(&mut self.jobs);
            self.render_bands(n, frame_index, out, Some(&jobs));
            self.jobs = jobs;
        }
    }

    /// Draws whatever of the pending frame is not drawn yet (the whole frame's bits).
    pub fn materialise_all(&mut self, out: &mut StereoFrame) {
        let full = Rect::full(self.width as u32, self.height as u32);
        self.materialise(out, Some(full), Some(full));
    }

    /// Sizes `out`, sets its pose and the views of `samples`; returns the analytic truth
    /// accumulated over the samples, or `None` (a black frame) without samples.
    fn set_up(&mut self, samples: &[ExposureSample], out: &mut StereoFrame) -> Option<TruthAcc> {
        let (w, h) = (self.width, self.height);
        out.ensure_size(w as u32, h as u32);
        if samples.is_empty() {
            out.left.fill(0);
            out.right.fill(0);
            return None;
        }
        let n = samples.len();
        if self.views.len() < n {
            self.views.resize_with(n, Default::default);
        }
        self.average.set(n);
        let mean = mean_pose(samples);
        out.pose = mean.left;
        out.eyes = Some(self.head.eyes(&mean));

        let mut t = TruthAcc {
            eyes: [EyeTruthAcc::new(), EyeTruthAcc::new()],
            depth_sum: 0.0,
            disparity_sum: 0.0,
            disparity_ok: true,
        };
        for (k, s) in samples.iter().enumerate() {
            let mut centre_u = [None; 2];
            for (e, eye) in [Eye::Left, Eye::Right].into_iter().enumerate() {
                let truth = self.prepare_view(k, e, eye, s);
                if let Some((c_cam, image)) = truth {
                    let centre = self
                        .head
                        .intrinsics()
                        .project(s.pose.of(eye).zoom, &Point3::from(c_cam));
                    centre_u[e] = centre.map(|p| p.x);
                    t.eyes[e].add(centre, &image, w as f64, h as f64);
                    if e == 0 {
                        t.depth_sum += c_cam.z;
                    }
                } else {
                    t.eyes[e].add(None, &SphereImage::Hidden, w as f64, h as f64);
                }
            }
            match centre_u {
                [Some(l), Some(r)] => t.disparity_sum += l - r,
                _ => t.disparity_ok = false,
            }
        }
        Some(t)
    }

    /// The truth from the analytic part and the bands' coverage sums.
    fn truth(&self, t: &TruthAcc, n: usize) -> GroundTruth {
        let bands_per_eye = self.bands.len() / 2;
        let sum = |bands: &[Band]| {
            bands
                .iter()
                .fold((0.0, 0.0), |(c, o), b| (c + b.coverage, o + b.hidden))
        };
        let (cl, hl) = sum(&self.bands[..bands_per_eye]);
        let (cr, hr) = sum(&self.bands[bands_per_eye..]);
        let nf = n as f64;
        let depth = t.depth_sum / nf;
        GroundTruth {
            left: t.eyes[0].finish(cl, hl),
            right: t.eyes[1].finish(cr, hr),
            disparity_px: t.disparity_ok.then_some(t.disparity_sum / nf),
            depth_m: depth.is_finite().then_some(depth),
        }
    }

    /// The bands' target coverage as [`Self::render_bands`] sums it, from the objects alone:
    /// only rows inside the target's box (in some sample) can add anything but `+0.0`, and the
    /// sums run in the same order, so they are the same bits.
    fn coverage_pass(&mut self, n: usize) {
        let bands_per_eye = self.bands.len() / 2;
        let ctx = BandContext {
            views: &self.views[..n],
            background: &self.background,
            noise: &self.noise,
            antialias: self.antialias,
            keys: [0; 2],
            average: &self.average,
        };
        for e in 0..2 {
            let (mut y0, mut y1) = (usize::MAX, 0);
            for v in &self.views[..n] {
                for o in v[e].objects.iter().filter(|o| o.is_target) {
                    y0 = y0.min(o.bbox.y0);
                    y1 = y1.max(o.bbox.y1);
                }
            }
            let bands = &mut self.bands[e * bands_per_eye..(e + 1) * bands_per_eye];
            for band in bands.iter_mut() {
                band.coverage = 0.0;
                band.hidden = 0.0;
            }
            for j in y0..y1.min(self.height) {
                ctx.coverage_row(e, j, &mut bands[j / BAND_ROWS]);
            }
        }
    }

    /// Sets up view `(k, e)`; returns the target centre (camera frame) and silhouette when the
    /// target is valid.
    fn prepare_view(
        &mut self,
        k: usize,
        e: usize,
        eye: Eye,
        s: &ExposureSample,
    ) -> Option<(Vector3<f64>, SphereImage)> {
        let intr = *self.head.intrinsics();
        let view = &mut self.views[k][e];
        view.objects.clear();
        let p = s.pose.of(eye);
        view.valid = p.zoom > 0.0 && [p.pan, p.tilt, p.zoom].iter().all(|x| x.is_finite());
        if !view.valid {
            return None;
        }
        let pose = self.head.eye(&s.pose, eye);
        let r = pose.camera_to_world;
        let f = intr.focal_px(pose.zoom);
        view.bu = r * Vector3::x() / f;
        view.bv = r * Vector3::y() / f;
        view.a = r * Vector3::z() - view.bu * intr.cx - view.bv * intr.cy;
        view.centre = pose.centre.coords;
        view.pin = Some(Pinhole {
            inv_f: (1.0 / f) as f32,
            cx: intr.cx as f32,
            cy: intr.cy as f32,
        });
        let geom = ViewGeom {
            width: self.width,
            height: self.height,
            f,
            cx: intr.cx,
            cy: intr.cy,
        };
        let world_to_cam = r.inverse();
        let light = CamLight {
            to_light: world_to_cam * self.to_light,
            ambient: self.ambient,
            intensity: self.intensity,
        };
        let to_cam = |q: &Point3<f64>| world_to_cam * (q.coords - view.centre);
        for prop in &self.props {
            let o = match prop {
                Prop::Sphere {
                    centre,
                    radius,
                    colour,
                } => {
                    let c = to_cam(centre);
                    let img = SphereImage::new(&c, *radius, f, intr.cx, intr.cy);
                    ViewObject::sphere(&geom, &img, &c, *radius, *colour, &light, false)
                }
                Prop::Box {
                    centre,
                    yaw,
                    half,
                    colour,
                } => ViewObject::upright_box(
                    &geom,
                    &view.centre,
                    &r,
                    centre,
                    yaw,
                    half,
                    *colour,
                    &light,
                ),
            };
            view.objects.extend(o);
        }
        if !s.object.iter().all(|x| x.is_finite()) {
            return None;
        }
        let c = to_cam(&s.object);
        let img = SphereImage::new(&c, self.target_radius, f, intr.cx, intr.cy);
        view.objects.extend(ViewObject::sphere(
            &geom,
            &img,
            &c,
            self.target_radius,
            self.target_colour,
            &light,
            true,
        ));
        Some((c, img))
    }

    /// Renders both images from the prepared views `0..n`, in parallel over bands of rows:
    /// every row whole, or the columns `jobs` gives per row and eye (rows without any are
    /// skipped; a few rows are drawn on this thread).
    fn render_bands(&mut self, n: usize, frame_index: u64, out: &mut StereoFrame, jobs: Jobs) {
        let w = self.width;
        let chunk = BAND_ROWS * w * 3;
        let bands_per_eye = self.bands.len() / 2;
        let (bl, br) = self.bands.split_at_mut(bands_per_eye);
        let ctx = BandContext {
            views: &self.views[..n],
            background: &self.background,
            noise: &self.noise,
            antialias: self.antialias,
            keys: [
                GaussianNoise::frame_key(self.seed, frame_index, 0),
                GaussianNoise::frame_key(self.seed, frame_index, 1),
            ],
            average: &self.average,
        };
        let work = |b: usize, lp: &mut [u8], lb: &mut Band, rp: &mut [u8], rb: &mut Band| {
            let rows = lp.chunks_exact_mut(3 * w).zip(rp.chunks_exact_mut(3 * w));
            for band in [&mut *lb, &mut *rb] {
                band.coverage = 0.0;
                band.hidden = 0.0;
            }
            for (r, (left_row, right_row)) in rows.enumerate() {
                let j = b * BAND_ROWS + r;
                let [cl, cr] = jobs.map_or([(0, w); 2], |jobs| jobs[j]);
                if cl.0 < cl.1 {
                    ctx.render_row(0, j, left_row, lb, cl);
                }
                if cr.0 < cr.1 {
                    ctx.render_row(1, j, right_row, rb, cr);
                }
            }
        };
        let busy = |b: &usize| {
            jobs.is_none_or(|jobs| {
                jobs[b * BAND_ROWS..((b + 1) * BAND_ROWS).min(jobs.len())]
                    .iter()
                    .any(|[l, r]| l.0 < l.1 || r.0 < r.1)
            })
        };
        let pixels: usize = jobs.map_or(usize::MAX, |jobs| {
            jobs.iter().map(|[l, r]| (l.1 - l.0) + (r.1 - r.0)).sum()
        });
        // A pool thread hands work to the others cheaply (they steal it from its queue); any
        // other caller would sleep while the pool wakes up for it.
        let least = if rayon::current_thread_index().is_some() {
            POOL_PARALLEL_SAMPLES
        } else {
            PARALLEL_SAMPLES
        };
        if pixels.saturating_mul(n) < least {
            let left = out.left.chunks_mut(chunk).zip(bl.iter_mut());
            let right = out.right.chunks_mut(chunk).zip(br.iter_mut());
            for (b, ((lp, lb), (rp, rb))) in left.zip(right).enumerate().filter(|(b, _)| busy(b)) {
                work(b, lp, lb, rp, rb);
            }
            return;
        }
        // Both eyes' bands of the same rows in one work item, row after row: the two rows read
        // nearly the same texels, so the second finds them in cache. Only the bands from the
        // first with work to the last are shared out, one job each, so that a region in a few
        // bands still splits evenly (and without a list: drawing allocates nothing).
        let first = (0..bl.len()).find(busy).unwrap_or(bl.len());
        let end = (first..bl.len()).rev().find(busy).map_or(first, |b| b + 1);
        let left = out.left.par_chunks_mut(chunk).zip(bl.par_iter_mut());
        let right = out.right.par_chunks_mut(chunk).zip(br.par_iter_mut());
        left.zip(right)
            .enumerate()
            .skip(first)
            .take(end - first)
            .with_max_len(1)
            .filter(|(b, _)| busy(b))
            .for_each(|(b, ((lp, lb), (rp, rb)))| work(b, lp, lb, rp, rb));
    }
}

/// Fewer pixel samples than this to draw (pixels times exposure samples) are drawn on the
/// calling thread when it is not one of the pool's: it sleeps while the pool wakes up, which
/// costs more than the work saves. Measured on the 60 s rendered scenarios (BENCHMARKS.md): ~26 K
/// samples a frame gain nothing from two threads, ~96 K gain about a sixth of the run.
const PARALLEL_SAMPLES: usize = 64 * 1024;

/// The same for a caller that is a pool thread (the `avsim` command's main thread is one): it
/// works on while the others wake (~30 us) and steal part of the bands.
const POOL_PARALLEL_SAMPLES: usize = 16 * 1024;

/// Bits `a..b` of a row's tile mask.
fn tile_bits(a: usize, b: usize) -> u64 {
    let upto = |k: usize| if k >= 64 { u64::MAX } else { (1u64 << k) - 1 };
    upto(b) & !upto(a)
}

/// The analytic part of the ground truth, summed over the exposure samples.
struct TruthAcc {
    eyes: [EyeTruthAcc; 2],
    depth_sum: f64,
    disparity_sum: f64,
    disparity_ok: bool,
}

/// Read-only state shared by the band workers.
struct BandContext<'a> {
    views: &'a [[EyeView; 2]],
    background: &'a Background,
    noise: &'a GaussianNoise,
    antialias: bool,
    keys: [u64; 2],
    /// [`Average::of`] for the number of views.
    average: &'a Average,
}

/// Most exposure samples' channel sum (64 x 255) fits below this.
const SUMS: usize = 1 << 14;

/// The exposure average of a channel, `(sum as f32 * (1 / n) + 0.5) as u8`, for every sum:
/// one look-up per channel instead of a conversion to float and back (the same bits: the
/// table holds what that expression gives).
#[derive(Debug, Clone)]
struct Average {
    n: usize,
    of: Box<[u8; SUMS]>,
}

impl Average {
    fn new() -> Self {
        Self {
            n: 0,
            of: Box::new([0; SUMS]),
        }
    }

    /// For `n` a power of two (up to the scene's 64 samples), the table as integer steps:
    /// `(sum + half) >> shift` is `(sum as f32 * (1 / n) + 0.5) as u8`, since `1 / n` and the
    /// sum's multiple of it are exact in `f32` and the cast truncates.
    fn by_shift(n: usize) -> Option<(u16, u32)> {
        (n.is_power_of_two() && n * 255 < SUMS).then(|| ((n / 2) as u16, n.trailing_zeros()))
    }

    /// Makes the table the one of `n` samples (up to the scene's 64; beyond, the table stays
    /// another `n`'s and the average is computed).
    fn set(&mut self, n: usize) {
        if self.n == n || n == 0 || n * 255 >= SUMS {
            return;
        }
        let inv = 1.0 / n as f32;
        for (a, o) in self.of.iter_mut().enumerate().take(n * 255 + 1) {
            *o = round_u8(a as f32 * inv);
        }
        self.n = n;
    }
}

impl BandContext<'_> {
    /// Columns `cols.0..cols.1` of row `j` of eye `eye` into `out_row` (RGB, the whole row),
    /// with `band`'s scratch; adds the target's coverage on the columns shaded to the band's.
    fn render_row(
        &self,
        eye: usize,
        j: usize,
        out_row: &mut [u8],
        band: &mut Band,
        cols: (usize, usize),
    ) {
        let (a, b) = cols;
        let n = self.views.len();
        if n == 1 {
            let view = &self.views[0][eye];
            let (cov, hid) = self.shade_row(view, j, &mut band.px, &mut band.scratch, cols, false);
            band.coverage += cov;
            band.hidden += hid;
            expand(&band.px[a..b], &mut out_row[3 * a..3 * b]);
        } else {
            let (rgb, acc) = (&mut band.rgb[3 * a..3 * b], &mut band.acc[3 * a..3 * b]);
            for (k, views) in self.views.iter().enumerate() {
                let (px, scratch) = (&mut band.px, &mut band.scratch);
                let (cov, hid) = self.shade_row(&views[eye], j, px, scratch, cols, false);
                band.coverage += cov / n as f64;
                band.hidden += hid / n as f64;
                expand(&band.px[a..b], rgb);
                if k == 0 {
                    for (a, &c) in acc.iter_mut().zip(rgb.iter()) {
                        *a = c as u16;
                    }
                } else {
                    for (a, &c) in acc.iter_mut().zip(rgb.iter()) {
                        *a += c as u16;
                    }
                }
            }
            let out = out_row[3 * a..3 * b].iter_mut().zip(acc.iter());
            if let Some((half, shift)) = Average::by_shift(n) {
                // The table's values, in a loop that vectorises.
                for (o, &a) in out {
                    *o = ((a + half) >> shift) as u8;
                }
            } else if self.average.n == n {
                let average = &self.average.of;
                for (o, &a) in out {
                    *o = average[a as usize & (SUMS - 1)];
                }
            } else {
                let inv = 1.0 / n as f32;
                for (o, &a) in out {
                    *o = round_u8(a as f32 * inv);
                }
            }
        }
        if self.noise.enabled() {
            self.noise
                .add_to_cols(self.keys[eye], j as u64, out_row, 3 * a, 3 * b);
        }
    }

    /// The target's coverage of row `j` of eye `eye` added to `band`'s exactly as
    /// [`Self::render_row`] of the whole row adds it, without drawing (objects only).
    /// Only the target's columns are shaded: coverage is added nowhere else, and a stretch
    /// where the target is alone is its whole extent, so the sums are the whole row's.
    fn coverage_row(&self, eye: usize, j: usize, band: &mut Band) {
        let n = self.views.len();
        for views in self.views {
            let view = &views[eye];
            let Some(t) = view.objects.iter().find(|o| o.is_target) else {
                // Nothing to add (the whole row would add +0.0).
                continue;
            };
            let cols = (t.bbox.x0, t.bbox.x1);
            let (px, scratch) = (&mut band.px, &mut band.scratch);
            let (cov, hid) = self.shade_row(view, j, px, scratch, cols, true);
            if n == 1 {
                band.coverage += cov;
                band.hidden += hid;
            } else {
                band.coverage += cov / n as f64;
                band.hidden += hid / n as f64;
            }
        }
    }

    /// One row of one view into `px`, at least its columns `cols.0..cols.1`; returns the
    /// target's coverage and hidden coverage on the columns shaded (the whole row's when
    /// `cols` is all of it). With `coverage_only`, only those sums are made: no background, no
    /// object alone but the target, and that one not shaded (`px` is left undefined). `scratch`
    /// is of one row.
    fn shade_row(
        &self,
        view: &EyeView,
        j: usize,
        px: &mut [u32],
        scratch: &mut RowScratch,
        cols: (usize, usize),
        coverage_only: bool,
    ) -> (f64, f64) {
        let (Some(pin), true) = (view.pin, view.valid) else {
            px.fill(0);
            return (0.0, 0.0);
        };
        let v = j as f64 + 0.5;
        let rays = RowRays {
            centre: view.centre,
            e: view.a + view.bv * v,
            bu: view.bu,
            bv: view.bv,
        };
        if !coverage_only {
            self.background.shade_row(&rays, px, cols);
        }

        let RowScratch { alpha, act } = scratch;
        if !self.row_objects(view, j, px.len(), act) {
            return (0.0, 0.0);
        }
        let (active, rows) = (&act.index[..act.n], &act.rows[..act.n]);
        let spans = &act.stretches[..act.n_stretches];
        let (mut coverage, mut hidden) = (0f64, 0f64);
        let vf = v as f32;
        let mut general = [(0usize, 0usize); MAX_OBJECTS];
        let mut n_general = 0;
        for &(a, b) in spans {
            // A stretch with one object is blended in one vectorised pass.
            let mut inside = rows
                .iter()
                .enumerate()
                .filter(|(_, r)| r.extent.0 < b && a < r.extent.1);
            // (Decided on the whole stretch, then cut to `cols`: the same path as whole rows.)
            let (a, b) = (a.max(cols.0), b.min(cols.1));
            if let (Some((q, &row)), None) = (inside.next(), inside.next()) {
                if a >= b {
                    continue;
                }
                let o = &view.objects[active[q]];
                let span = BlendSpan {
                    i0: a,
                    v: vf,
                    pin,
                    antialias: self.antialias,
                    row,
                };
                if coverage_only {
                    if o.is_target {
                        coverage += o
                            .coverage_alone(&span, b - a, alpha)
                            .unwrap_or_else(|| o.blend_alone(&span, &mut px[a..b], alpha));
                    }
                    continue;
                }
                let c = o.blend_alone(&span, &mut px[a..b], alpha);
                if o.is_target {
                    coverage += c;
                }
                continue;
            }
            if a < b {
                general[n_general] = (a, b);
                n_general += 1;
            }
        }
        let objects = RowObjects {
            view,
            active,
            rows,
            v: vf,
            pin,
        };
        let sums = (&mut coverage, &mut hidden);
        self.blend_overlaps(&objects, &general[..n_general], px, sums);
        (coverage, hidden)
    }

    /// The objects whose box meets row `j` of `view` with something to show there, and the
    /// union of their column ranges as disjoint stretches sorted by start (pixels between
    /// objects cost nothing), into `act`; `false` when there are none. (Filled in place: the
    /// arrays are a few KiB, too much to build and move per row.)
    fn row_objects(&self, view: &EyeView, j: usize, width: usize, act: &mut ActiveObjects) -> bool {
        act.n = 0;
        act.n_stretches = 0;
        for (k, o) in view.objects.iter().enumerate() {
            if o.bbox.y0 <= j && j < o.bbox.y1 && act.n < MAX_OBJECTS {
                let row = o.row_spans(j, width, self.antialias);
                if row.extent.0 < row.extent.1 {
                    act.index[act.n] = k;
                    act.rows[act.n] = row;
                    act.stretches[act.n] = row.extent;
                    act.n += 1;
                }
            }
        }
        if act.n == 0 {
            return false;
        }
        // Sorted extents merged in place (the write index never passes the read index).
        let spans = &mut act.stretches[..act.n];
        spans.sort_unstable();
        let mut n_merged = 0;
        for k in 0..spans.len() {
            let span = spans[k];
            if n_merged > 0 && span.0 <= spans[n_merged - 1].1 {
                spans[n_merged - 1].1 = spans[n_merged - 1].1.max(span.1);
            } else {
                spans[n_merged] = span;
                n_merged += 1;
            }
        }
        act.n_stretches = n_merged;
        true
    }

    /// The stretches where objects overlap, pixel by pixel: every object's hit, nearest first,
    /// composited over the background; adds the target's coverage and its hidden part to
    /// `sums` pixel after pixel (in the order the whole row adds them).
    fn blend_overlaps(
        &self,
        o: &RowObjects<'_>,
        stretches: &[(usize, usize)],
        px: &mut [u32],
        sums: (&mut f64, &mut f64),
    ) {
        let (coverage, hidden) = sums;
        let (view, active, rows, vf, pin) = (o.view, o.active, o.rows, o.v, o.pin);
        let mut hits = [Hit::default(); MAX_OBJECTS];
        let columns = stretches.iter().flat_map(|&(a, b)| a..b);
        for i in columns {
            let p = &mut px[i];
            let u = i as f32 + 0.5;
            let mut nh = 0;
            for (&k, row) in active.iter().zip(rows) {
                let o = &view.objects[k];
                if row.extent.0 <= i && i < row.extent.1 {
                    if let Some(h) = o.hit(i, u, vf, row, &pin, self.antialias) {
                        // Insertion by depth, nearest first.
                        let mut q = nh;
                        while q > 0 && hits[q - 1].z > h.z {
                            hits[q] = hits[q - 1];
                            q -= 1;
                        }
                        hits[q] = h;
                        nh += 1;
                    }
                }
            }
            if nh == 0 {
                continue;
            }
            let (mut t, mut c) = (1f32, [0f32; 3]);
            for h in &hits[..nh] {
                for (c, hc) in c.iter_mut().zip(h.colour) {
                    *c += t * h.alpha * hc;
                }
                if h.is_target {
                    *coverage += h.alpha as f64;
                    *hidden += (h.alpha * (1.0 - t)) as f64;
                }
                t *= 1.0 - h.alpha;
            }
            let bg = unpack(*p);
            let mix = |k: usize| round_u8(c[k] + t * bg[k]);
            *p = pack([mix(0), mix(1), mix(2)]);
        }
    }
}

/// The objects meeting one row (see [`BandContext::row_objects`]).
#[derive(Debug, Clone)]
struct ActiveObjects {
    index: [usize; MAX_OBJECTS],
    rows: [RowSpans; MAX_OBJECTS],
    n: usize,
    stretches: [(usize, usize); MAX_OBJECTS],
    n_stretches: usize,
}

impl Default for ActiveObjects {
    fn default() -> Self {
        Self {
            index: [0; MAX_OBJECTS],
            rows: [RowSpans::default(); MAX_OBJECTS],
            n: 0,
            stretches: [(0, 0); MAX_OBJECTS],
            n_stretches: 0,
        }
    }
}

/// Scratch of one row being shaded.
#[derive(Debug, Clone, Default)]
struct RowScratch {
    /// Per-pixel coverage of a sphere blended alone.
    alpha: Vec<f32>,
    /// The objects meeting the row.
    act: Box<ActiveObjects>,
}

/// The objects that meet one row of one view: indices into the view's objects and their spans.
struct RowObjects<'a> {
    view: &'a EyeView,
    active: &'a [usize],
    rows: &'a [RowSpans],
    v: f32,
    pin: Pinhole,
}

/// Packed texels to interleaved 8-bit RGB.
fn expand(px: &[u32], out: &mut [u8]) {
    expand_with(SimdLevel::best(), px, out);
}

/// [`expand`] compiled for `level` (the same bytes on every level). Panics if the level is not
/// available here.
pub(crate) fn expand_with(level: SimdLevel, px: &[u32], out: &mut [u8]) {
    let n = px.len().min(out.len() / 3);
    let (px, out) = (&px[..n], &mut out[..3 * n]);
    let done = match level.twin() {
        Twin::Scalar => 0,
        #[cfg(all(target_arch = "x86_64", avx512_twins))]
        // SAFETY: `twin` checked that the level is available: the CPU has AVX-512 VBMI (and
        // so F and BW).
        Twin::Avx512 if level >= SimdLevel::Avx512Vbmi => unsafe { expand_avx512(px, out) },
        // The AVX2 twin serves AVX-512 without VBMI.
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above, AVX2.
        _ => unsafe { expand_avx2(px, out) },
    };
    expand_scalar(&px[done..], &mut out[3 * done..]);
}

/// Compares [`expand_with`] at `level` with the scalar twin, byte for byte, on seeded random
/// texels: every length up to 80 (each remainder modulo 8 and 16), longer rows, and output
/// buffers longer than needed (left as they were past the texels) or shorter (fewer texels).
/// Returns how many it compared, or the first mismatch.
pub(crate) fn check_expand_kernel(level: SimdLevel) -> Result<usize, String> {
    let mut rng = Rng::new(3);
    let lengths: Vec<usize> = (0..=80).chain([640, 1279, 1920]).collect();
    let mut cases = 0;
    for n in lengths {
        for extra in [0isize, 1, 2, 3, 5, 47, -1, -3] {
            let px: Vec<u32> = (0..n).map(|_| rng.next_u64() as u32).collect();
            let len = (3 * n as isize + extra).max(0) as usize;
            let fill = rng.next_u64() as u8;
            let (mut want, mut got) = (vec![fill; len], vec![fill; len]);
            expand_with(SimdLevel::Scalar, &px, &mut want);
            expand_with(level, &px, &mut got);
            if got != want {
                return Err(format!(
                    "texel expand, {n} texels into {len} bytes, {level:?}: differs from scalar"
                ));
            }
            cases += 1;
        }
    }
    Ok(cases)
}

/// [`expand`] of the first `16 * (px.len() / 16)` texels, sixteen at once; returns how many.
#[cfg(all(target_arch = "x86_64", avx512_twins))]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
unsafe fn expand_avx512(px: &[u32], out: &mut [u8]) -> usize {
    use std::arch::x86_64::*;
    assert!(out.len() >= 3 * px.len());
    let full = px.len() / 16 * 16;
    // Byte `3 k + c` of the output is byte `4 k + c` of the input (a constant: built per call,
    // the table cost more than the expansion of a short span).
    const IDX: [u8; 64] = {
        let mut idx = [0u8; 64];
        let mut j = 0;
        while j < 48 {
            idx[j] = (4 * (j / 3) + j % 3) as u8;
            j += 1;
        }
        idx
    };
    // SAFETY: `IDX` holds 64 bytes.
    let idx = unsafe { _mm512_loadu_si512(IDX.as_ptr() as *const _) };
    for k in (0..full).step_by(16) {
        // SAFETY: `k + 16 <= px.len()` and `3 k + 48 <= out.len()` (asserted). Every group but
        // the last stores 64 bytes (a masked store is slower): the 16 past its own 48 are the
        // next group's, which rewrites them, and inside `out`, which holds that group. The
        // last group stores only the 48 bytes its mask selects.
        unsafe {
            let v = _mm512_loadu_si512(px.as_ptr().add(k) as *const _);
            let rgb = _mm512_permutexvar_epi8(idx, v);
            let o = out.as_mut_ptr().add(3 * k);
            if k + 16 < full {
                _mm512_storeu_si512(o as *mut _, rgb);
            } else {
                _mm512_mask_storeu_epi8(o as *mut i8, (1 << 48) - 1, rgb);
            }
        }
    }
    full
}

/// [`expand`] eight texels at a time while a 16-byte store past them stays inside `out`;
/// returns how many texels it wrote.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn expand_avx2(px: &[u32], out: &mut [u8]) -> usize {
    use std::arch::x86_64::*;
    assert!(out.len() >= 3 * px.len());
    // Within each 128-bit half: the four texels' 12 RGB bytes first.
    let shuf = _mm256_setr_epi8(
        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, 0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13,
        14, -1, -1, -1, -1,
    );
    let mut k = 0;
    while k + 8 <= px.len() && 3 * k + 28 <= out.len() {
        // SAFETY: `k + 8 <= px.len()`, `3 k + 28 <= out.len()`; the 4 bytes written past the
        // 24 of these texels are rewritten by the next group or by the scalar tail.
        unsafe {
            let v = _mm256_loadu_si256(px.as_ptr().add(k) as *const __m256i);
            let s = _mm256_shuffle_epi8(v, shuf);
            let o = out.as_mut_ptr().add(3 * k);
            _mm_storeu_si128(o as *mut __m128i, _mm256_castsi256_si128(s));
            _mm_storeu_si128(o.add(12) as *mut __m128i, _mm256_extracti128_si256::<1>(s));
        }
        k += 8;
    }
    k
}

fn expand_scalar(px: &[u32], out: &mut [u8]) {
    for (o, &p) in out.chunks_exact_mut(3).zip(px) {
        o[0] = p as u8;
        o[1] = (p >> 8) as u8;
        o[2] = (p >> 16) as u8;
    }
}

/// Each camera's axes averaged over the exposure samples.
/// The mean of an exposure's poses: the pose a blurred frame's cameras are taken to be at.
pub fn mean_pose(samples: &[ExposureSample]) -> PairPose {
    let n = samples.len() as f64;
    let mean = |eye: Eye| {
        let sum = samples.iter().fold((0.0, 0.0, 0.0), |(p, t, z), s| {
            let q = s.pose.of(eye);
            (p + q.pan, t + q.tilt, z + q.zoom)
        });
        HeadPose {
            pan: sum.0 / n,
            tilt: sum.1 / n,
            zoom: sum.2 / n,
        }
    };
    PairPose {
        left: mean(Eye::Left),
        right: mean(Eye::Right),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_by_shift_are_the_table_s() {
        let mut average = Average::new();
        for n in [1, 2, 4, 8, 16, 32, 64] {
            average.set(n);
            let (half, shift) = Average::by_shift(n).unwrap();
            for sum in 0..=(n * 255) as u16 {
                assert_eq!(
                    (sum + half) >> shift,
                    u16::from(average.of[sum as usize]),
                    "{n} {sum}"
                );
            }
        }
        assert_eq!(Average::by_shift(3), None);
        assert_eq!(Average::by_shift(128), None);
    }

    #[test]
    fn vector_and_scalar_expand_agree() {
        for n in [0, 1, 7, 8, 9, 15, 16, 17, 33, 640] {
            let px: Vec<u32> = (0..n as u32).map(|k| k.wrapping_mul(0x9e37_79b9)).collect();
            let (mut a, mut b) = (vec![7u8; 3 * n], vec![7u8; 3 * n]);
            expand(&px, &mut a);
            expand_scalar(&px, &mut b);
            assert_eq!(a, b, "{n}");
        }
        for level in SimdLevel::available() {
            let cases = check_expand_kernel(level).unwrap_or_else(|e| panic!("{e}"));
            assert!(cases > 600, "{level:?}");
        }
    }
}
