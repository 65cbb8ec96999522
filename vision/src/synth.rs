//! Synthetic stereo test frames: shaded disks on a textured background with sensor noise.
//!
//! Why here and not in `sim`: the vision crate's benches, examples and tests need frames with a
//! known answer without depending on the renderer (which lives in `sim`, which depends on this
//! crate). The disks are drawn with exact-enough anti-aliasing (16 sub-samples on edge pixels),
//! so the true centroid is the disk centre to well under 0.05 px; every pixel's noise is a hash
//! of (seed, eye, pixel), so frames are reproducible.

use crate::camera::HeadPose;
use crate::frame::StereoFrame;
use image::RgbImage;

/// One disk, given in the left image; the right image shows it `disparity_px` to the left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    /// Centre in the left image, pixels (pixel-edge convention: pixel `(i, j)` spans
    /// `[i, i+1) x [j, j+1)`).
    pub centre: [f64; 2],
    pub radius_px: f64,
    pub disparity_px: f64,
    /// Albedo, 8-bit RGB.
    pub colour: [u8; 3],
}

/// A scene of disks over a background.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthScene {
    pub width: u32,
    pub height: u32,
    /// Painted in order (later disks occlude earlier ones).
    pub disks: Vec<Disk>,
    /// Standard deviation-like amplitude of uniform sensor noise, grey levels (0 = none).
    pub noise: f64,
    /// Draw a grey/green/blue checker-and-gradient background (else plain dark grey).
    pub textured: bool,
    pub seed: u64,
}

fn mix64(mut x: u64) -> u64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^ (x >> 33)
}

impl SynthScene {
    /// A red ball of radius `r` at `centre` with disparity `d`, noise 6, textured background.
    pub fn ball(width: u32, height: u32, centre: [f64; 2], r: f64, d: f64) -> Self {
        Self {
            width,
            height,
            disks: vec![Disk {
                centre,
                radius_px: r,
                disparity_px: d,
                colour: [210, 40, 30],
            }],
            noise: 6.0,
            textured: true,
            seed: 1,
        }
    }

    fn background(&self, x: u32, y: u32) -> [f64; 3] {
        if !self.textured {
            return [60.0, 60.0, 60.0];
        }
        let checker = ((x / 24) + (y / 24)).is_multiple_of(2);
        let g = 70.0 + 60.0 * (y as f64 / self.height.max(1) as f64);
        if checker {
            [g * 0.9, g, g * 0.8]
        } else {
            [g * 0.5, g * 0.7, g * 1.1]
        }
    }

    /// Coverage of pixel `(x, y)` by a disk centred at `(cx, cy)`.
    fn coverage(x: u32, y: u32, cx: f64, cy: f64, r: f64) -> f64 {
        let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
        let d = ((px - cx).powi(2) + (py - cy).powi(2)).sqrt();
        if d <= r - 0.75 {
            return 1.0;
        }
        if d >= r + 0.75 {
            return 0.0;
        }
        let mut n = 0;
        for i in 0..4 {
            for j in 0..4 {
                let sx = x as f64 + (i as f64 + 0.5) / 4.0;
                let sy = y as f64 + (j as f64 + 0.5) / 4.0;
                if (sx - cx).powi(2) + (sy - cy).powi(2) <= r * r {
                    n += 1;
                }
            }
        }
        n as f64 / 16.0
    }

    fn draw(&self, eye: u64, shift_sign: f64) -> RgbImage {
        let mut img = RgbImage::new(self.width, self.height);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let mut c = self.background(x, y);
            for d in &self.disks {
                let cx = d.centre[0] + shift_sign * d.disparity_px;
                let cov = Self::coverage(x, y, cx, d.centre[1], d.radius_px);
                if cov > 0.0 {
                    // Lambert-like shading: brighter toward the upper left.
                    let (nx, ny) = (
                        (x as f64 + 0.5 - cx) / d.radius_px,
                        (y as f64 + 0.5 - d.centre[1]) / d.radius_px,
                    );
                    let shade = (0.75 - 0.3 * nx - 0.3 * ny).clamp(0.35, 1.0);
                    for (ck, a) in c.iter_mut().zip(d.colour) {
                        *ck = (1.0 - cov) * *ck + cov * f64::from(a) * shade;
                    }
                }
            }
            let h = mix64(self.seed ^ (eye << 62) ^ (u64::from(y) << 32) ^ u64::from(x));
            for (k, ck) in c.iter().enumerate() {
                let u = ((h >> (16 * k)) & 0xffff) as f64 / 65535.0 - 0.5;
                p.0[k] = (ck + 2.0 * self.noise * u).round().clamp(0.0, 255.0) as u8;
            }
        }
        img
    }

    /// The stereo frame at zoom 1, pose zero.
    pub fn frame(&self) -> StereoFrame {
        StereoFrame {
            left: self.draw(0, 0.0),
            right: self.draw(1, -1.0),
            t_capture_s: 0.0,
            pose: HeadPose {
                pan: 0.0,
                tilt: 0.0,
                zoom: 1.0,
            },
            eyes: None,
        }
    }
}
