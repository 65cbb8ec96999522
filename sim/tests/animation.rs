//! `animation.gif`: the overlays are where the pipeline and the renderer say they should be.
//! A shipped rendered scenario runs (shortened, fixed latency) with the animation and an
//! observer that notes, for every shown frame, the pipeline state (ROI windows, selected blob
//! and its match, the measured position) and the renderer's truth; the GIF is decoded with
//! the `gif` crate (composited like a viewer does) and the overlay colours are checked at
//! those places. The ideal camera's synthetic view gets the same check against the analytic
//! projection.

use sim::animation::{colour, rgb, Animation, Layout};
use sim::engine::{FrameRecord, Loop, Observer};
use sim::scenario::{Override, Scenario};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::{Path, PathBuf};
use vision::camera::Eye;
use vision::mask::Rect;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn load(path: &str, sets: &[&str]) -> Scenario {
    let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::load(&repo(path), &overrides).unwrap()
}

/// What one shown frame should show.
#[derive(Debug, Clone)]
struct Expected {
    record: FrameRecord,
    windows: [Rect; 2],
    target: Option<Rect>,
    right_blob: Option<Rect>,
    measured: Option<(nalgebra::Point2<f64>, Option<nalgebra::Point2<f64>>)>,
    truth: [Option<nalgebra::Point2<f64>>; 2],
}

struct Notes {
    every: u64,
    shown: Vec<Expected>,
}

impl Observer for Notes {
    fn frame(&mut self, r: &FrameRecord, source: &dyn MeasurementSource) -> Result<(), SimError> {
        if !r.frame.is_multiple_of(self.every) {
            return Ok(());
        }
        let mut e = Expected {
            record: r.clone(),
            windows: [Rect::default(); 2],
            target: None,
            right_blob: None,
            measured: None,
            truth: [None; 2],
        };
        if let Some(v) = source.last_view() {
            let s = v.pipeline.state();
            e.windows = [s.left.window, s.right.window];
            e.target = s.target.map(|b| b.bbox);
            e.right_blob = s.stereo.map(|m| m.right_blob.bbox);
            e.measured = s.measurement.map(|m| (m.left_px, m.right_px));
            if let Some(t) = v.truth {
                e.truth = [
                    t.left.centroid_px.or(t.left.centre_px),
                    t.right.centroid_px.or(t.right.centre_px),
                ];
            }
        }
        self.shown.push(e);
        Ok(())
    }
}

/// Every frame of a GIF composited onto the previous ones (disposal "keep", as written), RGB.
fn decode(bytes: &[u8]) -> (u32, u32, Vec<Vec<[u8; 3]>>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(bytes).unwrap();
    let (w, h) = (u32::from(d.width()), u32::from(d.height()));
    let mut canvas = vec![[0u8; 3]; (w * h) as usize];
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(f.dispose, gif::DisposalMethod::Keep);
        for y in 0..u32::from(f.height) {
            for x in 0..u32::from(f.width) {
                let i = ((y * u32::from(f.width) + x) * 4) as usize;
                let px = &f.buffer[i..i + 4];
                if px[3] != 0 {
                    let (cx, cy) = (x + u32::from(f.left), y + u32::from(f.top));
                    canvas[(cy * w + cx) as usize] = [px[0], px[1], px[2]];
                }
            }
        }
        frames.push(canvas.clone());
    }
    (w, h, frames)
}

struct Frame<'a> {
    w: u32,
    px: &'a [[u8; 3]],
}

impl Frame<'_> {
    fn at(&self, (x, y): (i64, i64)) -> [u8; 3] {
        self.px[(y as u32 * self.w + x as u32) as usize]
    }

    /// Fraction of the points that have colour `c`.
    fn share(&self, points: &[(i64, i64)], c: u8) -> f64 {
        let want = rgb(c);
        let n = points.iter().filter(|&&p| self.at(p) == want).count();
        n as f64 / points.len().max(1) as f64
    }
}

/// Outline pixels of a camera-pixel rectangle in the animation (as the animation maps it:
/// first and last covered animation pixel).
fn outline(l: &Layout, eye: Eye, r: &Rect) -> Vec<(i64, i64)> {
    let s = l.scale();
    let (x0, y0) = l.to_frame(eye, &nalgebra::Point2::new(f64::from(r.x), f64::from(r.y)));
    let back = 0.5 / s.max(1.0);
    let (x1, y1) = l.to_frame(
        eye,
        &nalgebra::Point2::new(
            f64::from(r.x + r.width) - back,
            f64::from(r.y + r.height) - back,
        ),
    );
    let mut p = Vec::new();
    for x in x0..=x1 {
        p.push((x, y0));
        p.push((x, y1));
    }
    for y in y0..=y1 {
        p.push((x0, y));
        p.push((x1, y));
    }
    p
}

/// The crosshair's arms around the principal point.
fn crosshair(l: &Layout, eye: Eye, cx: f64, cy: f64) -> Vec<(i64, i64)> {
    let (x, y) = l.to_frame(eye, &nalgebra::Point2::new(cx, cy));
    (2..=6)
        .flat_map(|d| [(x + d, y), (x - d, y), (x, y + d), (x, y - d)])
        .collect()
}

/// Points of the truth ring (radius 4 animation pixels, axis-aligned extremes).
fn ring(l: &Layout, eye: Eye, p: &nalgebra::Point2<f64>) -> Vec<(i64, i64)> {
    let (x, y) = l.to_frame(eye, p);
    vec![(x + 4, y), (x - 4, y), (x, y + 4), (x, y - 4)]
}

fn border(l: &Layout, eye: Eye) -> Vec<(i64, i64)> {
    let (ox, oy) = l.eye_origin(eye);
    let (ox, oy) = (i64::from(ox), i64::from(oy));
    let (w, h) = (i64::from(l.eye_width), i64::from(l.eye_height));
    let mut p = Vec::new();
    for x in (ox..ox + w).step_by(7) {
        p.push((x, oy));
        p.push((x, oy + h - 1));
    }
    for y in (oy..oy + h).step_by(5) {
        p.push((ox, y));
        p.push((ox + w - 1, y));
    }
    p
}

fn run(sc: &Scenario, every: u64) -> (Vec<u8>, Layout, Vec<Expected>) {
    let anim = Animation::new(Vec::new(), Path::new("mem.gif"), sc).unwrap();
    let layout = *anim.layout();
    let notes = Notes {
        every,
        shown: Vec::new(),
    };
    let lp = Loop::with_observer(sc.clone(), sim::make_source(sc).unwrap(), (anim, notes));
    let (_, (anim, notes)) = lp.unwrap().run().unwrap();
    (anim.finish().unwrap(), layout, notes.shown)
}

#[test]
fn rendered_overlays_sit_on_the_pipeline_state_and_the_truth() {
    let sc = load(
        "scenarios/rendered_track.toml",
        &[
            "duration_s=1.2",
            "latency.kind=fixed",
            "latency.tau_s=0.06",
            "log.animation_every_n_frames=1",
        ],
    );
    let (bytes, l, shown) = run(&sc, 1);
    let (w, h, frames) = decode(&bytes);
    assert_eq!((w, h), (l.width, l.height));
    assert_eq!(
        frames.len(),
        shown.len(),
        "one animation frame per camera frame"
    );
    assert_eq!(frames.len(), 31);
    let k = sc.camera.rig.intrinsics;
    let (mut rois, mut dropped, mut targets) = (0, 0, 0);
    for (i, (px, e)) in frames.iter().zip(&shown).enumerate() {
        let f = Frame { w, px };
        for eye in [Eye::Left, Eye::Right] {
            // Drawn under the boxes, the ring and the X (the target is near the centre).
            let arms = crosshair(&l, eye, k.cx, k.cy);
            let on_top = [
                colour::CANDIDATE,
                colour::ROI,
                colour::TARGET,
                colour::TRUTH,
            ];
            assert!(
                arms.iter().all(|&p| f.at(p) == rgb(colour::CROSSHAIR)
                    || on_top.iter().any(|&c| f.at(p) == rgb(c))),
                "frame {i}: crosshair"
            );
            let share = f.share(&arms, colour::CROSSHAIR);
            assert!(share >= 0.5, "frame {i}: crosshair {share}");
        }
        // The text bar has text.
        let bar: Vec<_> = (0..i64::from(w))
            .flat_map(|x| (0..i64::from(l.bar_height)).map(move |y| (x, y)))
            .collect();
        assert!(f.share(&bar, colour::TEXT) > 0.02, "frame {i}: text");
        if e.record.dropped {
            dropped += 1;
            for eye in [Eye::Left, Eye::Right] {
                assert!(
                    f.share(&border(&l, eye), colour::DROPPED) > 0.99,
                    "frame {i}"
                );
            }
            continue;
        }
        for eye in [Eye::Left, Eye::Right] {
            assert!(
                f.share(&border(&l, eye), colour::DROPPED) < 0.2,
                "frame {i}"
            );
        }
        for (eye, win) in [(Eye::Left, e.windows[0]), (Eye::Right, e.windows[1])] {
            if (win.width, win.height) != (k.width, k.height) {
                rois += 1;
                let share = f.share(&outline(&l, eye, &win), colour::ROI);
                assert!(share > 0.8, "frame {i} {eye:?}: ROI outline {share}");
            }
        }
        if let Some(t) = &e.target {
            targets += 1;
            // The cyan box may be crossed by the crosshair, the ring and the X.
            let share = f.share(&outline(&l, Eye::Left, t), colour::TARGET);
            assert!(share > 0.5, "frame {i}: selected blob box {share}");
        }
        if let Some(r) = &e.right_blob {
            let share = f.share(&outline(&l, Eye::Right, r), colour::TARGET);
            assert!(share > 0.5, "frame {i}: matched blob box {share}");
        }
        if let Some((lp, rp)) = e.measured {
            assert_eq!(
                f.at(l.to_frame(Eye::Left, &lp)),
                rgb(colour::MEASURED),
                "frame {i}"
            );
            if let Some(rp) = rp {
                let at = l.to_frame(Eye::Right, &rp);
                assert_eq!(f.at(at), rgb(colour::MEASURED), "frame {i}");
            }
        }
        for (eye, t) in [(Eye::Left, e.truth[0]), (Eye::Right, e.truth[1])] {
            let t = t.expect("the target is in view in this scenario");
            let share = f.share(&ring(&l, eye, &t), colour::TRUTH);
            assert!(share >= 0.5, "frame {i} {eye:?}: truth ring {share}");
        }
        if !e.record.found {
            assert!(f.share(&border(&l, Eye::Left), colour::LOST) > 0.99);
        }
    }
    assert!(dropped > 0, "a 60 ms latency drops frames at 25 fps");
    assert!(
        rois > 0,
        "the roi stage narrows the window once it has a prediction"
    );
    assert!(targets > 10, "{targets} frames with a selected blob");
}

#[test]
fn every_kth_frame_is_shown_and_the_ideal_camera_draws_the_projected_target() {
    let sc = load(
        "scenarios/evi_d70_circle.toml",
        &["duration_s=1.0", "log.animation_every_n_frames=3"],
    );
    let (bytes, l, shown) = run(&sc, 3);
    let (w, _, frames) = decode(&bytes);
    assert_eq!(frames.len(), shown.len());
    assert_eq!(frames.len(), 9, "frames 0, 3, ..., 24 of 26");
    let mut rig = sc.camera.rig;
    rig.head_position = sc.head_position_m;
    let target = rgb(sim::animation::palette::index(sc.scene.target.colour));
    let mut seen = 0;
    for (i, (px, e)) in frames.iter().zip(&shown).enumerate() {
        assert_eq!(e.record.frame % 3, 0);
        let f = Frame { w, px };
        let object = sc.object.trajectory.position(e.record.t_capture_s);
        for eye in [Eye::Left, Eye::Right] {
            let Some(c) = rig.project(&e.record.pose, eye, &object) else {
                continue;
            };
            if !rig.intrinsics.in_image(&c) {
                continue;
            }
            seen += 1;
            let (x, y) = l.to_frame(eye, &c);
            assert_eq!(f.at((x, y)), rgb(colour::TRUTH), "frame {i}: ring centre");
            assert!(f.share(&ring(&l, eye, &c), colour::TRUTH) >= 0.5);
            // Inside the ring, off the crosshair's arms: the target's disk (its radius is
            // more than 2 animation pixels here).
            assert_eq!(f.at((x + 1, y + 1)), target, "frame {i}: disk");
            // Far from it: the synthetic background.
            let far = if x - l.eye_origin(eye).0 as i64 > i64::from(l.eye_width) / 2 {
                x - 60
            } else {
                x + 60
            };
            assert_eq!(
                f.at((far, y)),
                rgb(colour::SYNTHETIC_BACKGROUND),
                "frame {i}"
            );
        }
    }
    assert!(seen >= 10, "target in view in {seen} eye images");
}

#[test]
fn the_bytes_do_not_depend_on_the_thread_count() {
    // Rendering is parallel over rows; the animation must not see it.
    let sc = load(
        "scenarios/rendered_decoy.toml",
        &["duration_s=0.3", "latency.kind=fixed", "latency.tau_s=0.02"],
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&sc, 1).0);
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| run(&sc, 1).0);
    assert!(one.len() > 1000);
    assert!(one == two, "animation bytes differ between 1 and 2 threads");
}
