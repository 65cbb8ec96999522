//! Rectification of a stereo pair from the two cameras' poses (Fusiello, Trucco & Verri 2000,
//! "A compact algorithm for rectification of stereo pairs"): both cameras are turned about
//! their own optical centres to a common orientation whose x axis is the baseline, and given
//! one intrinsic matrix, so that a world point lands on the same row in both rectified images
//! and depth follows from the column disparity (`Z = f B / d`). The real optical centres are
//! kept. Convention: `x_cam = R X + t` (camera x right, y down, z forward), `K` in pixels.

use crate::camera::Intrinsics;
use image::RgbImage;
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Point2, Point3, Vector3};

/// A pinhole camera's pose and intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeCamera {
    /// Intrinsics, pixels.
    pub k: Matrix3<f64>,
    /// World -> camera rotation (its rows are the camera's axes in world coordinates).
    pub r: Matrix3<f64>,
    /// World -> camera translation, metres.
    pub t: Vector3<f64>,
}

impl PinholeCamera {
    /// The optical centre in world coordinates, `-R^T t`.
    pub fn centre(&self) -> Vector3<f64> {
        -(self.r.transpose() * self.t)
    }

    /// `K [R | t]`: world metres -> homogeneous pixels.
    pub fn projection(&self) -> Matrix3x4<f64> {
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.r);
        rt.set_column(3, &self.t);
        self.k * rt
    }
}

/// Why a pair cannot be rectified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RectifyError {
    /// The two optical centres coincide (no baseline).
    #[error("the two optical centres coincide: there is no baseline to rectify along")]
    NoBaseline,
    /// The baseline runs along the left camera's optical axis (no common image plane).
    #[error(
        "the baseline runs along the left camera's optical axis: the pair cannot be rectified"
    )]
    BaselineAlongAxis,
    /// A camera's `K [R | t]` is singular (not a camera).
    #[error("the {0} camera's projection is singular")]
    Singular(&'static str),
}

/// A rectified pair: the common orientation and intrinsics, the two rectified projections and
/// the homographies that take each real image to its rectified one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rectification {
    /// Common intrinsics (the mean of the two, zero skew).
    pub k: Matrix3<f64>,
    /// Common world -> camera rotation (rows: baseline, new y, new optical axis).
    pub r: Matrix3<f64>,
    /// Rectified left projection, world metres -> rectified pixels.
    pub p_left: Matrix3x4<f64>,
    /// Rectified right projection.
    pub p_right: Matrix3x4<f64>,
    /// Real left pixels -> rectified left pixels (homogeneous).
    pub h_left: Matrix3<f64>,
    /// Real right pixels -> rectified right pixels.
    pub h_right: Matrix3<f64>,
    /// Baseline length, metres.
    pub baseline_m: f64,
}

impl Rectification {
    /// The rectified cameras as [`Intrinsics`]: `real`'s size and wide focal length with the
    /// rectified principal point (their zoom is `k[(0, 0)] / real.focal_wide_px`).
    pub fn intrinsics(&self, real: &Intrinsics) -> Intrinsics {
        Intrinsics {
            cx: self.k[(0, 2)],
            cy: self.k[(1, 2)],
            ..*real
        }
    }
}

fn rectified_projection(k: &Matrix3<f64>, r: &Matrix3<f64>, c: &Vector3<f64>) -> Matrix3x4<f64> {
    PinholeCamera {
        k: *k,
        r: *r,
        t: -(r * c),
    }
    .projection()
}

/// How far the rectified image must move for `real`'s principal point, where the camera looks,
/// to land at its centre (Fusiello et al.'s centring); zero when that ray points away from
/// the rectified camera.
fn centring(real: &PinholeCamera, k: &Matrix3<f64>, r: &Matrix3<f64>) -> Vector3<f64> {
    let p = Vector3::new(real.k[(0, 2)], real.k[(1, 2)], 1.0);
    let Some(back) = (real.k * real.r).try_inverse() else {
        return Vector3::zeros();
    };
    let q = k * r * back * p;
    if q.z > 0.0 {
        Vector3::new(p.x - q.x / q.z, p.y - q.y / q.z, 0.0)
    } else {
        Vector3::zeros()
    }
}

/// Rectifies the pair `left`, `right` (Fusiello et al. 2000, their Fig. 1), centred: both
/// rectified images are shifted by the mean of the two displacements that would bring each
/// camera's principal point to its image centre. One shift for both keeps one intrinsic
/// matrix, so rows stay aligned and depth stays `Z = f B / d` (their centring moves the two
/// images apart horizontally, which offsets the disparity); without it, cameras that pan
/// together towards a target off to the side would see it outside the rectified images,
/// whose optical axes stay perpendicular to the baseline.
pub fn rectify(left: &PinholeCamera, right: &PinholeCamera) -> Result<Rectification, RectifyError> {
    let (c1, c2) = (left.centre(), right.centre());
    let v1 = c2 - c1;
    let baseline_m = v1.norm();
    if baseline_m.is_nan() || baseline_m <= 0.0 {
        return Err(RectifyError::NoBaseline);
    }
    let z_left = left.r.row(2).transpose();
    let v2 = z_left.cross(&v1);
    let across = v2.norm();
    if across.is_nan() || across <= 1e-12 * baseline_m {
        return Err(RectifyError::BaselineAlongAxis);
    }
    let v3 = v1.cross(&v2);
    let r = Matrix3::from_rows(&[
        (v1 / v1.norm()).transpose(),
        (v2 / v2.norm()).transpose(),
        (v3 / v3.norm()).transpose(),
    ]);
    let mut k = (left.k + right.k) / 2.0;
    k[(0, 1)] = 0.0;
    let shift = 0.5 * (centring(left, &k, &r) + centring(right, &k, &r));
    k[(0, 2)] += shift.x;
    k[(1, 2)] += shift.y;
    let p_left = rectified_projection(&k, &r, &c1);
    let p_right = rectified_projection(&k, &r, &c2);
    let homography = |real: &PinholeCamera, new: &Matrix3x4<f64>, which| {
        let q_real = real.k * real.r;
        let inv = q_real.try_inverse().ok_or(RectifyError::Singular(which))?;
        Ok(new.fixed_view::<3, 3>(0, 0) * inv)
    };
    Ok(Rectification {
        k,
        r,
        p_left,
        p_right,
        h_left: homography(left, &p_left, "left")?,
        h_right: homography(right, &p_right, "right")?,
        baseline_m,
    })
}

/// Pixel coordinates of world point `x` through projection `p` (`None` behind the camera).
pub fn project(p: &Matrix3x4<f64>, x: &Point3<f64>) -> Option<Point2<f64>> {
    let y = p * x.to_homogeneous();
    (y.z > 0.0).then(|| Point2::new(y.x / y.z, y.y / y.z))
}

/// The world point seen at `a` through `pa` and at `b` through `pb` (linear triangulation:
/// the null vector of the four DLT equations, by SVD).
pub fn triangulate(
    pa: &Matrix3x4<f64>,
    pb: &Matrix3x4<f64>,
    a: &Point2<f64>,
    b: &Point2<f64>,
) -> Option<Point3<f64>> {
    let rows = [
        pa.row(2) * a.x - pa.row(0),
        pa.row(2) * a.y - pa.row(1),
        pb.row(2) * b.x - pb.row(0),
        pb.row(2) * b.y - pb.row(1),
    ];
    let m = Matrix4::from_rows(&rows);
    let svd = m.svd(false, true);
    let v_t = svd.v_t?;
    let i = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .map(|(i, _)| i)?;
    let h = v_t.row(i);
    (h[3] != 0.0).then(|| Point3::new(h[0] / h[3], h[1] / h[3], h[2] / h[3]))
}

/// Warps image `real` by homography `h` (real pixels -> `out`'s pixels, as
/// [`Rectification::h_left`]): `out(u, v) = real(h^-1 (u, v))`, bilinear, pixel centres at
/// `+0.5`, black outside `real`. A singular `h` (which [`rectify`] never returns) leaves `out`
/// black.
pub fn warp(real: &RgbImage, out: &mut RgbImage, h: &Matrix3<f64>) {
    let Some(back) = h.try_inverse() else {
        out.fill(0);
        return;
    };
    let (w, h) = (real.width() as i64, real.height() as i64);
    let src = real.as_raw();
    let ow = out.width() as usize;
    for (v, row) in out.as_mut().chunks_exact_mut(3 * ow).enumerate() {
        let vc = v as f64 + 0.5;
        for (u, px) in row.chunks_exact_mut(3).enumerate() {
            let uc = u as f64 + 0.5;
            let q = back * Vector3::new(uc, vc, 1.0);
            let (x, y) = (q.x / q.z - 0.5, q.y / q.z - 0.5);
            if !(q.z > 0.0 && x > -1.0 && y > -1.0 && x < w as f64 && y < h as f64) {
                px.fill(0);
                continue;
            }
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let at = |xi: i64, yi: i64, c: usize| -> f64 {
                if xi < 0 || yi < 0 || xi >= w || yi >= h {
                    0.0
                } else {
                    src[3 * (yi * w + xi) as usize + c] as f64
                }
            };
            for (c, p) in px.iter_mut().enumerate() {
                let top = at(x0, y0, c) * (1.0 - fx) + at(x0 + 1, y0, c) * fx;
                let bottom = at(x0, y0 + 1, c) * (1.0 - fx) + at(x0 + 1, y0 + 1, c) * fx;
                *p = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}
