//! `animation.gif`: what the head saw, both eyes side by side, one animation frame every
//! `log.animation_every_n_frames` camera frames (at most `log.animation_max_frames` of them:
//! a longer run is decimated evenly, see [`Settings`]), with overlays drawn by the project:
//!
//! | overlay | colour |
//! |---|---|
//! | image centre (principal point) crosshair | green |
//! | ROI window of each eye (when a `roi` stage narrowed it) | yellow |
//! | connected components (candidates) | blue box |
//! | the selected blob (left) and its stereo match (right) | cyan box |
//! | the measured target position (the pipeline's centroid) | cyan X |
//! | the true centroid of the target's disk (renderer's ground truth) | magenta ring and dot |
//! | a dropped frame (the worker was busy; the last image, dimmed) | red border |
//! | a lost frame (processed, no target found) | orange border |
//!
//! and a text bar with the frame's time, number, latency (the age of its measurement when the
//! outer loop receives it), its state, and the dropped and lost frames so far.
//!
//! An [`Animation`] is an [`Observer`]: it draws each shown frame from the source's
//! [`MeasurementSource::last_view`] (the rendered pair and the pipeline state after the frame)
//! and streams it to the GIF encoder, so memory is a few frame buffers whatever the run's
//! length. For the ideal camera (no images) it draws a synthetic view: the projected target
//! disk in both eyes on a plain background. The palette is fixed ([`palette`]) and the
//! encoder has no randomness, so a run whose frames are deterministic (every latency kind but
//! `measured`) gives the same bytes every time.
//!
//! Size: pixels unchanged since the previous animation frame are written transparent and
//! each frame is cropped to the changed rectangle (the GIF is then decoded by compositing
//! frames onto the previous ones, as every viewer does).

pub mod font;
pub mod palette;

use crate::engine::{FrameRecord, Observer};
use crate::scenario::Scenario;
use crate::source::{MeasurementSource, SourceView};
use crate::SimError;
use nalgebra::Point2;
use palette::cube;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use vision::camera::{Eye, StereoRig};

/// Name of the file in a run's output directory.
pub const FILE_NAME: &str = "animation.gif";
pub use crate::model::log::{
    MAX_ANIMATION_PIXELS, MAX_EYE_HEIGHT_PX, MAX_EYE_WIDTH_PX, MIN_EYE_WIDTH_PX,
};
/// Columns between the two eyes.
pub const GAP_PX: u32 = 4;

/// Palette indices of the overlays (exact colours in the decoded GIF: see [`rgb`]).
pub mod colour {
    use super::cube;
    pub const CROSSHAIR: u8 = cube(0, 5, 0);
    pub const ROI: u8 = cube(5, 5, 0);
    pub const CANDIDATE: u8 = cube(0, 2, 5);
    pub const TARGET: u8 = cube(0, 5, 5);
    pub const MEASURED: u8 = cube(0, 5, 5);
    pub const TRUTH: u8 = cube(5, 0, 5);
    pub const DROPPED: u8 = cube(5, 0, 0);
    pub const LOST: u8 = cube(5, 3, 0);
    pub const TEXT: u8 = cube(5, 5, 5);
    pub const BAR: u8 = cube(0, 0, 0);
    pub const GAP: u8 = cube(0, 0, 0);
    /// Background of the ideal camera's synthetic view.
    pub const SYNTHETIC_BACKGROUND: u8 = cube(1, 1, 1);
}

/// RGB of a palette index.
pub fn rgb(index: u8) -> [u8; 3] {
    let t = palette::rgb_table();
    let i = 3 * usize::from(index);
    [t[i], t[i + 1], t[i + 2]]
}

/// The animation's file name if one was written into `dir` (for a report to embed or link).
pub fn written_in(dir: &Path) -> Option<&'static str> {
    dir.join(FILE_NAME).is_file().then_some(FILE_NAME)
}

/// Where things are in an animation frame: a text bar on top, then left eye, gap, right eye.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Camera image size, pixels.
    pub camera_width: u32,
    pub camera_height: u32,
    /// Size of each eye in the animation, pixels.
    pub eye_width: u32,
    pub eye_height: u32,
    /// Height of the text bar, and the text's scale (font pixels per output pixel side).
    pub bar_height: u32,
    pub text_scale: u32,
    /// Whole frame.
    pub width: u32,
    pub height: u32,
}

impl Layout {
    /// Eyes `eye_width` pixels wide with the camera's aspect ratio, scaled down to be at most
    /// [`MAX_EYE_HEIGHT_PX`] tall (a tall or narrow camera); every side at least 1 pixel.
    pub fn new(camera_width: u32, camera_height: u32, eye_width: u32) -> Self {
        let (cw, ch) = (
            u64::from(camera_width.max(1)),
            u64::from(camera_height.max(1)),
        );
        let mut eye_width = eye_width.max(1);
        let mut eye_height = ((u64::from(eye_width) * ch + cw / 2) / cw).max(1);
        if eye_height > u64::from(MAX_EYE_HEIGHT_PX) {
            eye_height = u64::from(MAX_EYE_HEIGHT_PX);
            let fitted = (eye_height * cw + ch / 2) / ch;
            eye_width = fitted.clamp(1, u64::from(eye_width)) as u32;
        }
        let eye_height = eye_height as u32;
        let width = 2 * eye_width + GAP_PX;
        let text_scale = if width >= 900 { 2 } else { 1 };
        let bar_height = (font::HEIGHT + 4) * text_scale;
        Self {
            camera_width,
            camera_height,
            eye_width,
            eye_height,
            bar_height,
            text_scale,
            width,
            height: bar_height + eye_height,
        }
    }

    /// Top-left corner of an eye's image in the frame.
    pub fn eye_origin(&self, eye: Eye) -> (u32, u32) {
        match eye {
            Eye::Left => (0, self.bar_height),
            Eye::Right => (self.eye_width + GAP_PX, self.bar_height),
        }
    }

    /// Scale from camera pixels to animation pixels.
    pub fn scale(&self) -> f64 {
        f64::from(self.eye_width) / f64::from(self.camera_width)
    }

    /// Animation pixel (in the whole frame) of a camera image point of `eye` (pixel `(i, j)`
    /// covers `[i, i + 1) x [j, j + 1)` in both).
    pub fn to_frame(&self, eye: Eye, p: &Point2<f64>) -> (i64, i64) {
        let (ox, oy) = self.eye_origin(eye);
        let s = self.scale();
        let sy = f64::from(self.eye_height) / f64::from(self.camera_height);
        (
            i64::from(ox) + (p.x * s).floor() as i64,
            i64::from(oy) + (p.y * sy).floor() as i64,
        )
    }
}

/// What the animation writes, from `[log]`: one frame every `every_n_frames` camera
/// frames, `log.animation_every_n_frames` or, when that would give more than the budget, the
/// smallest multiple of it that keeps at most `max_frames` frames. The budget is
/// `log.animation_max_frames`, and fewer when the frames are large: at most
/// [`MAX_ANIMATION_PIXELS`] pixels in all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Settings {
    pub every_n_frames: u32,
    pub eye_width_px: u32,
    /// The frame budget.
    pub max_frames: u64,
    /// Camera frames the whole run captures.
    pub camera_frames: u64,
}

impl Settings {
    pub fn of(scenario: &Scenario) -> Self {
        let log = &scenario.log;
        let k = &scenario.camera.rig.intrinsics;
        let layout = Layout::new(k.width, k.height, log.animation_width_px);
        let frame_px = u64::from(layout.width) * u64::from(layout.height);
        let max_frames = u64::from(log.animation_max_frames.max(1))
            .min(MAX_ANIMATION_PIXELS / frame_px.max(1))
            .max(1);
        let camera_frames = crate::model::frames_captured(
            scenario.steps(),
            scenario.dt_s,
            scenario.camera.frame_period_s(),
        );
        let every = u64::from(log.animation_every_n_frames.max(1));
        let shown = camera_frames.div_ceil(every);
        let every_n_frames = every.saturating_mul(shown.div_ceil(max_frames).max(1));
        Self {
            every_n_frames: every_n_frames.min(u64::from(u32::MAX)) as u32,
            eye_width_px: log.animation_width_px,
            max_frames,
            camera_frames,
        }
    }

    /// Animation frames of a whole run: the camera frames `0, n, 2n, ...`.
    pub fn frames_kept(&self) -> u64 {
        self.camera_frames.div_ceil(u64::from(self.every_n_frames))
    }
}

/// Which frames an animation kept, for the run's summary (`animation` in `summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Notes {
    /// Animation frames written.
    pub frames_kept: u64,
    /// Camera frames of the run.
    pub frames_total: u64,
    /// One animation frame every this many camera frames (frames 0, n, 2n, ...).
    pub every_nth: u32,
    /// `log.animation_every_n_frames` as asked; `every_nth` is a multiple of it when the run
    /// was decimated to its frame budget.
    pub every_n_frames_asked: u32,
    /// The frame budget (`log.animation_max_frames`, or fewer for large frames).
    pub max_frames: u64,
    /// Size of each eye's image in the animation, pixels.
    pub eye_width_px: u32,
    pub eye_height_px: u32,
}

/// Streams the animation of a run to a GIF (an [`Observer`]).
pub struct Animation<W: Write = BufWriter<File>> {
    encoder: Option<gif::Encoder<W>>,
    path: PathBuf,
    layout: Layout,
    settings: Settings,
    frame_period_s: f64,
    rig: StereoRig,
    object: crate::scenario::Object,
    target_colour: u8,
    /// The frame being drawn, its predecessor as written, and the frame as encoded.
    canvas: Vec<u8>,
    previous: Vec<u8>,
    encoded: Vec<u8>,
    box_x: Vec<(u32, u32)>,
    box_y: Vec<(u32, u32)>,
    shown: u64,
    camera_frames: u64,
    every_n_asked: u32,
    dropped: u64,
    lost: u64,
}

impl Animation<BufWriter<File>> {
    /// An animation written to `path` (usually [`FILE_NAME`] in the run's staging directory).
    pub fn create(path: &Path, scenario: &Scenario) -> Result<Self, SimError> {
        let file = File::create(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::with_capacity(1 << 16, file), path, scenario)
    }
}

impl<W: Write> Animation<W> {
    /// An animation written to `out`; `path` names it in errors.
    pub fn new(out: W, path: &Path, scenario: &Scenario) -> Result<Self, SimError> {
        let settings = Settings::of(scenario);
        let k = &scenario.camera.rig.intrinsics;
        let layout = Layout::new(k.width, k.height, settings.eye_width_px);
        let every_n_asked = scenario.log.animation_every_n_frames.max(1);
        let mut rig = scenario.camera.rig;
        rig.head_position = scenario.head_position_m;
        let mut encoder = gif::Encoder::new(
            out,
            layout.width as u16,
            layout.height as u16,
            &palette::rgb_table(),
        )
        .map_err(gif_error(path))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error(path))?;
        let n = layout.width as usize * layout.height as usize;
        let ranges = |src: u32, dst: u32| -> Vec<(u32, u32)> {
            (0..dst)
                .map(|i| {
                    let a = (u64::from(i) * u64::from(src) / u64::from(dst)) as u32;
                    let b = ((u64::from(i) + 1) * u64::from(src) / u64::from(dst)) as u32;
                    (a.min(src - 1), b.max(a + 1).min(src))
                })
                .collect()
        };
        Ok(Self {
            encoder: Some(encoder),
            path: path.to_path_buf(),
            box_x: ranges(k.width, layout.eye_width),
            box_y: ranges(k.height, layout.eye_height),
            layout,
            settings,
            frame_period_s: scenario.camera.frame_period_s(),
            rig,
            object: scenario.object.clone(),
            target_colour: palette::index(scenario.scene.target.colour),
            canvas: vec![colour::GAP; n],
            previous: vec![colour::GAP; n],
            encoded: Vec::with_capacity(n),
            shown: 0,
            camera_frames: 0,
            every_n_asked,
            dropped: 0,
            lost: 0,
        })
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Animation frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.shown
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Which frames were kept so far, of how many.
    pub fn notes(&self) -> Notes {
        Notes {
            frames_kept: self.shown,
            frames_total: self.camera_frames,
            every_nth: self.settings.every_n_frames,
            every_n_frames_asked: self.every_n_asked,
            max_frames: self.settings.max_frames,
            eye_width_px: self.layout.eye_width,
            eye_height_px: self.layout.eye_height,
        }
    }

    /// Ends the GIF and hands back the writer (flushed).
    pub fn finish(mut self) -> Result<W, SimError> {
        let encoder = self.encoder.take().expect("finished once");
        let mut out = encoder
            .into_inner()
            .map_err(|source| self.io_error(source))?;
        out.flush().map_err(|source| self.io_error(source))?;
        Ok(out)
    }

    fn io_error(&self, source: std::io::Error) -> SimError {
        SimError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Draws one camera frame into the canvas.
    fn draw(&mut self, record: &FrameRecord, view: Option<SourceView<'_>>) {
        let layout = self.layout;
        self.canvas.fill(colour::GAP);
        // Back to front: the images, the crosshair, the pipeline's boxes, the truth, the
        // measurement. A pair the pipeline rectified is shown as its stages saw it (the
        // rectified images, where its boxes are), with each camera's image centre and the truth
        // carried through the rectification.
        let warp = view.as_ref().and_then(|v| {
            let r = v.pipeline.state().rectification.as_ref()?;
            Some((v.pipeline.made_images()?, [r.h_left, r.h_right]))
        });
        let through = |eye: Eye, p: Point2<f64>| match &warp {
            Some((_, h)) => {
                let q = h[eye as usize] * p.to_homogeneous();
                Point2::new(q.x / q.z, q.y / q.z)
            }
            None => p,
        };
        match &view {
            Some(v) => {
                // A dropped frame was not rendered: the source still holds the last one.
                let frame = warp.as_ref().map_or(v.frame, |(made, _)| *made);
                for eye in [Eye::Left, Eye::Right] {
                    let img = match eye {
                        Eye::Left => &frame.left,
                        Eye::Right => &frame.right,
                    };
                    self.downscale(img, eye, record.dropped);
                }
            }
            None => self.synthetic(record),
        }
        let k = self.rig.intrinsics;
        let centre = Point2::new(k.cx, k.cy);
        for eye in [Eye::Left, Eye::Right] {
            let (x, y) = layout.to_frame(eye, &through(eye, centre));
            self.painter(eye).crosshair(x, y, 6, colour::CROSSHAIR);
        }
        let processed = view.as_ref().filter(|_| !record.dropped);
        if let Some(v) = processed {
            self.pipeline_overlays(v);
        }
        let truth = match &view {
            Some(v) => v.truth.filter(|_| !record.dropped).map(|t| {
                [
                    t.left.centroid_px.or(t.left.centre_px),
                    t.right.centroid_px.or(t.right.centre_px),
                ]
            }),
            None => {
                let object = self.object.trajectory.position(record.t_capture_s);
                Some(
                    [Eye::Left, Eye::Right].map(|eye| self.rig.project(&record.pose, eye, &object)),
                )
            }
        };
        for (eye, t) in [Eye::Left, Eye::Right]
            .into_iter()
            .zip(truth.unwrap_or_default())
        {
            if let Some(c) = t.filter(finite) {
                let (x, y) = layout.to_frame(eye, &through(eye, c));
                self.painter(eye).ring(x, y, 4, colour::TRUTH);
            }
        }
        if let Some(m) = processed.and_then(|v| v.pipeline.state().measurement) {
            let l = layout.to_frame(Eye::Left, &m.left_px);
            self.painter(Eye::Left)
                .x_cross(l.0, l.1, 3, colour::MEASURED);
            if let Some(r) = m.right_px {
                let r = layout.to_frame(Eye::Right, &r);
                self.painter(Eye::Right)
                    .x_cross(r.0, r.1, 3, colour::MEASURED);
            }
        }
        let border = if record.dropped {
            Some(colour::DROPPED)
        } else if !record.found {
            Some(colour::LOST)
        } else {
            None
        };
        if let Some(c) = border {
            for eye in [Eye::Left, Eye::Right] {
                self.painter(eye).border(2, c);
            }
        }
        self.text_bar(record, view.as_ref());
    }

    /// Area-averages a camera image into an eye of the canvas (halved brightness if `dim`).
    fn downscale(&mut self, img: &image::RgbImage, eye: Eye, dim: bool) {
        let (ox, oy) = self.layout.eye_origin(eye);
        let stride = self.layout.width as usize;
        let (w, raw) = (img.width() as usize, img.as_raw());
        for (j, &(y0, y1)) in self.box_y.iter().enumerate() {
            let row = (oy as usize + j) * stride + ox as usize;
            for (i, &(x0, x1)) in self.box_x.iter().enumerate() {
                let mut sum = [0u32; 3];
                for y in y0..y1 {
                    let line = &raw
                        [(y as usize * w + x0 as usize) * 3..(y as usize * w + x1 as usize) * 3];
                    for px in line.chunks_exact(3) {
                        sum[0] += u32::from(px[0]);
                        sum[1] += u32::from(px[1]);
                        sum[2] += u32::from(px[2]);
                    }
                }
                let n = (y1 - y0) * (x1 - x0) * if dim { 2 } else { 1 };
                let c = sum.map(|s| ((s + n / 2) / n) as u8);
                self.canvas[row + i] = palette::index(c);
            }
        }
    }

    /// ROI windows, candidate blobs, the selected blob and its match.
    fn pipeline_overlays(&mut self, v: &SourceView<'_>) {
        let state = v.pipeline.state();
        let (cw, ch) = (self.layout.camera_width, self.layout.camera_height);
        for (eye, side) in [(Eye::Left, &state.left), (Eye::Right, &state.right)] {
            for b in side.blobs.iter().take(MAX_BLOBS_DRAWN) {
                self.rect(eye, &b.bbox, colour::CANDIDATE);
            }
            let w = side.window;
            if (w.x, w.y, w.width, w.height) != (0, 0, cw, ch) && w.width > 0 && w.height > 0 {
                self.rect(eye, &w, colour::ROI);
            }
        }
        if let Some(t) = &state.target {
            self.rect(Eye::Left, &t.bbox, colour::TARGET);
        }
        if let Some(s) = &state.stereo {
            self.rect(Eye::Right, &s.right_blob.bbox, colour::TARGET);
        }
    }

    /// Outline of a camera-pixel rectangle.
    fn rect(&mut self, eye: Eye, r: &vision::mask::Rect, c: u8) {
        let l = self.layout;
        let (x0, y0) = l.to_frame(eye, &Point2::new(f64::from(r.x), f64::from(r.y)));
        // The last pixel inside: just short of the far edge.
        let far = Point2::new(
            f64::from(r.x + r.width) - 0.5 / l.scale().max(1.0),
            f64::from(r.y + r.height) - 0.5 / l.scale().max(1.0),
        );
        let (x1, y1) = l.to_frame(eye, &far);
        self.painter(eye)
            .rect_outline(x0, y0, x1.max(x0), y1.max(y0), c);
    }

    /// The ideal camera's view: the projected target disk on a plain background.
    fn synthetic(&mut self, record: &FrameRecord) {
        let object = self.object.trajectory.position(record.t_capture_s);
        let pose = record.pose;
        let l = self.layout;
        let s = l.scale();
        let r_m = self.object.radius_m;
        let f = self.rig.intrinsics.focal_px(pose.zoom);
        for eye in [Eye::Left, Eye::Right] {
            let target = self.target_colour;
            let projected = self.rig.project(&pose, eye, &object);
            let range = (object - self.rig.optical_centre(&pose, eye)).norm();
            let mut p = self.painter(eye);
            p.fill(colour::SYNTHETIC_BACKGROUND);
            if let Some(c) = projected.filter(finite) {
                let radius_px = f * r_m / (range * range - r_m * r_m).max(1e-12).sqrt();
                let centre = (
                    c.x * s,
                    c.y * f64::from(l.eye_height) / f64::from(l.camera_height),
                );
                p.disk(centre, radius_px * s, target);
            }
        }
    }

    fn text_bar(&mut self, record: &FrameRecord, view: Option<&SourceView<'_>>) {
        let l = self.layout;
        let latency = if record.latency_s.is_finite() {
            format!("{:.3} s", record.latency_s)
        } else {
            "-".into()
        };
        let left = format!(
            "t {:.3} s  frame {}  latency {latency}  ",
            record.t_capture_s, record.frame
        );
        let (state, state_colour) = if record.dropped {
            ("dropped".to_string(), colour::DROPPED)
        } else if !record.found {
            let why = view
                .and_then(|v| v.pipeline.state().lost)
                .map_or("not in view".into(), |r| r.describe());
            (format!("lost ({why})"), colour::LOST)
        } else {
            ("found".to_string(), colour::TEXT)
        };
        let mut right = format!("dropped {}  lost {}", self.dropped, self.lost);
        if view.is_none() {
            right = format!("synthetic  {right}");
        }
        let y = i64::from(2 * l.text_scale);
        let x = i64::from(2 * l.text_scale);
        let stride = l.width as usize;
        let (w, h) = (i64::from(l.width), i64::from(l.bar_height));
        let canvas = &mut self.canvas;
        let mut put = |px: i64, py: i64, c: u8| {
            if (0..w).contains(&px) && (0..h).contains(&py) {
                canvas[py as usize * stride + px as usize] = c;
            }
        };
        font::for_each_pixel(&left, x, y, l.text_scale, |px, py| {
            put(px, py, colour::TEXT)
        });
        let sx =
            x + i64::from(font::text_width(&left, l.text_scale) + font::ADVANCE * l.text_scale);
        font::for_each_pixel(&state, sx, y, l.text_scale, |px, py| {
            put(px, py, state_colour)
        });
        let rx = w - x - i64::from(font::text_width(&right, l.text_scale));
        font::for_each_pixel(&right, rx, y, l.text_scale, |px, py| {
            put(px, py, colour::TEXT)
        });
    }

    fn painter(&mut self, eye: Eye) -> Painter<'_> {
        let (x0, y0) = self.layout.eye_origin(eye);
        Painter {
            stride: self.layout.width as usize,
            canvas: &mut self.canvas,
            x0: i64::from(x0),
            y0: i64::from(y0),
            w: i64::from(self.layout.eye_width),
            h: i64::from(self.layout.eye_height),
        }
    }

    /// Writes the canvas as the next GIF frame: pixels unchanged since the previous frame
    /// transparent, cropped to the changed rectangle.
    fn emit(&mut self) -> Result<(), SimError> {
        let l = self.layout;
        let (w, h) = (l.width as usize, l.height as usize);
        let (mut x0, mut y0, mut x1, mut y1) = (0, 0, w, h);
        let first = self.shown == 0;
        if !first {
            (x0, y0, x1, y1) = (w, h, 0, 0);
            for y in 0..h {
                let row = y * w;
                let (a, b) = (&self.canvas[row..row + w], &self.previous[row..row + w]);
                if let Some(first) = a.iter().zip(b).position(|(p, q)| p != q) {
                    let last = w - a.iter().zip(b).rev().position(|(p, q)| p != q).unwrap_or(0);
                    x0 = x0.min(first);
                    x1 = x1.max(last);
                    y0 = y0.min(y);
                    y1 = y + 1;
                }
            }
            if x1 <= x0 {
                // Nothing changed: one transparent pixel keeps the timing.
                (x0, y0, x1, y1) = (0, 0, 1, 1);
            }
        }
        self.encoded.clear();
        for y in y0..y1 {
            let row = y * w;
            for x in x0..x1 {
                let c = self.canvas[row + x];
                self.encoded.push(if !first && c == self.previous[row + x] {
                    palette::TRANSPARENT
                } else {
                    c
                });
            }
        }
        let mut frame = gif::Frame::from_indexed_pixels(
            (x1 - x0) as u16,
            (y1 - y0) as u16,
            std::mem::take(&mut self.encoded),
            (!first).then_some(palette::TRANSPARENT),
        );
        frame.left = x0 as u16;
        frame.top = y0 as u16;
        frame.dispose = gif::DisposalMethod::Keep;
        frame.delay = self.delay_cs(self.shown);
        let written = self
            .encoder
            .as_mut()
            .expect("not finished")
            .write_frame(&frame)
            .map_err(gif_error(&self.path));
        self.encoded = frame.buffer.into_owned();
        written?;
        std::mem::swap(&mut self.canvas, &mut self.previous);
        self.shown += 1;
        Ok(())
    }

    /// Display time of animation frame `i`, 1/100 s: real time (rounded so that the sum
    /// stays on the run's clock), at least 2 (viewers slow shorter delays down).
    fn delay_cs(&self, i: u64) -> u16 {
        let step = self.frame_period_s * f64::from(self.settings.every_n_frames) * 100.0;
        let at = |i: u64| (i as f64 * step).round();
        (at(i + 1) - at(i)).clamp(2.0, f64::from(u16::MAX)) as u16
    }
}

/// Most connected components outlined per eye (a noisy mask can have hundreds).
pub const MAX_BLOBS_DRAWN: usize = 64;

impl<W: Write> Observer for Animation<W> {
    /// Only for the frames it keeps: the next frame is number `camera_frames` (the loop's
    /// frames count from 0 and every one is shown to the observer), so a decimated run's
    /// other frames stay drawn on demand.
    fn reads_frames(&self) -> bool {
        self.camera_frames
            .is_multiple_of(u64::from(self.settings.every_n_frames))
    }

    fn frame(
        &mut self,
        record: &FrameRecord,
        source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        self.camera_frames += 1;
        if record.dropped {
            self.dropped += 1;
        } else if !record.found {
            self.lost += 1;
        }
        if !record
            .frame
            .is_multiple_of(u64::from(self.settings.every_n_frames))
        {
            return Ok(());
        }
        self.draw(record, source.last_view());
        self.emit()
    }
}

fn finite(p: &Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

fn gif_error(path: &Path) -> impl Fn(gif::EncodingError) -> SimError + '_ {
    move |e| SimError::Io {
        path: path.to_path_buf(),
        source: match e {
            gif::EncodingError::Io(e) => e,
            other => std::io::Error::other(other.to_string()),
        },
    }
}

/// Draws into one eye's part of the canvas, clipped to it. Coordinates are frame pixels.
struct Painter<'a> {
    canvas: &'a mut [u8],
    stride: usize,
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
}

impl Painter<'_> {
    fn put(&mut self, x: i64, y: i64, c: u8) {
        if x >= self.x0 && y >= self.y0 && x < self.x0 + self.w && y < self.y0 + self.h {
            self.canvas[y as usize * self.stride + x as usize] = c;
        }
    }

    fn fill(&mut self, c: u8) {
        for y in self.y0..self.y0 + self.h {
            let row = y as usize * self.stride;
            self.canvas[row + self.x0 as usize..row + (self.x0 + self.w) as usize].fill(c);
        }
    }

    fn rect_outline(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: u8) {
        for x in x0..=x1 {
            self.put(x, y0, c);
            self.put(x, y1, c);
        }
        for y in y0..=y1 {
            self.put(x0, y, c);
            self.put(x1, y, c);
        }
    }

    fn border(&mut self, width: i64, c: u8) {
        for k in 0..width {
            let (x0, y0) = (self.x0 + k, self.y0 + k);
            let (x1, y1) = (self.x0 + self.w - 1 - k, self.y0 + self.h - 1 - k);
            self.rect_outline(x0, y0, x1, y1, c);
        }
    }

    /// A `+` with arms of `arm` pixels and the centre pixel and its neighbours left open.
    fn crosshair(&mut self, x: i64, y: i64, arm: i64, c: u8) {
        for d in 2..=arm {
            self.put(x + d, y, c);
            self.put(x - d, y, c);
            self.put(x, y + d, c);
            self.put(x, y - d, c);
        }
    }

    /// An `X` of half-size `r`, centre included.
    fn x_cross(&mut self, x: i64, y: i64, r: i64, c: u8) {
        for d in -r..=r {
            self.put(x + d, y + d, c);
            self.put(x + d, y - d, c);
        }
    }

    /// A ring of radius `r` pixels around `(x, y)` and a dot on it.
    fn ring(&mut self, x: i64, y: i64, r: i64, c: u8) {
        self.put(x, y, c);
        // Midpoint circle.
        let (mut dx, mut dy, mut err) = (r, 0i64, 1 - r);
        while dx >= dy {
            for (a, b) in [(dx, dy), (dy, dx), (-dy, dx), (-dx, dy)] {
                self.put(x + a, y + b, c);
                self.put(x - a, y - b, c);
            }
            dy += 1;
            if err < 0 {
                err += 2 * dy + 1;
            } else {
                dx -= 1;
                err += 2 * (dy - dx) + 1;
            }
        }
    }

    /// A filled disk, centre in eye pixels (continuous), radius in pixels: the pixels whose
    /// centres are inside (at least the pixel holding the centre).
    fn disk(&mut self, centre: (f64, f64), r: f64, c: u8) {
        let (cx, cy) = centre;
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
            return;
        }
        let r = r.min((self.w + self.h) as f64);
        let (xa, xb) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (ya, yb) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in ya.max(0)..yb.min(self.h) {
            for x in xa.max(0)..xb.min(self.w) {
                let (px, py) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if px * px + py * py <= r * r {
                    self.put(self.x0 + x, self.y0 + y, c);
                }
            }
        }
        self.put(self.x0 + cx.floor() as i64, self.y0 + cy.floor() as i64, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_places_the_eyes_after_the_bar_and_the_gap() {
        let l = Layout::new(640, 480, 320);
        assert_eq!((l.eye_width, l.eye_height), (320, 240));
        assert_eq!(l.width, 644);
        assert_eq!(l.height, l.bar_height + 240);
        assert_eq!(l.eye_origin(Eye::Right), (324, l.bar_height));
        assert_eq!(
            l.to_frame(Eye::Right, &Point2::new(639.9, 0.5)),
            (324 + 319, i64::from(l.bar_height))
        );
        assert_eq!(l.to_frame(Eye::Left, &Point2::new(320.0, 240.0)).0, 160);
    }

    #[test]
    fn painters_clip_to_their_eye() {
        let l = Layout::new(64, 48, 32);
        let mut canvas = vec![0u8; (l.width * l.height) as usize];
        let (x0, y0) = l.eye_origin(Eye::Right);
        let mut p = Painter {
            canvas: &mut canvas,
            stride: l.width as usize,
            x0: i64::from(x0),
            y0: i64::from(y0),
            w: i64::from(l.eye_width),
            h: i64::from(l.eye_height),
        };
        p.ring(i64::from(x0), i64::from(y0), 4, 7);
        p.rect_outline(-10, -10, 1000, 1000, 9);
        for y in 0..l.height as usize {
            for x in 0..l.width as usize {
                let v = canvas[y * l.width as usize + x];
                if v != 0 {
                    assert!(
                        x >= x0 as usize && y >= y0 as usize,
                        "({x}, {y}) outside the eye"
                    );
                }
            }
        }
        assert_eq!(canvas[y0 as usize * l.width as usize + x0 as usize], 7);
    }

    #[test]
    fn delays_keep_the_run_clock() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_step.toml");
        // (1 s: within the frame budget, every frame kept)
        let sets = [
            "camera.frame_rate_hz=30".parse().unwrap(),
            "duration_s=1".parse().unwrap(),
        ];
        let scenario = Scenario::load(&path, &sets).unwrap();
        let a = Animation::new(Vec::new(), Path::new("mem.gif"), &scenario).unwrap();
        let total: u32 = (0..30).map(|i| u32::from(a.delay_cs(i))).sum();
        assert_eq!(total, 100, "30 frames at 30 fps last one second");
        assert!((0..30).all(|i| (3..=4).contains(&a.delay_cs(i))));
    }

    #[test]
    fn a_run_past_the_budget_keeps_every_mth_frame_and_its_clock() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_step.toml");
        let sets = [
            "camera.frame_rate_hz=30".parse().unwrap(),
            "duration_s=10".parse().unwrap(),
            "log.animation_max_frames=100".parse().unwrap(),
        ];
        let scenario = Scenario::load(&path, &sets).unwrap();
        let a = Animation::new(Vec::new(), Path::new("mem.gif"), &scenario).unwrap();
        // 301 frames, at most 100: every 4th (76 frames), each shown for 4 frame periods.
        let s = a.settings();
        assert_eq!(
            (s.camera_frames, s.every_n_frames, s.frames_kept()),
            (301, 4, 76)
        );
        let total: u32 = (0..30).map(|i| u32::from(a.delay_cs(i))).sum();
        assert_eq!(
            total, 400,
            "30 frames of every 4th at 30 fps last four seconds"
        );
    }

    #[test]
    fn only_the_kept_frames_are_completed_for_it() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_step.toml");
        let sets = ["log.animation_every_n_frames=4".parse().unwrap()];
        let scenario = Scenario::load(&path, &sets).unwrap();
        let mut a = Animation::new(Vec::new(), Path::new("mem.gif"), &scenario).unwrap();
        let wants: Vec<bool> = (0..9)
            .map(|n| {
                a.camera_frames = n;
                a.reads_frames()
            })
            .collect();
        let kept = [true, false, false, false, true, false, false, false, true];
        assert_eq!(wants, kept);
    }

    #[test]
    fn large_frames_get_a_smaller_budget() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_step.toml");
        let sets = [
            "log.animation_width_px=2048".parse().unwrap(),
            "duration_s=60".parse().unwrap(),
        ];
        let scenario = Scenario::load(&path, &sets).unwrap();
        let s = Settings::of(&scenario);
        let l = Layout::new(640, 480, 2048);
        let px = u64::from(l.width) * u64::from(l.height);
        assert!(s.max_frames < 600 && s.max_frames == MAX_ANIMATION_PIXELS / px);
        assert!(s.frames_kept() * px <= MAX_ANIMATION_PIXELS);
    }

    #[test]
    fn layouts_fit_every_camera_the_schema_accepts() {
        for (w, h, eye) in [
            (2, 480, 320),
            (16, 16384, 2048),
            (1, 16384, 16),
            (16384, 1, 2048),
            (1, 1, 2048),
            (16384, 16384, 2048),
        ] {
            let l = Layout::new(w, h, eye);
            assert!(
                (1..=eye).contains(&l.eye_width) && (1..=MAX_EYE_HEIGHT_PX).contains(&l.eye_height),
                "{w} x {h} at {eye}: {l:?}"
            );
            assert!(l.width <= u32::from(u16::MAX) && l.height <= u32::from(u16::MAX));
        }
        assert_eq!(Layout::new(2, 480, 320).eye_width, 9);
    }
}
