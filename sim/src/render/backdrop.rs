//! Backgrounds other than the room: a picture at infinity, or one flat colour.

use super::room::{Room, RowRays};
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

    fn shade_row(&self, rays: &RowRays, out: &mut [f32]) {
        let (w, h) = (self.texture.width() as f32, self.texture.height() as f32);
        let k = self.k as f32;
        let [ex, ey, ez] = [rays.e.x as f32, rays.e.y as f32, rays.e.z as f32];
        let [bx, by, bz] = [rays.bu.x as f32, rays.bu.y as f32, rays.bu.z as f32];
        for (i, px) in out.chunks_exact_mut(3).enumerate() {
            let u = i as f32 + 0.5;
            let (dx, dy, dz) = (ex + bx * u, ey + by * u, ez + bz * u);
            let (x, y) = if dy > 1e-6 {
                let inv = 1.0 / dy;
                (0.5 * w + k * dx * inv, 0.5 * h - k * dz * inv)
            } else {
                // Looking sideways or backwards: the nearest border.
                (
                    if dx > 0.0 { w } else { 0.0 },
                    if dz > 0.0 { 0.0 } else { h },
                )
            };
            px.copy_from_slice(&self.texture.bilinear(x, y));
        }
    }
}

/// What lies behind every object.
#[derive(Debug, Clone)]
pub(crate) enum Background {
    Room(Box<Room>),
    Backdrop(Backdrop),
    Plain([f32; 3]),
}

impl Background {
    /// Colours of one row (`out` holds `3 * width` values, 0..=255).
    pub(crate) fn shade_row(&self, rays: &RowRays, out: &mut [f32]) {
        match self {
            Self::Room(room) => room.shade_row(rays, out),
            Self::Backdrop(b) => b.shade_row(rays, out),
            Self::Plain(c) => {
                for px in out.chunks_exact_mut(3) {
                    px.copy_from_slice(c);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            // u = 0.5 looks 45 deg left... u = 1.5 straight ahead... u = 2.5 right.
            e: Vector3::new(-0.5 - 0.01, 1.0, 0.0),
            bu: Vector3::new(0.5, 0.0, 0.0),
        };
        let mut out = [0f32; 9];
        b.shade_row(&rays, &mut out);
        assert_eq!(out[0], 10.0);
        assert_eq!(out[6], 200.0);
        let back = RowRays {
            centre: Vector3::zeros(),
            e: Vector3::new(0.0, -1.0, 1.0),
            bu: Vector3::zeros(),
        };
        let mut out = [0f32; 3];
        b.shade_row(&back, &mut out);
        assert_eq!(out, [10.0, 255.0, 0.0]);
    }
}
