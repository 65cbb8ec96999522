//! Line plots shared by every command (runs, analysis, sweeps, batches), drawn with plotters
//! and a font compiled into the binary (no system fonts needed). Every figure is written
//! twice from the same panels: a PNG and an SVG beside it (`x.png`, `x.svg`); the SVG text is
//! also returned, for `report.html`.
//!
//! Layout rules (what a reviewer expects of a figure):
//! * the legend sits in a column right of each panel's plotting area, never over the data;
//! * every axis label carries its unit in brackets (`t [s]`, `zoom factor [1]`);
//! * shaded x-intervals ([`Band`]) mark regions such as an unstable range or a confidence
//!   interval, under the curves;
//! * colours come from one mapping, quantity -> colour ([`Quantity`]), so the same quantity
//!   has the same colour in every plot of every command; curves that differ only by a
//!   parameter (one per delay, per kp, per sweep combination) take [`family`] colours.

use crate::SimError;
use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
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

/// A shaded x-interval over the whole height of a panel (e.g. an unstable region, a
/// confidence interval), drawn under the curves. Bands with the same label share one legend
/// entry.
pub struct Band<'a> {
    pub label: &'a str,
    pub x0: f64,
    pub x1: f64,
    pub color: RGBColor,
    /// Fill opacity, 0..1.
    pub opacity: f64,
}

/// One panel of a figure.
pub struct Panel<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub series: Vec<Series<'a>>,
    pub markers: Vec<Marker<'a>>,
    pub bands: Vec<Band<'a>>,
}

/// What [`draw`] wrote: the PNG, the SVG beside it and the SVG's text.
#[derive(Debug, Clone)]
pub struct Figure {
    pub png: PathBuf,
    pub svg_path: PathBuf,
    /// The SVG document (`<svg ...>...</svg>`, no XML prolog).
    pub svg: String,
    /// Title of the first panel.
    pub title: String,
}

/// The quantities the plots show, each with its one colour (see the module docs). The
/// mapping is the contract of every figure; `docs/reports.md` lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// What the loop does: the head's angle, the loop's frequency response with the exact
    /// delay, a histogram's counts.
    Response,
    /// The target's true bearing (the reference the head follows).
    Target,
    /// Tracking error (angle between gaze and target).
    TrackingError,
    /// The Pade-approximated loop.
    Pade,
    /// Reference levels: 0 dB, -180 deg.
    Reference,
    /// Gain crossover (where the phase margin is read).
    GainCrossover,
    /// Phase crossover (where the gain margin is read).
    PhaseCrossover,
    /// Continuous-time delay margin of the analysis.
    ContinuousMargin,
    /// Sampled-data delay margin of the analysis at the frame rate.
    SampledMargin,
    /// Stability boundary found by simulation (bisection).
    SimulatedBoundary,
    /// Median latency of the real pipeline.
    LatencyP50,
    /// 99th-percentile latency of the real pipeline.
    LatencyP99,
    /// A sample mean and its confidence interval.
    Mean,
    /// Shading of unstable regions.
    Unstable,
    /// The closed loop `|T|` (jitter-margin check).
    ClosedLoop,
    /// The jitter-margin bound `1 / (J w)`.
    JitterBound,
}

impl Quantity {
    /// Every quantity, in the order of the docs' table.
    pub const ALL: [Quantity; 16] = [
        Quantity::Response,
        Quantity::Target,
        Quantity::TrackingError,
        Quantity::Pade,
        Quantity::Reference,
        Quantity::GainCrossover,
        Quantity::PhaseCrossover,
        Quantity::ContinuousMargin,
        Quantity::SampledMargin,
        Quantity::SimulatedBoundary,
        Quantity::LatencyP50,
        Quantity::LatencyP99,
        Quantity::Mean,
        Quantity::Unstable,
        Quantity::ClosedLoop,
        Quantity::JitterBound,
    ];

    /// The quantity's colour.
    pub const fn color(self) -> RGBColor {
        match self {
            Quantity::Response => RGBColor(31, 119, 180),
            Quantity::Target => RGBColor(0, 0, 0),
            Quantity::TrackingError => RGBColor(214, 39, 40),
            Quantity::Pade => RGBColor(148, 103, 189),
            Quantity::Reference => RGBColor(127, 127, 127),
            Quantity::GainCrossover => RGBColor(44, 160, 44),
            Quantity::PhaseCrossover => RGBColor(23, 190, 207),
            Quantity::ContinuousMargin => RGBColor(255, 127, 14),
            Quantity::SampledMargin => RGBColor(140, 86, 75),
            Quantity::SimulatedBoundary => RGBColor(227, 119, 194),
            Quantity::LatencyP50 => RGBColor(188, 189, 34),
            Quantity::LatencyP99 => RGBColor(110, 110, 0),
            Quantity::Mean => RGBColor(184, 134, 11),
            Quantity::Unstable => RGBColor(230, 60, 60),
            Quantity::ClosedLoop => RGBColor(0, 128, 128),
            Quantity::JitterBound => RGBColor(90, 60, 160),
        }
    }

    /// Name in the docs' table.
    pub const fn name(self) -> &'static str {
        match self {
            Quantity::Response => "response (head angle, loop |L| and phase, counts)",
            Quantity::Target => "target bearing",
            Quantity::TrackingError => "tracking error",
            Quantity::Pade => "Pade approximation",
            Quantity::Reference => "reference level (0 dB, -180 deg)",
            Quantity::GainCrossover => "gain crossover (phase margin)",
            Quantity::PhaseCrossover => "phase crossover (gain margin)",
            Quantity::ContinuousMargin => "continuous delay margin",
            Quantity::SampledMargin => "sampled-data delay margin",
            Quantity::SimulatedBoundary => "simulated stability boundary",
            Quantity::LatencyP50 => "pipeline latency p50",
            Quantity::LatencyP99 => "pipeline latency p99",
            Quantity::Mean => "mean and its 95 % confidence interval",
            Quantity::Unstable => "unstable region (shaded)",
            Quantity::ClosedLoop => "closed loop |T|",
            Quantity::JitterBound => "jitter-margin bound 1/(J w)",
        }
    }
}

/// Colours of curves that differ only by a parameter (one per delay, per kp, per sweep
/// combination), chosen apart from the marker quantities they share plots with (margins,
/// boundary, latencies, unstable shading).
pub const FAMILY: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
    RGBColor(127, 127, 127),
];

/// The `i`-th family colour (cycling).
pub fn family(i: usize) -> RGBColor {
    FAMILY[i % FAMILY.len()]
}

/// The former qualitative palette, kept for callers outside the crate's figures; the
/// figures use [`Quantity`] and [`family`].
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// An axis label for a scenario key, with the unit its name ends in (`latency.tau_s` ->
/// `latency.tau_s [s]`); a key without a unit suffix is taken as dimensionless (`[1]`).
pub fn key_axis_label(key: &str) -> String {
    const UNITS: [(&str, &str); 13] = [
        ("_rad_s", "rad/s"),
        ("_deg_s", "deg/s"),
        ("_per_s", "1/s"),
        ("_hz", "Hz"),
        ("_deg", "deg"),
        ("_rad", "rad"),
        ("_px", "px"),
        ("_pct", "%"),
        ("_ms", "ms"),
        ("_mm", "mm"),
        ("_m", "m"),
        ("_s", "s"),
        ("_v", "V"),
    ];
    let last = key.rsplit('.').next().unwrap_or(key);
    let unit = UNITS
        .iter()
        .find(|(suffix, _)| last.ends_with(suffix))
        .map_or("1", |(_, u)| u);
    format!("{key} [{unit}]")
}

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
        if m.x.is_finite() && (!panel.log_x || m.x > 0.0) {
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

const LABEL_FONT: u32 = 14;
/// Sample (line or swatch) width and the gaps of a legend entry, px.
const LEGEND_SAMPLE: i32 = 26;
const LEGEND_GAP: i32 = 8;
const LEGEND_ROW: i32 = 20;
const LEGEND_MIN: u32 = 140;
const LEGEND_MAX: u32 = 520;

/// What one legend row shows.
enum Sample {
    Line(RGBColor),
    Dashed(RGBColor),
    Swatch(RGBColor, f64),
}

fn legend_entries<'a>(panel: &'a Panel) -> Vec<(&'a str, Sample)> {
    let mut v: Vec<(&str, Sample)> = Vec::new();
    for s in &panel.series {
        v.push((s.label, Sample::Line(s.color)));
    }
    for m in &panel.markers {
        v.push((m.label, Sample::Dashed(m.color)));
    }
    for b in &panel.bands {
        if !v.iter().any(|(l, _)| *l == b.label) {
            v.push((b.label, Sample::Swatch(b.color, b.opacity)));
        }
    }
    v.retain(|(l, _)| !l.is_empty());
    v
}

fn text_width(text: &str) -> u32 {
    let font: FontDesc = ("sans-serif", LABEL_FONT).into_font();
    font.box_size(text)
        .map(|(w, _)| w)
        .unwrap_or(8 * text.chars().count() as u32)
}

/// Width of the legend column: the longest label of any panel, within bounds.
fn legend_width(panels: &[Panel]) -> u32 {
    let longest = panels
        .iter()
        .flat_map(legend_entries)
        .map(|(l, _)| text_width(l))
        .max()
        .unwrap_or(0);
    (longest + (LEGEND_SAMPLE + 3 * LEGEND_GAP) as u32).clamp(LEGEND_MIN, LEGEND_MAX)
}

/// `text` cut with an ellipsis to fit `width` px.
fn fit(text: &str, width: u32) -> String {
    if text_width(text) <= width {
        return text.to_string();
    }
    let mut chars: Vec<char> = text.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let t: String = chars.iter().collect::<String>() + "…";
        if text_width(&t) <= width {
            return t;
        }
    }
    String::new()
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    chart_width: u32,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas) {
        let ((x0, x1), (y0, y1)) = bounds(panel);
        let (chart_area, legend_area) = area.split_horizontally(chart_width);
        let mut builder = ChartBuilder::on(&chart_area);
        builder
            .caption(panel.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70);
        // Top of the plotting area in absolute pixels, for the legend to line up with.
        let plot_top: i32;
        macro_rules! body {
            ($chart:expr, $xlo:expr, $xhi:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label)
                    .y_desc(panel.y_label)
                    .label_style(("sans-serif", LABEL_FONT))
                    .draw()
                    .map_err(|e| err(&e))?;
                for b in &panel.bands {
                    let (a, z) = (b.x0.max($xlo), b.x1.min($xhi));
                    if !(a.is_finite() && z.is_finite()) || a >= z {
                        continue;
                    }
                    let fill = b.color.mix(b.opacity).filled();
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(a, y0), (z, y1)], fill)))
                        .map_err(|e| err(&e))?;
                }
                for s in &panel.series {
                    let pts = s
                        .points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite());
                    chart
                        .draw_series(LineSeries::new(pts, s.color.stroke_width(2)))
                        .map_err(|e| err(&e))?;
                }
                for m in &panel.markers {
                    if !(m.x.is_finite() && m.x >= $xlo && m.x <= $xhi) {
                        continue;
                    }
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(m.x, y0), (m.x, y1)],
                            6,
                            4,
                            m.color.stroke_width(2),
                        ))
                        .map_err(|e| err(&e))?;
                }
                plot_top = chart.plotting_area().get_pixel_range().1.start;
            }};
        }
        if panel.log_x {
            let x0 = x0.max(1e-12);
            body!(
                builder
                    .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(|e| err(&e))?,
                x0,
                x1
            );
        } else {
            body!(
                builder
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(|e| err(&e))?,
                x0,
                x1
            );
        }
        draw_legend(&legend_area, panel, plot_top)?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The legend in its own column right of the plotting area, top-aligned with it.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    plot_top_abs: i32,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let entries = legend_entries(panel);
    let (w, h) = area.dim_in_pixel();
    let top = (plot_top_abs - area.get_base_pixel().1).max(0) + 4;
    let rows = ((h as i32 - top - 8) / LEGEND_ROW).max(1) as usize;
    let text_w = (w as i32 - LEGEND_SAMPLE - 3 * LEGEND_GAP).max(20) as u32;
    let font = ("sans-serif", LABEL_FONT).into_font().color(&BLACK);
    let shown = if entries.len() > rows {
        rows - 1
    } else {
        entries.len()
    };
    let x = LEGEND_GAP;
    for (i, (label, sample)) in entries.iter().take(shown).enumerate() {
        let y = top + i as i32 * LEGEND_ROW;
        let mid = y + LEGEND_ROW / 2 - 2;
        match sample {
            Sample::Line(c) => area
                .draw(&PathElement::new(
                    [(x, mid), (x + LEGEND_SAMPLE, mid)],
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?,
            Sample::Dashed(c) => {
                for k in 0..3 {
                    let a = x + k * 10;
                    area.draw(&PathElement::new(
                        [(a, mid), (a + 6, mid)],
                        c.stroke_width(2),
                    ))
                    .map_err(|e| err(&e))?;
                }
            }
            Sample::Swatch(c, o) => area
                .draw(&Rectangle::new(
                    [(x, mid - 6), (x + LEGEND_SAMPLE, mid + 6)],
                    c.mix(*o).filled(),
                ))
                .map_err(|e| err(&e))?,
        }
        area.draw(&Text::new(
            fit(label, text_w),
            (x + LEGEND_SAMPLE + LEGEND_GAP, y + 2),
            font.clone(),
        ))
        .map_err(|e| err(&e))?;
    }
    if shown < entries.len() {
        let y = top + shown as i32 * LEGEND_ROW;
        area.draw(&Text::new(
            format!("+{} more", entries.len() - shown),
            (x + LEGEND_SAMPLE + LEGEND_GAP, y + 2),
            font.clone(),
        ))
        .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// The SVG text of panels stacked vertically, each `width` (plus the legend column) x
/// `height_per_panel` px.
pub fn svg(panels: &[Panel], width: u32, height_per_panel: u32) -> Result<String, String> {
    register_font();
    let legend = legend_width(panels);
    let height = height_per_panel * panels.len().max(1) as u32;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width + legend, height)).into_drawing_area();
        render(&root, panels, width)?;
    }
    Ok(text)
}

/// Draws panels stacked vertically into one PNG of (`width` + the legend column) x
/// `height_per_panel * n` pixels, and the same figure as SVG beside it (`path` with the
/// extension `svg`). Returns both paths and the SVG text.
pub fn draw(
    path: &Path,
    panels: &[Panel],
    width: u32,
    height_per_panel: u32,
) -> Result<Figure, SimError> {
    register_font();
    let svg_path = path.with_extension("svg");
    let err = |p: &Path, message: String| SimError::Plot {
        path: p.to_path_buf(),
        message,
    };
    let legend = legend_width(panels);
    let height = height_per_panel * panels.len().max(1) as u32;
    // Drawn into memory and written by us, so that a write error reads as the OS says it.
    let (w, h) = (width + legend, height);
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        render(&root, panels, width).map_err(|m| err(path, m))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&pixels, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| err(path, e.to_string()))?;
    crate::atomic::write(path, png)?;
    let text = svg(panels, width, height_per_panel).map_err(|m| err(&svg_path, m))?;
    crate::atomic::write(&svg_path, &text)?;
    Ok(Figure {
        png: path.to_path_buf(),
        svg_path,
        svg: text,
        title: panels
            .first()
            .map_or(String::new(), |p| p.title.to_string()),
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
                color: family(0),
            }],
            markers: vec![Marker {
                label: "m",
                x: 0.97,
                color: Quantity::ContinuousMargin.color(),
            }],
            bands: vec![],
        };
        let ((x0, x1), (y0, y1)) = bounds(&panel);
        for v in [x0, x1, y0, y1] {
            assert!(v.is_finite() && v.abs() < 10.0, "{x0} {x1} {y0} {y1}");
        }
        assert!(x0 < x1 && y0 < y1);
    }
}

#[cfg(test)]
mod figure_tests {
    use super::*;

    fn panel<'a>(labels: &'a [String]) -> Panel<'a> {
        Panel {
            title: "a panel",
            x_label: "t [s]",
            y_label: "angle [deg]",
            log_x: false,
            series: vec![Series {
                label: &labels[0],
                points: (0..50)
                    .map(|i| (i as f64 * 0.1, (i as f64 * 0.3).sin()))
                    .collect(),
                color: Quantity::Response.color(),
            }],
            markers: vec![Marker {
                label: &labels[1],
                x: 2.5,
                color: Quantity::ContinuousMargin.color(),
            }],
            bands: vec![
                Band {
                    label: &labels[2],
                    x0: 3.0,
                    x1: 3.5,
                    color: Quantity::Unstable.color(),
                    opacity: 0.15,
                },
                Band {
                    label: &labels[2],
                    x0: 4.0,
                    x1: 4.5,
                    color: Quantity::Unstable.color(),
                    opacity: 0.15,
                },
            ],
        }
    }

    /// x of the `<text>` element holding `label` in an SVG from plotters.
    fn text_x(svg: &str, label: &str) -> Option<f64> {
        let end = svg.find(&format!(">\n{label}\n</text>"))?;
        let start = svg[..end].rfind("<text")?;
        let tag = &svg[start..end];
        let x = tag.split("x=\"").nth(1)?.split('"').next()?;
        x.parse().ok()
    }

    #[test]
    fn legend_entries_sit_right_of_the_plotting_area_once_each() {
        let labels = [
            "head pan".to_string(),
            "margin 2.5 s".into(),
            "unstable".into(),
        ];
        let width = 600;
        let text = svg(&[panel(&labels)], width, 300).unwrap();
        assert!(text.starts_with("<svg"), "{}", &text[..40]);
        for l in &labels {
            let x = text_x(&text, l).unwrap_or_else(|| panic!("{l} not in the SVG"));
            assert!(
                x >= width as f64,
                "legend entry {l} at x = {x}, inside the chart"
            );
            assert_eq!(text.matches(&format!(">\n{l}\n</text>")).count(), 1, "{l}");
        }
        // the shading is drawn (two bands), filled with the unstable colour
        let fill = "fill=\"#E63C3C\"";
        assert!(text.matches(fill).count() >= 3, "bands and their swatch");
    }

    #[test]
    fn draw_writes_the_png_and_the_same_figure_as_svg() {
        let dir = std::env::temp_dir().join(format!("avsim-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let labels = ["a".to_string(), "b".into(), "c".into()];
        let fig = draw(&dir.join("f.png"), &[panel(&labels)], 500, 250).unwrap();
        assert_eq!(fig.svg_path, dir.join("f.svg"));
        assert_eq!(std::fs::read_to_string(&fig.svg_path).unwrap(), fig.svg);
        let png = std::fs::read(&fig.png).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // a second draw gives the same bytes: figures are deterministic
        let again = svg(&[panel(&labels)], 500, 250).unwrap();
        assert_eq!(again, fig.svg);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn quantities_have_distinct_colours_and_families_avoid_the_markers() {
        for (i, a) in Quantity::ALL.iter().enumerate() {
            for b in &Quantity::ALL[i + 1..] {
                assert_ne!(a.color(), b.color(), "{a:?} and {b:?} share a colour");
            }
        }
        // parameter families share plots with the limits, latencies and shading
        for q in [
            Quantity::ContinuousMargin,
            Quantity::SampledMargin,
            Quantity::SimulatedBoundary,
            Quantity::LatencyP50,
            Quantity::LatencyP99,
            Quantity::Unstable,
            Quantity::Mean,
        ] {
            assert!(!FAMILY.contains(&q.color()), "{q:?} is a family colour");
        }
    }

    #[test]
    fn key_labels_carry_the_unit_of_the_suffix() {
        assert_eq!(key_axis_label("latency.tau_s"), "latency.tau_s [s]");
        assert_eq!(key_axis_label("axes.pan.kc"), "axes.pan.kc [1]");
        assert_eq!(key_axis_label("object.radius_m"), "object.radius_m [m]");
        assert_eq!(key_axis_label("camera.fps_hz"), "camera.fps_hz [Hz]");
        assert_eq!(
            key_axis_label("axes.pan.rate_deg_s"),
            "axes.pan.rate_deg_s [deg/s]"
        );
    }
}
