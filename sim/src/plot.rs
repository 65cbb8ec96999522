//! PNG line plots shared by every command (runs, analysis, sweeps, batches), drawn with
//! plotters and a font compiled into the binary (no system fonts needed).

use crate::SimError;
use image::ImageEncoder;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// One named curve.
pub struct Series<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
}

/// A vertical marker line (e.g. a delay margin) with a label.
pub struct Marker<'a> {
    pub label: &'a str,
    pub x: f64,
    pub color: RGBColor,
}

/// One panel of a figure.
pub struct Panel<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub series: Vec<Series<'a>>,
    pub markers: Vec<Marker<'a>>,
}

/// A qualitative palette that reads well on white.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font compiled in; failure would be a build defect.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = panel.series.iter().flat_map(|s| s.points.iter());
    let finite = pts.filter(|(x, y)| x.is_finite() && y.is_finite() && (!panel.log_x || *x > 0.0));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in finite {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    for m in &panel.markers {
        if m.x.is_finite() {
            x0 = x0.min(m.x);
            x1 = x1.max(m.x);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if y0 > y1 {
        // markers but no finite point: an empty unit range, not f64::MAX..f64::MIN (plotters
        // would never finish laying out the mesh of an infinite range)
        (y0, y1) = (0.0, 1.0);
    }
    if x1 - x0 <= 0.0 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 <= 1e-12 * y0.abs().max(1.0) {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    ((x0, x1), (y0 - pad, y1 + pad))
}

/// Draws panels stacked vertically into one PNG of `width` x `height_per_panel * n` pixels.
pub fn draw(
    path: &Path,
    panels: &[Panel],
    width: u32,
    height_per_panel: u32,
) -> Result<(), SimError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| SimError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let height = height_per_panel * panels.len().max(1) as u32;
    // Drawn into memory and written by us, so that a write error reads as the OS says it.
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas) {
            let ((x0, x1), (y0, y1)) = bounds(panel);
            let mut builder = ChartBuilder::on(&area);
            builder
                .caption(panel.title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(70);
            macro_rules! body {
                ($chart:expr) => {{
                    let mut chart = $chart;
                    chart
                        .configure_mesh()
                        .x_desc(panel.x_label)
                        .y_desc(panel.y_label)
                        .label_style(("sans-serif", 14))
                        .draw()
                        .map_err(|e| err(&e))?;
                    for s in &panel.series {
                        let pts = s
                            .points
                            .iter()
                            .copied()
                            .filter(|(x, y)| x.is_finite() && y.is_finite());
                        let color = s.color;
                        chart
                            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                            .map_err(|e| err(&e))?
                            .label(s.label)
                            .legend(move |(x, y)| {
                                PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                            });
                    }
                    for m in &panel.markers {
                        let color = m.color;
                        chart
                            .draw_series(DashedLineSeries::new(
                                [(m.x, y0), (m.x, y1)],
                                6,
                                4,
                                color.stroke_width(2),
                            ))
                            .map_err(|e| err(&e))?
                            .label(m.label)
                            .legend(move |(x, y)| {
                                PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                            });
                    }
                    chart
                        .configure_series_labels()
                        .background_style(WHITE.mix(0.8))
                        .border_style(BLACK)
                        .label_font(("sans-serif", 14))
                        .draw()
                        .map_err(|e| err(&e))?;
                }};
            }
            if panel.log_x {
                let x0 = x0.max(1e-12);
                body!(builder
                    .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(|e| err(&e))?);
            } else {
                body!(builder
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(|e| err(&e))?);
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&pixels, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| err(&e))?;
    std::fs::write(path, png).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod bounds_tests {
    use super::*;

    #[test]
    fn markers_without_points_give_a_finite_range() {
        let panel = Panel {
            title: "t",
            x_label: "x",
            y_label: "y",
            log_x: false,
            series: vec![Series {
                label: "empty",
                points: vec![(0.5, f64::NAN)],
                color: PALETTE[0],
            }],
            markers: vec![Marker {
                label: "m",
                x: 0.97,
                color: PALETTE[1],
            }],
        };
        let ((x0, x1), (y0, y1)) = bounds(&panel);
        for v in [x0, x1, y0, y1] {
            assert!(v.is_finite() && v.abs() < 10.0, "{x0} {x1} {y0} {y1}");
        }
        assert!(x0 < x1 && y0 < y1);
    }
}
