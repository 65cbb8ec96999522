//! The image of a sphere under a pinhole camera, analytically.
//!
//! The sphere's silhouette is the intersection of its tangent cone (apex at the optical centre)
//! with the image plane: a conic. When the sphere is wholly in front of the camera plane it is an
//! ellipse whose centre is the true centroid of the projected disk; off-axis that centre is
//! farther from the principal point than the image of the sphere's centre, which is why a vision
//! stage measuring blob centroids has a bias that grows with the off-axis angle and the size.
//!
//! With the sphere centre `c` (camera frame) and radius `r`, a ray `p = (x, y, 1)` in normalised
//! coordinates is inside the cone iff `p^T M p >= 0` with `M = c c^T - (|c|^2 - r^2) I` and
//! `p . c > 0`. In pixels (`x = (u - cx) / f`) this is a quadratic `G(q) <= 0` with
//! `G = -p^T M p`.

use nalgebra::{Point2, Vector3};

/// Pixel-space quadratic form `G(d) = a00 dx^2 + 2 a01 dx dy + a11 dy^2 + 2 (b0 dx + b1 dy) + c`,
/// with `d = q - origin`, negative inside the silhouette.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Quadric {
    origin: [f64; 2],
    a00: f64,
    a01: f64,
    a11: f64,
    b0: f64,
    b1: f64,
    c: f64,
}

/// An ellipse (bounded silhouette) in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Centre = centroid of the filled ellipse, pixels.
    pub centre: Point2<f64>,
    /// Area, square pixels.
    pub area: f64,
    /// Half-width and half-height of the axis-aligned bounding box, pixels.
    pub half_extent: [f64; 2],
}

impl Ellipse {
    /// Radius of the circle with the same area, pixels.
    pub fn equivalent_radius(&self) -> f64 {
        (self.area / std::f64::consts::PI).sqrt()
    }
}

/// How a sphere appears in one camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SphereImage {
    /// Wholly in front of the camera plane: an ellipse.
    Ellipse {
        /// The ellipse.
        ellipse: Ellipse,
        /// Pixel coverage evaluator.
        coverage: Coverage,
    },
    /// The sphere crosses the camera plane: the silhouette is unbounded (a hyperbola or
    /// parabola branch); no centroid, but it can still be drawn.
    Unbounded {
        /// Pixel coverage evaluator.
        coverage: Coverage,
    },
    /// Behind the camera, or the camera is inside the sphere: nothing to draw.
    Hidden,
}

/// Per-pixel coverage of a sphere's silhouette in `f32`, relative to a local origin to keep the
/// precision: `clamp(0.5 - G / |grad G|)`, the first-order signed distance to the edge in pixels,
/// which is also centrally symmetric about an ellipse's centre (no bias in the centroid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    origin: [f32; 2],
    a00: f32,
    a01: f32,
    a11: f32,
    b0: f32,
    b1: f32,
    c: f32,
    /// Front-nappe test `n0 dx + n1 dy + n2 > 0` (only binding for unbounded silhouettes).
    nappe: [f32; 3],
}

impl Coverage {
    /// Fraction of the pixel centred at `(u, v)` inside the silhouette; with `antialias` off, 0 or
    /// 1 by the centre alone.
    #[inline(always)]
    pub fn at(&self, u: f32, v: f32, antialias: bool) -> f32 {
        let dx = u - self.origin[0];
        let dy = v - self.origin[1];
        if self.nappe[0] * dx + self.nappe[1] * dy + self.nappe[2] <= 0.0 {
            return 0.0;
        }
        let gx = self.a00 * dx + self.a01 * dy + self.b0;
        let gy = self.a01 * dx + self.a11 * dy + self.b1;
        let g = dx * (gx + self.b0) + dy * (gy + self.b1) + self.c;
        if !antialias {
            return if g <= 0.0 { 1.0 } else { 0.0 };
        }
        let grad = 2.0 * (gx * gx + gy * gy).sqrt();
        if g <= -0.5 * grad {
            1.0
        } else if g >= 0.5 * grad {
            0.0
        } else {
            0.5 - g / grad
        }
    }
}

impl SphereImage {
    /// Silhouette of the sphere with centre `c` (camera frame, metres) and radius `r`, for focal
    /// length `f` and principal point `(cx, cy)` in pixels.
    pub fn new(c: &Vector3<f64>, r: f64, f: f64, cx: f64, cy: f64) -> Self {
        let k = c.norm_squared() - r * r;
        let in_front = c.z > -r && f > 0.0;
        if !in_front || !k.is_finite() || k <= 0.0 {
            return Self::Hidden;
        }
        // M = c c^T - k I in normalised coords; G = -p^T M p, mapped to pixels around (cx, cy).
        let m00 = c.x * c.x - k;
        let m01 = c.x * c.y;
        let m11 = c.y * c.y - k;
        let m02 = c.x * c.z;
        let m12 = c.y * c.z;
        let m22 = c.z * c.z - k;
        let q = Quadric {
            origin: [cx, cy],
            a00: -m00 / (f * f),
            a01: -m01 / (f * f),
            a11: -m11 / (f * f),
            b0: -m02 / f,
            b1: -m12 / f,
            c: -m22,
        };
        // Front nappe: p . c > 0 with p = (dx / f, dy / f, 1).
        let nappe = [c.x / f, c.y / f, c.z];
        let det = q.a00 * q.a11 - q.a01 * q.a01;
        if c.z > r && det > 0.0 && q.a00 > 0.0 {
            // Centre: A d0 = -b.
            let d0x = (-q.b0 * q.a11 + q.b1 * q.a01) / det;
            let d0y = (-q.b1 * q.a00 + q.b0 * q.a01) / det;
            let g0 = q.c + q.b0 * d0x + q.b1 * d0y;
            if g0 < 0.0 {
                let centre = Point2::new(cx + d0x, cy + d0y);
                let area = std::f64::consts::PI * (-g0) / det.sqrt();
                let half_extent = [(-g0 * q.a11 / det).sqrt(), (-g0 * q.a00 / det).sqrt()];
                let local = q.recentred([centre.x, centre.y]);
                let n = [
                    nappe[0],
                    nappe[1],
                    nappe[0] * d0x + nappe[1] * d0y + nappe[2],
                ];
                return Self::Ellipse {
                    ellipse: Ellipse {
                        centre,
                        area,
                        half_extent,
                    },
                    coverage: local.coverage(n),
                };
            }
        }
        Self::Unbounded {
            coverage: q.coverage(nappe),
        }
    }

    /// The ellipse, when bounded.
    pub fn ellipse(&self) -> Option<&Ellipse> {
        match self {
            Self::Ellipse { ellipse, .. } => Some(ellipse),
            _ => None,
        }
    }
}

impl Quadric {
    /// The same quadric with `d` measured from `o` instead.
    fn recentred(&self, o: [f64; 2]) -> Self {
        let sx = o[0] - self.origin[0];
        let sy = o[1] - self.origin[1];
        let b0 = self.b0 + self.a00 * sx + self.a01 * sy;
        let b1 = self.b1 + self.a01 * sx + self.a11 * sy;
        let c = self.a00 * sx * sx
            + 2.0 * self.a01 * sx * sy
            + self.a11 * sy * sy
            + 2.0 * (self.b0 * sx + self.b1 * sy)
            + self.c;
        Self {
            origin: o,
            b0,
            b1,
            c,
            ..*self
        }
    }

    fn coverage(&self, nappe: [f64; 3]) -> Coverage {
        // Scale so the largest coefficient is ~1: G and grad G scale alike, coverage does not.
        let s = [self.a00, self.a01, self.a11, self.b0, self.b1, self.c]
            .iter()
            .fold(0f64, |m, x| m.max(x.abs()));
        let s = if s > 0.0 && s.is_finite() {
            1.0 / s
        } else {
            1.0
        };
        let ns = nappe.iter().fold(0f64, |m, x| m.max(x.abs()));
        let ns = if ns > 0.0 && ns.is_finite() {
            1.0 / ns
        } else {
            1.0
        };
        Coverage {
            origin: [self.origin[0] as f32, self.origin[1] as f32],
            a00: (self.a00 * s) as f32,
            a01: (self.a01 * s) as f32,
            a11: (self.a11 * s) as f32,
            b0: (self.b0 * s) as f32,
            b1: (self.b1 * s) as f32,
            c: (self.c * s) as f32,
            nappe: [
                (nappe[0] * ns) as f32,
                (nappe[1] * ns) as f32,
                (nappe[2] * ns) as f32,
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: f64 = 700.0;
    const CX: f64 = 320.0;
    const CY: f64 = 240.0;

    #[test]
    fn on_axis_sphere_is_a_centred_circle_of_radius_f_tan_alpha() {
        let (z, r) = (4.0, 0.2);
        let img = SphereImage::new(&Vector3::new(0.0, 0.0, z), r, F, CX, CY);
        let e = img.ellipse().unwrap();
        assert!((e.centre - Point2::new(CX, CY)).norm() < 1e-9);
        let rad = F * r / (z * z - r * r).sqrt();
        assert!((e.equivalent_radius() - rad).abs() < 1e-9);
        assert!((e.half_extent[0] - rad).abs() < 1e-9 && (e.half_extent[1] - rad).abs() < 1e-9);
    }

    /// Off axis the ellipse centre lies beyond the image of the sphere centre, by the closed form
    /// for a sphere in the x-z plane: the silhouette's extreme rays are at angles `theta +- alpha`.
    #[test]
    fn off_axis_centroid_is_pushed_outward_by_the_closed_form() {
        let (r, dist, theta) = (0.3, 2.0f64, 0.5f64);
        let c = Vector3::new(dist * theta.sin(), 0.0, dist * theta.cos());
        let e = *SphereImage::new(&c, r, F, CX, CY).ellipse().unwrap();
        let alpha = (r / dist).asin();
        let u1 = CX + F * (theta - alpha).tan();
        let u2 = CX + F * (theta + alpha).tan();
        let centre_image = CX + F * theta.tan();
        assert!((e.centre.x - 0.5 * (u1 + u2)).abs() < 1e-9);
        assert!((e.half_extent[0] - 0.5 * (u2 - u1)).abs() < 1e-9);
        assert!((e.centre.y - CY).abs() < 1e-9);
        assert!(
            e.centre.x - centre_image > 1.0,
            "bias should be several pixels here"
        );
    }

    #[test]
    fn coverage_is_one_inside_zero_outside_and_a_ramp_at_the_edge() {
        let img = SphereImage::new(&Vector3::new(0.0, 0.0, 4.0), 0.2, F, CX, CY);
        let SphereImage::Ellipse { ellipse, coverage } = img else {
            panic!("expected an ellipse");
        };
        let r = ellipse.equivalent_radius() as f32;
        let (cx, cy) = (CX as f32, CY as f32);
        assert_eq!(coverage.at(cx, cy, true), 1.0);
        assert_eq!(coverage.at(cx + r + 1.0, cy, true), 0.0);
        assert!((coverage.at(cx + r, cy, true) - 0.5).abs() < 1e-3);
        assert!((coverage.at(cx, cy - r + 0.25, true) - 0.75).abs() < 1e-2);
        assert_eq!(coverage.at(cx + r - 0.1, cy, false), 1.0);
        assert_eq!(coverage.at(cx + r + 0.1, cy, false), 0.0);
    }

    #[test]
    fn spheres_behind_or_around_the_camera_are_hidden_and_straddling_ones_unbounded() {
        let hidden = SphereImage::new(&Vector3::new(0.0, 0.0, -3.0), 0.2, F, CX, CY);
        assert_eq!(hidden, SphereImage::Hidden);
        let inside = SphereImage::new(&Vector3::new(0.0, 0.0, 0.1), 0.2, F, CX, CY);
        assert_eq!(inside, SphereImage::Hidden);
        let straddle = SphereImage::new(&Vector3::new(0.5, 0.0, 0.1), 0.2, F, CX, CY);
        let SphereImage::Unbounded { coverage } = straddle else {
            panic!("expected unbounded, got {straddle:?}");
        };
        // Far right of the image is inside the cone (the sphere fills that side), far left not.
        assert_eq!(coverage.at(5000.0, CY as f32, true), 1.0);
        assert_eq!(coverage.at(-5000.0, CY as f32, true), 0.0);
    }
}
