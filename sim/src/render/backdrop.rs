//! Backgrounds other than the room: a picture at infinity, or one flat colour.

use super::room::{Room, RowRays};
use super::sampler::Projective;
use super::texture::Texture;

/// A picture on the plane at infinity ahead (`+Y`): a direction `D` lands at tangent coordinates
/// `(D.x / D.y, D.z / D.y)`, a ratio of linear functions of `u` along a row.
#[derive(Debug, Clone)]
pub(crate) struct Backdrop {
    texture: Texture,
    /// Texels per unit tangent.
    k: f64,
}

impl Backdrop {
    /// The picture spans `hfov_rad` horizontally; texels are square.
    pub(crate) fn new(texture: Texture, hfov_rad: f64) -> Self {
        let k = 0.5 * texture.width() as f64 / (0.5 * hfov_rad).tan();
        Self { texture, k }
    }

    fn shade_row(&self, rays: &RowRays, out: &mut [u32], cols: (usize, usize)) {
        let (w, h) = (self.texture.width() as f64, self.texture.height() as f64);
        let k = self.k;
        let (e, bu, bv) = (&rays.e, &rays.bu, &rays.bv);
        // Pixels looking ahead (D.y > EPS) form one interval since D.y is linear in u.
        const EPS: f64 = 1e-6;
        let n = out.len();
        let first_ahead = |u: f64| ((u - 0.5).max(0.0).ceil() as usize).min(n);
        let (ia, ib) = if bu.y == 0.0 {
            if e.y > EPS {
                (0, n)
            } else {
                (0, 0)
            }
        } else {
            let root = (EPS - e.y) / bu.y;
            if bu.y > 0.0 {
                (first_ahead(root), n)
            } else {
                (0, first_ahead(root))
            }
        };
        let p = Projective {
            b: e.y as f32,
            m: bu.y as f32,
            n: bv.y as f32,
            x0: (0.5 * w) as f32,
            xa: (k * e.x) as f32,
            xu: (k * bu.x) as f32,
            xv: (k * bv.x) as f32,
            y0: (0.5 * h) as f32,
            ya: (-k * e.z) as f32,
            yu: (-k * bu.z) as f32,
            yv: (-k * bv.z) as f32,
        };
        if ia < ib {
            self.texture
                .sample_span_cols(&p, ia, &mut out[ia..ib], cols);
        }
        // Looking sideways or backwards: the nearest border of the picture.
        let (c0, c1) = (cols.0.min(n), cols.1.min(n));
        for (i, o) in out.iter_mut().enumerate().take(c1).skip(c0) {
            if (ia..ib).contains(&i) {
                continue;
            }
            let u = i as f64 + 0.5;
            let d = e + bu * u;
            let border = Projective::constant(
                if d.x > 0.0 { w as f32 } else { 0.0 },
                if d.z > 0.0 { 0.0 } else { h as f32 },
            );
            self.texture
                .sample_span(&border, 0, std::slice::from_mut(o));
        }
    }
}

/// What lies behind every object.
#[derive(Debug, Clone)]
pub(crate) enum Background {
    Room(std::sync::Arc<Room>),
    Backdrop(Backdrop),
    /// One packed colour.
    Plain(u32),
}

impl Background {
    /// Colours of one row, one packed texel per pixel, at least in columns `cols.0..cols.1`
    /// (there the same bits whatever `cols`).
    pub(crate) fn shade_row(&self, rays: &RowRays, out: &mut [u32], cols: (usize, usize)) {
        match self {
            Self::Room(room) => room.shade_row(rays, out, cols),
            Self::Backdrop(b) => b.shade_row(rays, out, cols),
            Self::Plain(c) => {
                let n = out.len();
                out[cols.0.min(n)..cols.1.min(n)].fill(*c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::texture::unpack;
    use nalgebra::Vector3;

    #[test]
    fn straight_ahead_is_the_picture_centre_and_behind_is_the_border() {
        // Left half dark, right half bright; top row marked.
        let tex = Texture::from_fn(64, 32, |i, j| {
            [
                if i < 32 { 10.0 } else { 200.0 },
                if j == 0 { 255.0 } else { 0.0 },
                0.0,
            ]
        });
        let b = Backdrop::new(tex, 90f64.to_radians());
        let rays = RowRays {
            centre: Vector3::zeros(),
            // Pixel 0 looks 15 deg left (the dark half), pixel 2 36 deg right (the bright half).
            e: Vector3::new(-0.5 - 0.01, 1.0, 0.0),
            bu: Vector3::new(0.5, 0.0, 0.0),
            bv: Vector3::zeros(),
        };
        let mut out = [0u32; 3];
        b.shade_row(&rays, &mut out, (0, usize::MAX));
        assert_eq!(unpack(out[0])[0], 10.0);
        assert_eq!(unpack(out[2])[0], 200.0);
        let back = RowRays {
            centre: Vector3::zeros(),
            e: Vector3::new(0.0, -1.0, 1.0),
            bu: Vector3::zeros(),
            bv: Vector3::zeros(),
        };
        let mut out = [0u32; 2];
        b.shade_row(&back, &mut out, (0, usize::MAX));
        assert_eq!(unpack(out[0]), [10.0, 255.0, 0.0]);
        assert_eq!(out[0], out[1]);
    }
}
