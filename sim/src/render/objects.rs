//! Objects as one camera sees them: projected once per view, then evaluated per pixel inside
//! their bounding box only.
//!
//! Both kinds give analytic edge coverage: a sphere through its silhouette conic
//! ([`super::conic`]), a box face as a convex polygon whose coverage is `0.5 + ` the signed
//! distance (pixels) to its nearest edge. A box face is flat and the light directional, so each
//! face has one colour.

use super::conic::{Coverage, SphereImage};
use super::simd::{in_blocks, Rng, SimdLevel, Twin};
use super::texture::{pack, round_u8, unpack};
use nalgebra::{Point2, Rotation3, Vector3};

/// Depth of the near clipping plane, metres (boxes only; spheres need none).
const Z_NEAR: f64 = 1e-3;

/// Half-open pixel rectangle, already clipped to the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct PixelBox {
    pub(crate) x0: usize,
    pub(crate) x1: usize,
    pub(crate) y0: usize,
    pub(crate) y1: usize,
}

impl PixelBox {
    /// Pixels whose centre may lie within `margin` of `[u0, u1] x [v0, v1]`, clipped to
    /// `width x height`; non-finite input gives the whole image.
    fn around(
        u0: f64,
        u1: f64,
        v0: f64,
        v1: f64,
        margin: f64,
        width: usize,
        height: usize,
    ) -> Self {
        let clip = |a: f64, n: usize| -> usize {
            if a.is_nan() {
                0
            } else {
                a.clamp(0.0, n as f64) as usize
            }
        };
        let (lo_u, hi_u, lo_v, hi_v) = if [u0, u1, v0, v1].iter().all(|x| x.is_finite()) {
            (u0 - margin, u1 + margin, v0 - margin, v1 + margin)
        } else {
            (0.0, width as f64, 0.0, height as f64)
        };
        Self {
            x0: clip((lo_u - 0.5).floor(), width),
            x1: clip((hi_u - 0.5).floor() + 1.0, width),
            y0: clip((lo_v - 0.5).floor(), height),
            y1: clip((hi_v - 0.5).floor() + 1.0, height),
        }
    }

    fn whole(width: usize, height: usize) -> Self {
        Self {
            x0: 0,
            x1: width,
            y0: 0,
            y1: height,
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }
}

/// Pinhole of one view in `f32`, for per-pixel rays `((u - cx) / f, (v - cy) / f, 1)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pinhole {
    pub(crate) inv_f: f32,
    pub(crate) cx: f32,
    pub(crate) cy: f32,
}

/// Light in the camera frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CamLight {
    /// Unit vector toward the light.
    pub(crate) to_light: Vector3<f64>,
    pub(crate) ambient: f64,
    pub(crate) intensity: f64,
}

/// What a pixel sees of one object.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Hit {
    /// Depth along the optical axis, metres.
    pub(crate) z: f32,
    /// Covered fraction of the pixel.
    pub(crate) alpha: f32,
    pub(crate) colour: [f32; 3],
    pub(crate) is_target: bool,
}

#[derive(Debug, Clone, Copy)]
struct SphereView {
    coverage: Coverage,
    c: [f32; 3],
    /// `|c|^2 - r^2`.
    k: f32,
    inv_r: f32,
    albedo: [f32; 3],
    to_light: [f32; 3],
    ambient: f32,
    intensity: f32,
}

const MAX_POLY: usize = 5;

#[derive(Debug, Clone, Copy, Default)]
struct Face {
    /// Edge lines `a u + b v + c`: signed distance in pixels, positive inside.
    edges: [[f32; 3]; MAX_POLY],
    n_edges: usize,
    colour: [f32; 3],
    /// `1 / z = p0 u + p1 v + p2` on the face plane.
    inv_z: [f32; 3],
}

#[derive(Debug, Clone, Copy)]
struct BoxView {
    faces: [Face; 3],
    n_faces: usize,
}

#[derive(Debug, Clone, Copy)]
enum Shape {
    Sphere(SphereView),
    Box(BoxView),
}

/// One object projected into one view.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ViewObject {
    pub(crate) bbox: PixelBox,
    pub(crate) is_target: bool,
    shape: Shape,
}

/// Image size and pinhole of a view, shared by all projections.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ViewGeom {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) f: f64,
    pub(crate) cx: f64,
    pub(crate) cy: f64,
}

impl ViewGeom {
    fn project(&self, p: &Vector3<f64>) -> Point2<f64> {
        Point2::new(self.cx + self.f * p.x / p.z, self.cy + self.f * p.y / p.z)
    }
}

fn f3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn lit(albedo: [u8; 3], shade: f64) -> [f32; 3] {
    albedo.map(|a| (a as f64 * shade) as f32)
}

impl ViewObject {
    /// A sphere with centre `c` in the camera frame; `None` when nothing of it can be seen.
    /// `image` is its silhouette, `SphereImage::new(c, r, ..)` for this view.
    pub(crate) fn sphere(
        geom: &ViewGeom,
        image: &SphereImage,
        c: &Vector3<f64>,
        r: f64,
        albedo: [u8; 3],
        light: &CamLight,
        is_target: bool,
    ) -> Option<Self> {
        let (coverage, bbox) = match *image {
            SphereImage::Hidden => return None,
            SphereImage::Ellipse { ellipse, coverage } => {
                let [hx, hy] = ellipse.half_extent;
                let (u, v) = (ellipse.centre.x, ellipse.centre.y);
                let b =
                    PixelBox::around(u - hx, u + hx, v - hy, v + hy, 1.0, geom.width, geom.height);
                (coverage, b)
            }
            SphereImage::Unbounded { coverage } => {
                (coverage, PixelBox::whole(geom.width, geom.height))
            }
        };
        if bbox.is_empty() {
            return None;
        }
        Some(Self {
            bbox,
            is_target,
            shape: Shape::Sphere(SphereView {
                coverage,
                c: f3(c),
                k: (c.norm_squared() - r * r) as f32,
                inv_r: (1.0 / r) as f32,
                albedo: albedo.map(|a| a as f32),
                to_light: f3(&light.to_light),
                ambient: light.ambient as f32,
                intensity: light.intensity as f32,
            }),
        })
    }

    /// An upright box: `centre` and rotation `yaw` (box to world), half sizes `half`, seen from a
    /// camera at `eye` with rotation `cam_to_world`; `None` when no face can be seen.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn upright_box(
        geom: &ViewGeom,
        eye: &Vector3<f64>,
        cam_to_world: &Rotation3<f64>,
        centre: &Vector3<f64>,
        yaw: &Rotation3<f64>,
        half: &Vector3<f64>,
        albedo: [u8; 3],
        light: &CamLight,
    ) -> Option<Self> {
        let world_to_cam = cam_to_world.inverse();
        let to_cam = |p: Vector3<f64>| world_to_cam * (p - eye);
        let mut faces = [Face::default(); 3];
        let mut n_faces = 0;
        let (mut lo, mut hi) = (
            Point2::new(f64::MAX, f64::MAX),
            Point2::new(f64::MIN, f64::MIN),
        );
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let n_box = Vector3::ith(axis, sign);
                let n = yaw * n_box;
                let face_centre = centre + n * half[axis];
                if n.dot(&(eye - face_centre)) <= 0.0 || n_faces == 3 {
                    continue;
                }
                // The face's corners, in order around it, in the camera frame.
                let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                let mut poly = [Vector3::zeros(); 8];
                for (k, (s1, s2)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .into_iter()
                    .enumerate()
                {
                    let mut q = n_box * half[axis];
                    q[a1] = s1 * half[a1];
                    q[a2] = s2 * half[a2];
                    poly[k] = to_cam(centre + yaw * q);
                }
                let (clipped, m) = clip_near(&poly[..4]);
                if m < 3 {
                    continue;
                }
                let mut px = [Point2::origin(); MAX_POLY];
                for k in 0..m {
                    px[k] = geom.project(&clipped[k]);
                    lo = lo.inf(&px[k]);
                    hi = hi.sup(&px[k]);
                }
                let Some(mut face) = polygon(&px[..m]) else {
                    continue;
                };
                let n_cam = world_to_cam * n;
                let shade = light.ambient + light.intensity * n_cam.dot(&light.to_light).max(0.0);
                face.colour = lit(albedo, shade);
                // Plane n.X = d in the camera frame; X = z ((u - cx) / f, (v - cy) / f, 1).
                let d = n_cam.dot(&clipped[0]);
                let (fx, fy) = (n_cam.x / geom.f, n_cam.y / geom.f);
                face.inv_z = [
                    (fx / d) as f32,
                    (fy / d) as f32,
                    ((n_cam.z - fx * geom.cx - fy * geom.cy) / d) as f32,
                ];
                faces[n_faces] = face;
                n_faces += 1;
            }
        }
        if n_faces == 0 {
            return None;
        }
        let bbox = PixelBox::around(lo.x, hi.x, lo.y, hi.y, 1.0, geom.width, geom.height);
        if bbox.is_empty() {
            return None;
        }
        Some(Self {
            bbox,
            is_target: false,
            shape: Shape::Box(BoxView { faces, n_faces }),
        })
    }

    /// Where this object can cover pixels of row `j` (centre `v = j + 0.5`), to skip the edge
    /// tests inside box faces and the pixels beside them.
    pub(crate) fn row_spans(&self, j: usize, width: usize, antialias: bool) -> RowSpans {
        let mut r = RowSpans {
            extent: (self.bbox.x0, self.bbox.x1),
            ..RowSpans::default()
        };
        let Shape::Box(b) = &self.shape else {
            return r;
        };
        let v = j as f64 + 0.5;
        let (any_margin, full_margin) = if antialias {
            (-0.5, 0.5)
        } else {
            (0.0, f64::INFINITY)
        };
        let (mut lo, mut hi) = (usize::MAX, 0);
        for (f, face) in b.faces[..b.n_faces].iter().enumerate() {
            let edges = &face.edges[..face.n_edges];
            r.any[f] = face_interval(edges, v, any_margin, width);
            r.full[f] = face_interval(edges, v, full_margin, width);
            if r.any[f].0 < r.any[f].1 {
                lo = lo.min(r.any[f].0);
                hi = hi.max(r.any[f].1);
            }
        }
        r.extent = (lo.max(self.bbox.x0), hi.min(self.bbox.x1));
        r
    }

    /// What pixel `i` of the row, centred at `(u, v)`, sees of this object; `row` comes from
    /// [`Self::row_spans`] for that row and `pin` is the view's pinhole.
    #[inline]
    pub(crate) fn hit(
        &self,
        i: usize,
        u: f32,
        v: f32,
        row: &RowSpans,
        pin: &Pinhole,
        antialias: bool,
    ) -> Option<Hit> {
        match &self.shape {
            Shape::Sphere(s) => {
                let alpha = s.coverage.at(u, v, antialias);
                if alpha <= 0.0 {
                    return None;
                }
                let (z, colour) = s.surface(u, v, pin);
                Some(Hit {
                    z,
                    alpha,
                    colour,
                    is_target: self.is_target,
                })
            }
            Shape::Box(b) => {
                let (mut sum, mut best, mut colour) = (0f32, (0f32, 0usize), [0f32; 3]);
                for (fi, face) in b.faces[..b.n_faces].iter().enumerate() {
                    let (full, any) = (row.full[fi], row.any[fi]);
                    let cov = if full.0 <= i && i < full.1 {
                        1.0
                    } else if i < any.0 || i >= any.1 {
                        0.0
                    } else {
                        let mut dist = f32::MAX;
                        for e in &face.edges[..face.n_edges] {
                            dist = dist.min(e[0] * u + e[1] * v + e[2]);
                        }
                        edge_coverage(dist, antialias)
                    };
                    if cov > 0.0 {
                        sum += cov;
                        for (c, fc) in colour.iter_mut().zip(face.colour) {
                            *c += cov * fc;
                        }
                        if cov > best.0 {
                            best = (cov, fi);
                        }
                    }
                }
                if sum <= 0.0 {
                    return None;
                }
                let p = b.faces[best.1].inv_z;
                Some(Hit {
                    z: 1.0 / (p[0] * u + p[1] * v + p[2]),
                    alpha: sum.min(1.0),
                    colour: colour.map(|c| c / sum),
                    is_target: false,
                })
            }
        }
    }
}

impl SphereView {
    /// Depth and lit colour of the sphere's near surface under the pixel centre `(u, v)` (at the
    /// very edge, the tangent point).
    #[inline(always)]
    fn surface(&self, u: f32, v: f32, pin: &Pinhole) -> (f32, [f32; 3]) {
        let d = [(u - pin.cx) * pin.inv_f, (v - pin.cy) * pin.inv_f, 1.0];
        let dc = d[0] * self.c[0] + d[1] * self.c[1] + self.c[2];
        let dd = d[0] * d[0] + d[1] * d[1] + 1.0;
        let disc = (dc * dc - dd * self.k).max(0.0);
        let t = (dc - disc.sqrt()) / dd;
        let lam: f32 = (0..3)
            .map(|k| (t * d[k] - self.c[k]) * self.to_light[k])
            .sum();
        let shade = self.ambient + self.intensity * (lam * self.inv_r).max(0.0);
        (t, self.albedo.map(|a| a * shade))
    }

    /// Blends the sphere over the background in `px`, pixels `i0..` of the row at `v` where it
    /// is the only object, and writes each pixel's coverage into `alpha`. The same pixels as
    /// [`ViewObject::hit`] and the general blend would give, written so that the loop
    /// vectorises (every operation is IEEE-exact, so vector and scalar builds agree).
    #[inline(always)]
    fn blend_span(
        &self,
        i0: usize,
        v: f32,
        pin: &Pinhole,
        aa: bool,
        px: &mut [u32],
        alpha: &mut [f32],
    ) {
        in_blocks!(px, alpha, |k0, px, alpha| {
            for (k, (p, a)) in px.iter_mut().zip(alpha.iter_mut()).enumerate() {
                let u = (i0 as i32 + (k0 + k) as i32) as f32 + 0.5;
                let al = self.coverage.at(u, v, aa);
                let (_, c) = self.surface(u, v, pin);
                let t = 1.0 - al;
                let bg = unpack(*p);
                let mix = |k: usize| round_u8(al * c[k] + t * bg[k]);
                let blended = pack([mix(0), mix(1), mix(2)]);
                *p = if al > 0.0 { blended } else { *p };
                *a = al.max(0.0);
            }
        });
    }
}

impl BoxView {
    /// As [`SphereView::blend_span`], for a box alone on pixels `i0..` of the row at `v`
    /// (`row` from [`ViewObject::row_spans`]): the coverage and colour [`ViewObject::hit`]
    /// gives, with every face and edge evaluated (unused ones cannot win), so that the pixel
    /// loop has no inner loops left and vectorises.
    #[inline(always)]
    fn blend_span(
        &self,
        i0: usize,
        v: f32,
        row: &RowSpans,
        aa: bool,
        px: &mut [u32],
        alpha: &mut [f32],
    ) {
        // Unused edges never lower the distance; unused faces have empty column ranges.
        let mut edges = [[[0.0, 0.0, f32::MAX]; MAX_POLY]; 3];
        for (f, face) in self.faces[..self.n_faces].iter().enumerate() {
            edges[f][..face.n_edges].copy_from_slice(&face.edges[..face.n_edges]);
        }
        let range = |r: (usize, usize)| (r.0 as i32, r.1 as i32);
        let (full, any) = (row.full.map(range), row.any.map(range));
        in_blocks!(px, alpha, |k0, px, alpha| {
            for (k, (p, a)) in px.iter_mut().zip(alpha.iter_mut()).enumerate() {
                let i = i0 as i32 + (k0 + k) as i32;
                let u = i as f32 + 0.5;
                let (mut sum, mut colour) = (0f32, [0f32; 3]);
                for f in 0..3 {
                    let mut dist = f32::MAX;
                    for e in &edges[f] {
                        dist = dist.min(e[0] * u + e[1] * v + e[2]);
                    }
                    let cov = if full[f].0 <= i && i < full[f].1 {
                        1.0
                    } else if i < any[f].0 || i >= any[f].1 {
                        0.0
                    } else {
                        edge_coverage(dist, aa)
                    };
                    sum += cov;
                    for (c, fc) in colour.iter_mut().zip(self.faces[f].colour) {
                        *c += cov * fc;
                    }
                }
                let al = sum.min(1.0);
                let t = 1.0 - al;
                let bg = unpack(*p);
                let mix = |k: usize| round_u8(al * (colour[k] / sum) + t * bg[k]);
                let blended = pack([mix(0), mix(1), mix(2)]);
                *p = if sum > 0.0 { blended } else { *p };
                *a = al.max(0.0);
            }
        });
    }
}

/// Where a stretch of row starts and how to shade it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlendSpan {
    /// First pixel column.
    pub(crate) i0: usize,
    /// Row centre, pixels.
    pub(crate) v: f32,
    pub(crate) pin: Pinhole,
    pub(crate) antialias: bool,
    /// The object's [`ViewObject::row_spans`] for this row.
    pub(crate) row: RowSpans,
}

/// Blends one object alone over a stretch of row: [`SphereView::blend_span`] or
/// [`BoxView::blend_span`], inlined into each compiled path below.
#[inline(always)]
fn blend_span(o: &ViewObject, span: &BlendSpan, px: &mut [u32], alpha: &mut [f32]) {
    let (i0, v, aa) = (span.i0, span.v, span.antialias);
    match &o.shape {
        Shape::Sphere(s) => s.blend_span(i0, v, &span.pin, aa, px, alpha),
        Shape::Box(b) => b.blend_span(i0, v, &span.row, aa, px, alpha),
    }
}

/// [`blend_span`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blend_span_avx2(o: &ViewObject, span: &BlendSpan, px: &mut [u32], alpha: &mut [f32]) {
    blend_span(o, span, px, alpha);
}

/// [`blend_span`] compiled for AVX-512.
#[cfg(all(target_arch = "x86_64", avx512_twins))]
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl")]
unsafe fn blend_span_avx512(o: &ViewObject, span: &BlendSpan, px: &mut [u32], alpha: &mut [f32]) {
    blend_span(o, span, px, alpha);
}

impl ViewObject {
    /// Blends this object over the pixels `px` of `span`, where it is the only object, and
    /// returns the covered pixels; `alpha` is scratch of at least `px.len()`.
    pub(crate) fn blend_alone(&self, span: &BlendSpan, px: &mut [u32], alpha: &mut [f32]) -> f64 {
        self.blend_alone_with(SimdLevel::best(), span, px, alpha)
    }

    /// [`Self::blend_alone`] compiled for `level` (the same bits on every level). Panics if the
    /// level is not available here.
    pub(crate) fn blend_alone_with(
        &self,
        level: SimdLevel,
        span: &BlendSpan,
        px: &mut [u32],
        alpha: &mut [f32],
    ) -> f64 {
        let alpha = &mut alpha[..px.len()];
        match level.twin() {
            Twin::Scalar => blend_span(self, span, px, alpha),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `twin` checked that the level is available: the CPU has AVX2.
            Twin::Avx2 => unsafe { blend_span_avx2(self, span, px, alpha) },
            #[cfg(all(target_arch = "x86_64", avx512_twins))]
            // SAFETY: as above, AVX-512 F, BW, DQ and VL.
            Twin::Avx512 => unsafe { blend_span_avx512(self, span, px, alpha) },
        }
        sum_coverage(alpha)
    }

    /// What [`Self::blend_alone`] returns for a sphere alone on `n` pixels of `span`, without
    /// shading or blending them (the same per-pixel coverage, the same sums); `None` for a box.
    /// The ground truth of a frame drawn on demand needs only this.
    pub(crate) fn coverage_alone(
        &self,
        span: &BlendSpan,
        n: usize,
        alpha: &mut [f32],
    ) -> Option<f64> {
        self.coverage_alone_with(SimdLevel::best(), span, n, alpha)
    }

    /// [`Self::coverage_alone`] compiled for `level` (the same bits on every level). Panics if
    /// the level is not available here.
    pub(crate) fn coverage_alone_with(
        &self,
        level: SimdLevel,
        span: &BlendSpan,
        n: usize,
        alpha: &mut [f32],
    ) -> Option<f64> {
        let Shape::Sphere(s) = &self.shape else {
            return None;
        };
        let alpha = &mut alpha[..n];
        match level.twin() {
            Twin::Scalar => coverage_span(s, span, alpha),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `twin` checked that the level is available: the CPU has AVX2.
            Twin::Avx2 => unsafe { coverage_span_avx2(s, span, alpha) },
            #[cfg(all(target_arch = "x86_64", avx512_twins))]
            // SAFETY: as above, AVX-512 F, BW, DQ and VL.
            Twin::Avx512 => unsafe { coverage_span_avx512(s, span, alpha) },
        }
        Some(sum_coverage(alpha))
    }
}

/// A sphere's silhouette coverage of each pixel of `span` into `alpha` (as its blend gives
/// it), inlined into each compiled path below.
#[inline(always)]
fn coverage_span(s: &SphereView, span: &BlendSpan, alpha: &mut [f32]) {
    in_blocks!(alpha, |k0, alpha| {
        for (k, a) in alpha.iter_mut().enumerate() {
            let u = (span.i0 as i32 + (k0 + k) as i32) as f32 + 0.5;
            *a = s.coverage.at(u, span.v, span.antialias).max(0.0);
        }
    });
}

/// [`coverage_span`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn coverage_span_avx2(s: &SphereView, span: &BlendSpan, alpha: &mut [f32]) {
    coverage_span(s, span, alpha);
}

/// [`coverage_span`] compiled for AVX-512.
#[cfg(all(target_arch = "x86_64", avx512_twins))]
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl")]
unsafe fn coverage_span_avx512(s: &SphereView, span: &BlendSpan, alpha: &mut [f32]) {
    coverage_span(s, span, alpha);
}

/// Four partial sums in a fixed order (sum `j` takes items `j, j + 4, ...`): deterministic,
/// no long dependency chain, and written by groups of four so that the four sums are one
/// vector register.
#[inline(always)]
fn sum_coverage(alpha: &[f32]) -> f64 {
    let mut sum = [0f64; 4];
    let groups = alpha.chunks_exact(4);
    let rest = groups.remainder();
    for group in groups {
        for (s, &a) in sum.iter_mut().zip(group) {
            *s += a as f64;
        }
    }
    for (s, &a) in sum.iter_mut().zip(rest) {
        *s += a as f64;
    }
    (sum[0] + sum[1]) + (sum[2] + sum[3])
}

/// Pixel columns of one row an object can touch, per box face: `any` where the coverage may be
/// above 0, `full` where it is surely 1 (half-open index ranges).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RowSpans {
    /// Columns where anything of the object may show.
    pub(crate) extent: (usize, usize),
    any: [(usize, usize); 3],
    full: [(usize, usize); 3],
}

/// Coverage of a pixel whose centre is `dist` pixels inside a polygon's nearest edge.
#[inline]
fn edge_coverage(dist: f32, antialias: bool) -> f32 {
    if antialias {
        (0.5 + dist).clamp(0.0, 1.0)
    } else if dist > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// Columns `i` of a row at `v` whose centre `u = i + 0.5` is at least `margin` pixels inside
/// every edge, clipped to `0..width`.
fn face_interval(edges: &[[f32; 3]], v: f64, margin: f64, width: usize) -> (usize, usize) {
    if !margin.is_finite() {
        return (0, 0);
    }
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for e in edges {
        let (a, k) = (e[0] as f64, e[1] as f64 * v + e[2] as f64 - margin);
        if a > 0.0 {
            lo = lo.max(-k / a);
        } else if a < 0.0 {
            hi = hi.min(-k / a);
        } else if k < 0.0 {
            return (0, 0);
        }
    }
    let first = (lo - 0.5).ceil().clamp(0.0, width as f64) as usize;
    let end = ((hi - 0.5).floor() + 1.0).clamp(0.0, width as f64) as usize;
    if first < end {
        (first, end)
    } else {
        (0, 0)
    }
}

/// Clips a convex polygon (camera frame) to `z >= Z_NEAR`.
fn clip_near(poly: &[Vector3<f64>]) -> ([Vector3<f64>; MAX_POLY], usize) {
    let mut out = [Vector3::zeros(); MAX_POLY];
    let mut m = 0;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (ina, inb) = (a.z >= Z_NEAR, b.z >= Z_NEAR);
        if ina && m < MAX_POLY {
            out[m] = a;
            m += 1;
        }
        if ina != inb && m < MAX_POLY {
            let t = (Z_NEAR - a.z) / (b.z - a.z);
            out[m] = a + (b - a) * t;
            m += 1;
        }
    }
    (out, m)
}

/// Edge lines of a convex polygon in pixels, oriented positive inside; `None` if degenerate.
fn polygon(px: &[Point2<f64>]) -> Option<Face> {
    let m = px.len();
    let mut area2 = 0.0;
    let mut centroid = Point2::origin();
    for i in 0..m {
        let (a, b) = (px[i], px[(i + 1) % m]);
        area2 += a.x * b.y - b.x * a.y;
        centroid += a.coords / m as f64;
    }
    if area2.is_nan() || area2.abs() <= 1e-9 {
        return None;
    }
    let mut face = Face::default();
    for i in 0..m {
        let (a, b) = (px[i], px[(i + 1) % m]);
        let e = b - a;
        let len = e.norm();
        if len.is_nan() || len <= 1e-12 {
            continue;
        }
        let mut n = Vector3::new(-e.y / len, e.x / len, 0.0);
        n.z = -(n.x * a.x + n.y * a.y);
        if n.x * centroid.x + n.y * centroid.y + n.z < 0.0 {
            n = -n;
        }
        face.edges[face.n_edges] = [n.x as f32, n.y as f32, n.z as f32];
        face.n_edges += 1;
    }
    (face.n_edges >= 3).then_some(face)
}

/// Seeded random objects in a 640 x 480 view (focal length 700): spheres near and far, on
/// and off axis, some reaching past the image's borders, and boxes at random yaws.
fn random_objects(rng: &mut Rng, n: usize) -> (Vec<ViewObject>, Pinhole) {
    let g = ViewGeom {
        width: 640,
        height: 480,
        f: 700.0,
        cx: 320.0,
        cy: 240.0,
    };
    let light = CamLight {
        to_light: Vector3::new(rng.unit() - 0.5, rng.unit() - 0.5, -1.0).normalize(),
        ambient: 0.2,
        intensity: 0.8,
    };
    let mut objects = vec![];
    while objects.len() < n {
        let z = 0.6 + 4.0 * rng.unit();
        let c = Vector3::new((rng.unit() - 0.5) * z, (rng.unit() - 0.5) * z, z);
        let albedo = [
            rng.below(256) as u8,
            rng.below(256) as u8,
            rng.below(256) as u8,
        ];
        let o = if objects.len() % 2 == 0 {
            let r = (0.05 + 0.5 * rng.unit()).min(0.9 * z);
            let img = SphereImage::new(&c, r, g.f, g.cx, g.cy);
            ViewObject::sphere(&g, &img, &c, r, albedo, &light, true)
        } else {
            let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), 6.3 * rng.unit());
            let half = Vector3::new(0.1 + 0.3 * rng.unit(), 0.1 + 0.3 * rng.unit(), 0.2);
            let (eye, cam) = (Vector3::zeros(), Rotation3::identity());
            ViewObject::upright_box(&g, &eye, &cam, &c, &yaw, &half, albedo, &light)
        };
        objects.extend(o);
    }
    let pin = Pinhole {
        inv_f: 1.0 / 700.0,
        cx: 320.0,
        cy: 240.0,
    };
    (objects, pin)
}

/// Compares [`ViewObject::blend_alone_with`] at `level` with the scalar twin, bit for bit
/// (pixels, per-pixel coverage and its sum), on seeded random spheres and boxes, rows of their
/// boxes cut at random places (every length modulo the vector widths, the box's borders),
/// with and without antialiasing. Returns how many spans it compared, or the first mismatch.
pub(crate) fn check_blend_kernel(level: SimdLevel) -> Result<usize, String> {
    sampled_rows(24, |case, o, j, aa, rng, pin| {
        let b = o.bbox;
        let (i0, i1) = if rng.below(3) == 0 {
            (b.x0, b.x1)
        } else {
            let i0 = b.x0 + rng.below(b.x1 - b.x0);
            (i0, i0 + 1 + rng.below(b.x1 - i0))
        };
        let span = row_span(o, i0, j, aa, pin);
        let bg: Vec<u32> = (i0..i1)
            .map(|_| rng.next_u64() as u32 & 0xff_ffff)
            .collect();
        let (mut want, mut got) = (bg.clone(), bg);
        let (mut wa, mut ga) = (vec![0f32; i1 - i0], vec![1f32; i1 - i0 + 3]);
        let want_cov = o.blend_alone_with(SimdLevel::Scalar, &span, &mut want, &mut wa);
        let got_cov = o.blend_alone_with(level, &span, &mut got, &mut ga);
        let same_alpha = wa.iter().zip(&ga).all(|(a, b)| a.to_bits() == b.to_bits());
        if got != want || !same_alpha || got_cov.to_bits() != want_cov.to_bits() {
            return Err(format!(
                "object blend, object {case} row {j} cols {i0}..{i1} aa {aa}, {level:?}: \
                 differs from scalar"
            ));
        }
        Ok(true)
    })
}

/// [`ViewObject::coverage_alone_with`] at `level` against the scalar twin: random spheres and
/// spans, with and without antialiasing; the cases compared, or the first that differs.
pub(crate) fn check_coverage_kernel(level: SimdLevel) -> Result<usize, String> {
    sampled_rows(25, |case, o, j, aa, rng, pin| {
        let b = o.bbox;
        // Past the object on both sides too: coverage 0 there.
        let i0 = b.x0.saturating_sub(rng.below(5));
        let n = (b.x1 + rng.below(5)).saturating_sub(i0).max(1);
        let span = row_span(o, i0, j, aa, pin);
        let (mut wa, mut ga) = (vec![0f32; n], vec![1f32; n + 3]);
        let want = o.coverage_alone_with(SimdLevel::Scalar, &span, n, &mut wa);
        let got = o.coverage_alone_with(level, &span, n, &mut ga);
        // (A box has no coverage of its own: `None`, nothing written.)
        let same_alpha =
            want.is_none() || wa.iter().zip(&ga).all(|(a, b)| a.to_bits() == b.to_bits());
        if got.map(f64::to_bits) != want.map(f64::to_bits) || !same_alpha {
            return Err(format!(
                "target coverage, object {case} row {j} cols {i0}..{}, aa {aa}, {level:?}: \
                 differs from scalar",
                i0 + n
            ));
        }
        Ok(want.is_some())
    })
}

/// The span of row `j` of a 640-pixel-wide view of `o` from column `i0`.
fn row_span(o: &ViewObject, i0: usize, j: usize, antialias: bool, pin: Pinhole) -> BlendSpan {
    BlendSpan {
        i0,
        v: j as f32 + 0.5,
        pin,
        antialias,
        row: o.row_spans(j, 640, antialias),
    }
}

/// Runs `check` on about 40 rows of the box of each of 24 seeded random objects, with
/// antialiasing three times in four; `check` gets the object's index, the object, the row,
/// the antialiasing, the generator and the pinhole, and says whether it compared a case.
/// Returns the cases compared, or the first mismatch.
fn sampled_rows(
    seed: u64,
    mut check: impl FnMut(usize, &ViewObject, usize, bool, &mut Rng, Pinhole) -> Result<bool, String>,
) -> Result<usize, String> {
    let mut rng = Rng::new(seed);
    let (objects, pin) = random_objects(&mut rng, 24);
    let mut cases = 0;
    for (case, o) in objects.iter().enumerate() {
        let b = o.bbox;
        for j in (b.y0..b.y1).step_by(1 + (b.y1 - b.y0) / 40) {
            let aa = rng.below(4) != 0;
            cases += usize::from(check(case, o, j, aa, &mut rng, pin)?);
        }
    }
    Ok(cases)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom() -> ViewGeom {
        ViewGeom {
            width: 640,
            height: 480,
            f: 700.0,
            cx: 320.0,
            cy: 240.0,
        }
    }

    fn light() -> CamLight {
        CamLight {
            to_light: Vector3::new(0.0, 0.0, -1.0),
            ambient: 0.2,
            intensity: 0.8,
        }
    }

    fn pin() -> Pinhole {
        Pinhole {
            inv_f: 1.0 / 700.0,
            cx: 320.0,
            cy: 240.0,
        }
    }

    fn hit_px(o: &ViewObject, i: usize, j: usize, aa: bool) -> Option<Hit> {
        let (u, v) = (i as f32 + 0.5, j as f32 + 0.5);
        o.hit(i, u, v, &o.row_spans(j, 640, aa), &pin(), aa)
    }

    /// The vectorised blend of an object alone gives, bit for bit, what the per-pixel hit and
    /// the general blend give, and the same coverage, on every compiled path; for spheres
    /// (near, off-axis, large) and boxes (two and three faces visible).
    /// The vector twins of the blend give the scalar twin's bits on random objects and spans,
    /// on every level this CPU has.
    #[test]
    fn vector_and_scalar_blends_agree_bit_for_bit() {
        for level in SimdLevel::available() {
            let cases = check_blend_kernel(level).unwrap_or_else(|e| panic!("{e}"));
            assert!(cases > 300, "{level:?}: {cases} spans");
        }
    }

    #[test]
    fn blending_an_object_alone_matches_the_per_pixel_path() {
        let g = geom();
        let sphere = |c: Vector3<f64>, r| {
            let img = SphereImage::new(&c, r, g.f, g.cx, g.cy);
            ViewObject::sphere(&g, &img, &c, r, [200, 40, 30], &light(), true).expect("visible")
        };
        let cube = |c: Vector3<f64>, yaw: f64| {
            let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw);
            let half = Vector3::new(0.3, 0.2, 0.25);
            let (eye, cam) = (Vector3::zeros(), Rotation3::identity());
            ViewObject::upright_box(&g, &eye, &cam, &c, &yaw, &half, [90, 160, 60], &light())
                .expect("visible")
        };
        let objects = [
            sphere(Vector3::new(0.1, -0.05, 2.0), 0.2),
            sphere(Vector3::new(-0.5, 0.2, 1.2), 0.5),
            sphere(Vector3::new(0.0, 0.0, 0.6), 0.5),
            cube(Vector3::new(0.3, -0.2, 3.0), 0.6),
            cube(Vector3::new(0.8, 0.6, 2.0), -0.4),
        ];
        let faces: Vec<usize> = objects
            .iter()
            .filter_map(|o| match &o.shape {
                Shape::Box(b) => Some(b.n_faces),
                Shape::Sphere(_) => None,
            })
            .collect();
        assert_eq!(faces, [2, 3], "box cases should show two and three faces");
        for (case, o) in objects.iter().enumerate() {
            for aa in [true, false] {
                for j in (o.bbox.y0..o.bbox.y1).step_by(3) {
                    let (a, b) = (o.bbox.x0, o.bbox.x1);
                    let bg: Vec<u32> = (a..b)
                        .map(|i| pack([(i % 256) as u8, 90, (j % 256) as u8]))
                        .collect();
                    let mut want = bg.clone();
                    let mut want_cov = 0f64;
                    for (k, p) in want.iter_mut().enumerate() {
                        if let Some(h) = hit_px(o, a + k, j, aa) {
                            let bgc = unpack(*p);
                            let t = 1.0 - h.alpha;
                            let mix =
                                |q: usize| (1.0 * h.alpha * h.colour[q] + t * bgc[q] + 0.5) as u8;
                            *p = pack([mix(0), mix(1), mix(2)]);
                            want_cov += h.alpha as f64;
                        }
                    }
                    let span = BlendSpan {
                        i0: a,
                        v: j as f32 + 0.5,
                        pin: pin(),
                        antialias: aa,
                        row: o.row_spans(j, 640, aa),
                    };
                    let mut alpha = vec![0f32; b - a];
                    let mut got = bg.clone();
                    let cov = o.blend_alone(&span, &mut got, &mut alpha);
                    let mut paths = vec![("dispatched", got, cov)];
                    for level in SimdLevel::available() {
                        let mut got = bg.clone();
                        let cov = o.blend_alone_with(level, &span, &mut got, &mut alpha);
                        paths.push((level.name(), got, cov));
                    }
                    for (name, got, cov) in paths {
                        assert_eq!(got, want, "case {case} row {j} aa {aa}: {name}");
                        assert!(
                            (cov - want_cov).abs() < 1e-6 * (1.0 + want_cov),
                            "case {case} row {j}: {name} coverage"
                        );
                    }
                }
            }
        }
    }

    /// The row spans only skip work: every pixel matches the full per-edge evaluation.
    #[test]
    fn row_spans_agree_with_evaluating_every_edge() {
        let g = geom();
        let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.6);
        let o = ViewObject::upright_box(
            &g,
            &Vector3::zeros(),
            &Rotation3::identity(),
            &Vector3::new(0.3, -0.2, 3.0),
            &yaw,
            &Vector3::new(0.5, 0.4, 0.3),
            [200, 100, 50],
            &light(),
        )
        .unwrap();
        for aa in [true, false] {
            let mut seen = 0;
            for j in o.bbox.y0..o.bbox.y1 {
                let fast_row = o.row_spans(j, 640, aa);
                let slow_row = RowSpans {
                    extent: (0, 640),
                    any: [(0, 640); 3],
                    full: [(0, 0); 3],
                };
                for i in o.bbox.x0..o.bbox.x1 {
                    let (u, v) = (i as f32 + 0.5, j as f32 + 0.5);
                    let fast = o.hit(i, u, v, &fast_row, &pin(), aa);
                    let slow = o.hit(i, u, v, &slow_row, &pin(), aa);
                    match (fast, slow) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            seen += 1;
                            assert!((a.alpha - b.alpha).abs() < 1e-4, "({i}, {j})");
                            assert!((fast_row.extent.0..fast_row.extent.1).contains(&i));
                        }
                        _ => panic!("({i}, {j}): {fast:?} vs {slow:?}"),
                    }
                }
            }
            assert!(seen > 1000);
        }
    }

    #[test]
    fn sphere_hit_has_the_right_depth_and_shading_at_its_centre() {
        let c = Vector3::new(0.0, 0.0, 3.0);
        let img = SphereImage::new(&c, 0.5, 700.0, 320.0, 240.0);
        let o =
            ViewObject::sphere(&geom(), &img, &c, 0.5, [100, 100, 100], &light(), true).unwrap();
        let h = o
            .hit(
                320,
                320.0,
                240.0,
                &o.row_spans(240, 640, true),
                &pin(),
                true,
            )
            .unwrap();
        assert!((h.z - 2.5).abs() < 1e-5);
        assert!(
            (h.colour[0] - 100.0).abs() < 1e-3,
            "facing the light: full shade"
        );
        assert!(h.is_target && h.alpha == 1.0);
        assert!(o
            .hit(0, 0.5, 0.5, &o.row_spans(0, 640, true), &pin(), true)
            .is_none());
        assert!(o.bbox.x0 > 150 && o.bbox.x1 < 490);
    }

    #[test]
    fn box_face_ahead_covers_its_projection_with_ramps_at_the_edges() {
        let g = geom();
        // A 1 m cube 3.5 m ahead of a camera at the origin looking along +Z (camera frame =
        // world frame here): the front face spans f * 0.5 / 3 = 116.7 px either side.
        let o = ViewObject::upright_box(
            &g,
            &Vector3::zeros(),
            &Rotation3::identity(),
            &Vector3::new(0.0, 0.0, 3.5),
            &Rotation3::identity(),
            &Vector3::new(0.5, 0.5, 0.5),
            [200, 100, 50],
            &light(),
        )
        .unwrap();
        let h = hit_px(&o, 320, 240, true).unwrap();
        assert!((h.z - 3.0).abs() < 1e-4, "front face at z = 3, got {}", h.z);
        assert_eq!(h.alpha, 1.0);
        assert!((h.colour[0] - 200.0).abs() < 1e-3);
        // The right edge at u = 320 + 700 * 0.5 / 3 = 436.67: pixel 436 (centre 436.5) is
        // covered 0.5 + 0.17, pixel 437 not at all, pixel 435 fully.
        assert!((hit_px(&o, 436, 240, true).unwrap().alpha - 0.6667).abs() < 1e-3);
        assert!(hit_px(&o, 437, 240, true).is_none());
        assert_eq!(hit_px(&o, 435, 240, true).unwrap().alpha, 1.0);
        assert_eq!(hit_px(&o, 436, 240, false).unwrap().alpha, 1.0);
        assert!(hit_px(&o, 437, 240, false).is_none());
    }

    #[test]
    fn a_box_around_or_behind_the_camera_is_not_drawn_and_one_straddling_is_clipped() {
        let g = geom();
        let args = |c: Vector3<f64>| {
            ViewObject::upright_box(
                &g,
                &Vector3::zeros(),
                &Rotation3::identity(),
                &c,
                &Rotation3::identity(),
                &Vector3::new(0.5, 0.5, 0.5),
                [1, 2, 3],
                &light(),
            )
        };
        assert!(args(Vector3::zeros()).is_none(), "camera inside");
        assert!(args(Vector3::new(0.0, 0.0, -3.0)).is_none(), "behind");
        // Straddling the camera plane, off to the right: visible, clipped, no panic.
        let o = args(Vector3::new(0.6, 0.0, 0.3)).unwrap();
        let h = hit_px(&o, 499, 239, true).unwrap();
        assert!((h.z - 0.1 * 700.0 / 179.5).abs() < 1e-4, "z {}", h.z);
    }
}
