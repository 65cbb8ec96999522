//! Connected components of a bit-packed mask with their statistics, in one pass over runs.
//!
//! Why runs: a blob of area `A` and height `h` has about `h` runs, not `A` pixels, so
//! union-find works on a few hundred runs per frame instead of a label per pixel (imageproc's
//! `connected_components`, the reference in the tests, labels every pixel). Runs come straight
//! out of the words with `trailing_zeros`; the statistics of a run (area, sums of `x`, `y`,
//! `x^2`, `xy`, `y^2`) are closed-form, so moments are exact integers accumulated per root.
//!
//! Order: blobs are listed by their first pixel in raster order (union by the smaller run
//! index makes the root the earliest run), so the output never depends on anything but the
//! mask.

use crate::mask::{BitMask, Rect};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// Pixel connectivity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Connectivity {
    /// Edge neighbours only.
    #[serde(rename = "4")]
    Four,
    /// Edge and corner neighbours (OpenCV's default).
    #[default]
    #[serde(rename = "8")]
    Eight,
}

/// One connected component, in full-image pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Number of pixels.
    pub area: u64,
    /// Bounding box.
    pub bbox: Rect,
    /// Centroid from the first moments, pixel-centre convention (pixel `(i, j)` is at
    /// `(i + 0.5, j + 0.5)`).
    pub centroid: Point2<f64>,
    /// Central second moments per pixel (`mu20 / A`, `mu11 / A`, `mu02 / A`), pixels squared.
    pub cov: [f64; 3],
    /// Index of the first pixel in raster order within the labelled window.
    pub first_pixel: u64,
}

impl Blob {
    /// Radius of the disk with the same area, pixels.
    pub fn equivalent_radius(&self) -> f64 {
        (self.area as f64 / std::f64::consts::PI).sqrt()
    }

    /// 1 for a filled disk, toward 0 for elongated or ragged shapes: the axis ratio of the
    /// moment ellipse times how well the area fills that ellipse (`A / (4 pi sqrt(l1 l2))`,
    /// 1 for a filled ellipse). Moments avoid a perimeter estimate, which is noisy on small
    /// blobs; `1/12` per axis accounts for each pixel's own extent.
    pub fn circularity(&self) -> f64 {
        let [a, b, c] = self.cov;
        let (a, c) = (a + 1.0 / 12.0, c + 1.0 / 12.0);
        let tr = 0.5 * (a + c);
        let disc = (0.25 * (a - c).powi(2) + b * b).sqrt();
        let (l1, l2) = (tr + disc, (tr - disc).max(1e-12));
        let ratio = (l2 / l1).sqrt();
        let fill = self.area as f64 / (4.0 * std::f64::consts::PI * (l1 * l2).sqrt());
        ratio * fill.min(1.0 / fill)
    }
}

#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    /// First pixel.
    start: u32,
    /// Last pixel (inclusive).
    end: u32,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    area: u64,
    sx: u64,
    sy: u64,
    sxx: u64,
    sxy: u64,
    syy: u64,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    first: u64,
}

/// Reusable state of the labeller (no allocation per frame once warm).
#[derive(Debug, Clone, Default)]
pub struct Labeller {
    runs: Vec<Run>,
    parent: Vec<u32>,
    starts: Vec<u32>,
    ends: Vec<u32>,
    blob_of_root: Vec<u32>,
    acc: Vec<Acc>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Sum of `x^2` for `x` in `0..=m`.
fn sq_sum(m: u64) -> u64 {
    m * (m + 1) * (2 * m + 1) / 6
}

impl Labeller {
    /// Labels `mask`, whose pixel `(0, 0)` is image pixel `(origin.0, origin.1)`, and writes the
    /// components with at least `min_area` pixels to `out` (cleared first).
    pub fn label(
        &mut self,
        mask: &BitMask,
        origin: (u32, u32),
        connectivity: Connectivity,
        min_area: u64,
        out: &mut Vec<Blob>,
    ) {
        out.clear();
        self.connect_runs(mask, connectivity);
        self.accumulate(u64::from(mask.width()));
        let (ox, oy) = (f64::from(origin.0), f64::from(origin.1));
        out.extend(
            self.acc
                .iter()
                .filter(|a| a.area >= min_area.max(1))
                .map(|a| {
                    let n = a.area as f64;
                    let (mx, my) = (a.sx as f64 / n, a.sy as f64 / n);
                    Blob {
                        area: a.area,
                        bbox: Rect::new(
                            a.x0 + origin.0,
                            a.y0 + origin.1,
                            a.x1 - a.x0 + 1,
                            a.y1 - a.y0 + 1,
                        ),
                        centroid: Point2::new(mx + 0.5 + ox, my + 0.5 + oy),
                        cov: [
                            a.sxx as f64 / n - mx * mx,
                            a.sxy as f64 / n - mx * my,
                            a.syy as f64 / n - my * my,
                        ],
                        first_pixel: a.first,
                    }
                }),
        );
    }

    /// First pass: the runs of every row, each joined (union-find) to the runs of the row
    /// above that it touches under `connectivity`.
    fn connect_runs(&mut self, mask: &BitMask, connectivity: Connectivity) {
        self.runs.clear();
        self.parent.clear();
        let slack = match connectivity {
            Connectivity::Four => 0,
            Connectivity::Eight => 1,
        };
        let mut prev_rows = 0..0;
        for y in 0..mask.height() {
            self.extract_runs(mask.row(y));
            let first = self.runs.len();
            for (&s, &e) in self.starts.iter().zip(&self.ends) {
                let i = self.runs.len() as u32;
                self.runs.push(Run {
                    y,
                    start: s,
                    end: e,
                });
                self.parent.push(i);
            }
            let cur = first..self.runs.len();
            // Two-pointer sweep over the runs of the previous and this row.
            let (mut p, mut c) = (prev_rows.start, cur.start);
            while p < prev_rows.end && c < cur.end {
                let (pr, cr) = (self.runs[p], self.runs[c]);
                if pr.start <= cr.end + slack && cr.start <= pr.end + slack {
                    union(&mut self.parent, p as u32, c as u32);
                }
                if pr.end < cr.end {
                    p += 1;
                } else {
                    c += 1;
                }
            }
            prev_rows = cur;
        }
    }

    /// Second pass: each component's area, moments and bounding box, components in the order
    /// of their roots (increasing run index); `width` is the mask's.
    fn accumulate(&mut self, width: u64) {
        // Accumulate statistics per root; roots are met in increasing order of their index.
        self.blob_of_root.clear();
        self.blob_of_root.resize(self.runs.len(), u32::MAX);
        self.acc.clear();
        for i in 0..self.runs.len() {
            let root = find(&mut self.parent, i as u32) as usize;
            let Run { y, start, end } = self.runs[i];
            if self.blob_of_root[root] == u32::MAX {
                self.blob_of_root[root] = self.acc.len() as u32;
                self.acc.push(Acc {
                    x0: start,
                    y0: y,
                    x1: end,
                    y1: y,
                    first: u64::from(y) * width + u64::from(start),
                    ..Acc::default()
                });
            }
            let a = &mut self.acc[self.blob_of_root[root] as usize];
            let (s, e, y) = (u64::from(start), u64::from(end), u64::from(y));
            let n = e - s + 1;
            let sx = n * (s + e) / 2;
            let sxx = sq_sum(e) - if s > 0 { sq_sum(s - 1) } else { 0 };
            a.area += n;
            a.sx += sx;
            a.sy += n * y;
            a.sxx += sxx;
            a.sxy += sx * y;
            a.syy += n * y * y;
            a.x0 = a.x0.min(start);
            a.x1 = a.x1.max(end);
            a.y1 = a.y1.max(y as u32);
        }
    }

    /// Fills `starts`/`ends` with the runs of one row. Starts and ends, each in ascending
    /// order, pair up index by index because runs are disjoint and ordered.
    fn extract_runs(&mut self, row: &[u64]) {
        self.starts.clear();
        self.ends.clear();
        let n = row.len();
        for j in 0..n {
            let w = row[j];
            if w == 0 {
                continue;
            }
            let carry_in = if j > 0 { row[j - 1] >> 63 } else { 0 };
            let carry_out = if j + 1 < n { row[j + 1] & 1 } else { 0 };
            let mut starts = w & !((w << 1) | carry_in);
            let mut ends = w & !((w >> 1) | (carry_out << 63));
            let base = 64 * j as u32;
            while starts != 0 {
                self.starts.push(base + starts.trailing_zeros());
                starts &= starts - 1;
            }
            while ends != 0 {
                self.ends.push(base + ends.trailing_zeros());
                ends &= ends - 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, Luma};
    use proptest::prelude::*;

    /// Components and statistics from imageproc's per-pixel labels, computed naively.
    fn reference(img: &GrayImage, conn: Connectivity) -> Vec<(u64, Rect, [u64; 5], u64)> {
        let c = match conn {
            Connectivity::Four => imageproc::region_labelling::Connectivity::Four,
            Connectivity::Eight => imageproc::region_labelling::Connectivity::Eight,
        };
        // imageproc 0.26 panics (union-find index assertion) on a one-pixel foreground image
        // with 4-connectivity; that image's answer is plain: one component of that pixel.
        if img.width() * img.height() == 1 {
            return if img.get_pixel(0, 0)[0] != 0 {
                vec![(1, Rect::new(0, 0, 1, 1), [0; 5], 0)]
            } else {
                Vec::new()
            };
        }
        let labels = imageproc::region_labelling::connected_components(img, c, Luma([0u8]));
        let mut map: std::collections::BTreeMap<u32, (u64, [u32; 4], [u64; 5], u64)> =
            Default::default();
        for (x, y, l) in labels.enumerate_pixels() {
            if l[0] == 0 {
                continue;
            }
            let e = map.entry(l[0]).or_insert((
                0,
                [x, y, x, y],
                [0; 5],
                u64::from(y * img.width() + x),
            ));
            e.0 += 1;
            e.1 = [e.1[0].min(x), e.1[1].min(y), e.1[2].max(x), e.1[3].max(y)];
            let (x, y) = (u64::from(x), u64::from(y));
            for (s, v) in e.2.iter_mut().zip([x, y, x * x, x * y, y * y]) {
                *s += v;
            }
        }
        let mut v: Vec<_> = map
            .into_values()
            .map(|(a, b, m, f)| {
                (
                    a,
                    Rect::new(b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1),
                    m,
                    f,
                )
            })
            .collect();
        v.sort_by_key(|t| t.3);
        v
    }

    fn mask_strategy() -> impl Strategy<Value = GrayImage> {
        (1u32..150, 1u32..40, 0u32..=4).prop_flat_map(|(w, h, density)| {
            proptest::collection::vec(0u32..4, (w * h) as usize).prop_map(move |v| {
                GrayImage::from_fn(w, h, |x, y| {
                    let on = match density {
                        0 => false,
                        4 => true,
                        d => v[(y * w + x) as usize] < d,
                    };
                    Luma([if on { 255 } else { 0 }])
                })
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn components_match_imageproc(img in mask_strategy(), eight in any::<bool>()) {
            let conn = if eight { Connectivity::Eight } else { Connectivity::Four };
            let mut l = Labeller::default();
            let mut blobs = Vec::new();
            l.label(&BitMask::from_gray(&img), (0, 0), conn, 1, &mut blobs);
            let want = reference(&img, conn);
            prop_assert_eq!(blobs.len(), want.len());
            for (b, (area, bbox, m, first)) in blobs.iter().zip(&want) {
                prop_assert_eq!(b.area, *area);
                prop_assert_eq!(b.bbox, *bbox);
                prop_assert_eq!(b.first_pixel, *first);
                let n = *area as f64;
                let (mx, my) = (m[0] as f64 / n, m[1] as f64 / n);
                prop_assert!((b.centroid.x - (mx + 0.5)).abs() < 1e-9);
                prop_assert!((b.centroid.y - (my + 0.5)).abs() < 1e-9);
                let cov = [m[2] as f64 / n - mx * mx, m[3] as f64 / n - mx * my, m[4] as f64 / n - my * my];
                for (a, w) in b.cov.iter().zip(cov) {
                    prop_assert!((a - w).abs() < 1e-6 * (1.0 + w.abs()));
                }
            }
        }
    }

    #[test]
    fn origin_offsets_and_min_area_filter() {
        let mut m = BitMask::new(10, 5);
        m.set(1, 1, true);
        for x in 4..9 {
            m.set(x, 3, true);
        }
        let mut l = Labeller::default();
        let mut out = Vec::new();
        l.label(&m, (100, 50), Connectivity::Eight, 2, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].bbox, Rect::new(104, 53, 5, 1));
        assert!((out[0].centroid.x - 106.5).abs() < 1e-12);
        assert!((out[0].centroid.y - 53.5).abs() < 1e-12);
    }

    #[test]
    fn disk_is_circular_and_a_bar_is_not() {
        let mut m = BitMask::new(64, 64);
        for y in 0..64u32 {
            for x in 0..64u32 {
                let (dx, dy) = (x as f64 - 31.5, y as f64 - 31.5);
                m.set(x, y, dx * dx + dy * dy <= 20.0 * 20.0);
            }
        }
        let mut bar = BitMask::new(64, 64);
        for x in 0..60 {
            for y in 0..4 {
                bar.set(x, y, true);
            }
        }
        let mut l = Labeller::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        l.label(&m, (0, 0), Connectivity::Eight, 1, &mut a);
        l.label(&bar, (0, 0), Connectivity::Eight, 1, &mut b);
        assert!(a[0].circularity() > 0.95, "{}", a[0].circularity());
        assert!(b[0].circularity() < 0.2, "{}", b[0].circularity());
        assert!((a[0].equivalent_radius() - 20.0).abs() < 0.2);
    }
}
