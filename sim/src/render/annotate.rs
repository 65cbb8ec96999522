//! Marks the ground truth on rendered images, for people to look at: a cross on the image of the
//! target centre and a ring with a dot on the disk's true centroid (they differ off-axis).

use super::{EyeTruth, GroundTruth};
use image::{Rgb, RgbImage};
use nalgebra::Point2;
use vision::frame::StereoFrame;

/// Colour of the centre cross.
pub const CENTRE_COLOUR: Rgb<u8> = Rgb([0, 255, 0]);
/// Colour of the centroid ring and dot.
pub const CENTROID_COLOUR: Rgb<u8> = Rgb([255, 0, 255]);
/// Gap between the two images of a side-by-side picture, pixels.
pub const GAP_PX: u32 = 8;

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Pixel containing the image point `p` (pixel `(i, j)` covers `[i, i+1) x [j, j+1)`).
fn pixel(p: &Point2<f64>) -> (i64, i64) {
    (p.x.floor() as i64, p.y.floor() as i64)
}

/// Draws one eye's truth: the centre cross (green) and the centroid ring (magenta). Points off
/// the image are clipped; missing ones are skipped.
pub fn mark_eye(img: &mut RgbImage, truth: &EyeTruth) {
    if let Some(c) = truth
        .centre_px
        .filter(|c| c.x.is_finite() && c.y.is_finite())
    {
        let (x, y) = pixel(&c);
        for d in -7i64..=7 {
            if d.abs() > 1 {
                put(img, x + d, y, CENTRE_COLOUR);
                put(img, x, y + d, CENTRE_COLOUR);
            }
        }
    }
    if let Some(c) = truth
        .centroid_px
        .filter(|c| c.x.is_finite() && c.y.is_finite())
    {
        let (x, y) = pixel(&c);
        put(img, x, y, CENTROID_COLOUR);
        let r = 4.0f64;
        for k in 0..64 {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            let (px, py) = (c.x + r * a.cos(), c.y + r * a.sin());
            put(img, px.floor() as i64, py.floor() as i64, CENTROID_COLOUR);
        }
    }
}

/// Both images of a frame with their truth marked (copies; the frame is left as rendered).
pub fn marked(frame: &StereoFrame, truth: &GroundTruth) -> (RgbImage, RgbImage) {
    let (mut l, mut r) = (frame.left.clone(), frame.right.clone());
    mark_eye(&mut l, &truth.left);
    mark_eye(&mut r, &truth.right);
    (l, r)
}

/// Left and right next to each other, [`GAP_PX`] of black between them.
pub fn side_by_side(left: &RgbImage, right: &RgbImage) -> RgbImage {
    let (w, h) = (left.width(), left.height().max(right.height()));
    let mut out = RgbImage::new(w + GAP_PX + right.width(), h);
    for (x, y, p) in left.enumerate_pixels() {
        out.put_pixel(x, y, *p);
    }
    for (x, y, p) in right.enumerate_pixels() {
        out.put_pixel(w + GAP_PX + x, y, *p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_land_on_the_truth_and_clip_at_the_border() {
        let mut img = RgbImage::new(40, 30);
        let truth = EyeTruth {
            centre_px: Some(Point2::new(10.5, 10.5)),
            centroid_px: Some(Point2::new(38.9, 29.9)),
            ..EyeTruth::default()
        };
        mark_eye(&mut img, &truth);
        assert_eq!(*img.get_pixel(15, 10), CENTRE_COLOUR);
        assert_eq!(*img.get_pixel(10, 5), CENTRE_COLOUR);
        assert_eq!(*img.get_pixel(10, 10), Rgb([0, 0, 0]), "centre left open");
        assert_eq!(*img.get_pixel(38, 29), CENTROID_COLOUR);
        let none = EyeTruth::default();
        let before = img.clone();
        mark_eye(&mut img, &none);
        assert_eq!(img, before);
    }

    #[test]
    fn side_by_side_places_the_right_image_after_the_gap() {
        let l = RgbImage::from_pixel(3, 2, Rgb([1, 2, 3]));
        let r = RgbImage::from_pixel(3, 2, Rgb([9, 9, 9]));
        let s = side_by_side(&l, &r);
        assert_eq!(s.dimensions(), (6 + GAP_PX, 2));
        assert_eq!(*s.get_pixel(2, 1), Rgb([1, 2, 3]));
        assert_eq!(*s.get_pixel(3, 0), Rgb([0, 0, 0]));
        assert_eq!(*s.get_pixel(3 + GAP_PX, 1), Rgb([9, 9, 9]));
    }
}
