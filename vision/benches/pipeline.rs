//! Vision pipeline benchmark on the frames of the `bench_frames` example (the same PNG files
//! `bench/opencv_chain.py` times), with the OpenCV numbers and the ratios in one table.
//!
//! ```text
//! cargo run --release -p vision --example bench_frames -- bench/frames
//! python3 bench/opencv_chain.py bench/frames > bench/out/opencv.json
//! OPENCV_JSON=bench/out/opencv.json cargo bench -p vision --bench pipeline
//! ```
//!
//! Criterion times each step; then a second pass takes the median per call over all frames
//! (the statistic the Python script reports) and prints the comparison. `BENCH_FRAMES` picks
//! another folder; `BENCH_QUICK=1` skips criterion and prints only the table.

use criterion::Criterion;
use image::RgbImage;
use std::hint::black_box;
use std::time::Instant;
use vision::camera::Intrinsics;
use vision::colour::{HsvRange, Segmenter};
use vision::frame::StereoFrame;
use vision::label::{Connectivity, Labeller};
use vision::mask::{BitMask, Rect};
use vision::morph::{self, MorphScratch, Shape};
use vision::pipeline::{default_specs, Pipeline};
use vision::registry::Registry;
use vision::stage::CameraModel;

const HSV: HsvRange = HsvRange {
    h_min_deg: 340.0,
    h_max_deg: 20.0,
    s_min: 0.45,
    s_max: 1.0,
    v_min: 0.12,
    v_max: 1.0,
};

fn load(dir: &str) -> Vec<StereoFrame> {
    let mut frames = Vec::new();
    for k in 0.. {
        let read = |eye: &str| -> Option<RgbImage> {
            image::open(format!("{dir}/frame_{k:02}_{eye}.png"))
                .ok()
                .map(|i| i.to_rgb8())
        };
        let (Some(left), Some(right)) = (read("left"), read("right")) else {
            break;
        };
        frames.push(StereoFrame {
            left,
            right,
            t_capture_s: k as f64 * 0.04,
            pose: vision::camera::HeadPose {
                pan: 0.0,
                tilt: 0.0,
                zoom: 1.0,
            },
            eyes: None,
        });
    }
    frames
}

fn camera(w: u32, h: u32) -> CameraModel {
    CameraModel {
        intrinsics: Intrinsics::from_hfov(w, h, 48f64.to_radians()),
        baseline_m: 0.12,
    }
}

/// Median seconds per call of `f` over `reps` passes over `n` inputs.
fn median(reps: usize, n: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut t = Vec::with_capacity(reps * n);
    for _ in 0..reps {
        for i in 0..n {
            let s = Instant::now();
            f(i);
            t.push(s.elapsed().as_secs_f64());
        }
    }
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

struct Steps {
    seg: Segmenter,
    masks: Vec<BitMask>,
    opened: Vec<BitMask>,
    closed: Vec<BitMask>,
}

fn steps(frames: &[StereoFrame]) -> Steps {
    let seg = Segmenter::hsv(&HSV);
    let mut s = MorphScratch::default();
    let (w, h) = frames[0].left.dimensions();
    let masks: Vec<BitMask> = frames
        .iter()
        .map(|f| {
            let mut m = BitMask::new(0, 0);
            seg.segment(&f.left, Rect::full(w, h), &mut m);
            m
        })
        .collect();
    let opened: Vec<BitMask> = masks
        .iter()
        .map(|m| {
            let mut m = m.clone();
            morph::open(&mut m, Shape::Square, 1, &mut s);
            m
        })
        .collect();
    let closed = opened
        .iter()
        .map(|m| {
            let mut m = m.clone();
            morph::close(&mut m, Shape::Square, 1, &mut s);
            m
        })
        .collect();
    Steps {
        seg,
        masks,
        opened,
        closed,
    }
}

fn tracking_pipeline(frames: &[StereoFrame]) -> Pipeline {
    let (w, h) = frames[0].left.dimensions();
    let mut p = Pipeline::build(&default_specs(true), &Registry::builtin(), camera(w, h))
        .expect("default stages build");
    p.process(&frames[0], None).expect("acquires");
    p
}

fn criterion_benches(frames: &[StereoFrame], st: &Steps) {
    let mut c = Criterion::default().sample_size(30).configure_from_args();
    let (w, h) = frames[0].left.dimensions();
    let full = Rect::full(w, h);
    let mut m = BitMask::new(0, 0);
    let mut s = MorphScratch::default();
    let mut lab = Labeller::default();
    let mut blobs = Vec::new();
    c.bench_function("segment_hsv_lut", |b| {
        b.iter(|| st.seg.segment(black_box(&frames[1].left), full, &mut m))
    });
    c.bench_function("open_3x3", |b| {
        b.iter(|| {
            m.clone_from(&st.masks[1]);
            morph::open(&mut m, Shape::Square, 1, &mut s)
        })
    });
    c.bench_function("close_3x3", |b| {
        b.iter(|| {
            m.clone_from(&st.opened[1]);
            morph::close(&mut m, Shape::Square, 1, &mut s)
        })
    });
    c.bench_function("components_8", |b| {
        b.iter(|| {
            lab.label(
                black_box(&st.closed[1]),
                (0, 0),
                Connectivity::Eight,
                1,
                &mut blobs,
            )
        })
    });
    let mut full_p =
        Pipeline::build(&default_specs(false), &Registry::builtin(), camera(w, h)).unwrap();
    let mut i = 0;
    c.bench_function("pipeline_full_frame_stereo", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            full_p.process(&frames[i], None).unwrap()
        })
    });
    let mut roi_p = tracking_pipeline(frames);
    c.bench_function("pipeline_roi_stereo", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            roi_p.process(&frames[i], None).unwrap()
        })
    });
    c.final_summary();
}

fn opencv() -> Option<serde_json::Value> {
    let path = std::env::var("OPENCV_JSON").unwrap_or_else(|_| "bench/out/opencv.json".into());
    let text = std::fs::read_to_string(&path)
        .or_else(|_| std::fs::read_to_string(format!("../{path}")))
        .ok()?;
    serde_json::from_str(&text).ok()
}

fn table(frames: &[StereoFrame], st: &Steps) {
    let n = frames.len();
    let reps = 60;
    let (w, h) = frames[0].left.dimensions();
    let full = Rect::full(w, h);
    let mut m = BitMask::new(0, 0);
    let mut s = MorphScratch::default();
    let mut lab = Labeller::default();
    let mut blobs = Vec::new();
    let seg = median(reps, n, |i| st.seg.segment(&frames[i].left, full, &mut m));
    let open = median(reps, n, |i| {
        m.clone_from(&st.masks[i]);
        morph::open(&mut m, Shape::Square, 1, &mut s)
    });
    let close = median(reps, n, |i| {
        m.clone_from(&st.opened[i]);
        morph::close(&mut m, Shape::Square, 1, &mut s)
    });
    let comp = median(reps, n, |i| {
        lab.label(&st.closed[i], (0, 0), Connectivity::Eight, 1, &mut blobs)
    });
    let chain = median(reps, n, |i| {
        st.seg.segment(&frames[i].left, full, &mut m);
        morph::open(&mut m, Shape::Square, 1, &mut s);
        morph::close(&mut m, Shape::Square, 1, &mut s);
        lab.label(&m, (0, 0), Connectivity::Eight, 1, &mut blobs);
    });
    // imageproc, the reference implementation, for the same steps.
    let grey: Vec<_> = st.masks.iter().map(BitMask::to_gray).collect();
    let grey_closed: Vec<_> = st.closed.iter().map(BitMask::to_gray).collect();
    let ip_open = median(10, n, |i| {
        black_box(imageproc::morphology::open(
            &grey[i],
            imageproc::distance_transform::Norm::LInf,
            1,
        ));
    });
    let ip_comp = median(10, n, |i| {
        black_box(imageproc::region_labelling::connected_components(
            &grey_closed[i],
            imageproc::region_labelling::Connectivity::Eight,
            image::Luma([0u8]),
        ));
    });
    let mut full_p =
        Pipeline::build(&default_specs(false), &Registry::builtin(), camera(w, h)).unwrap();
    let full_stereo = median(reps, n, |i| {
        full_p.process(&frames[i], None).unwrap();
    });
    let mut roi_p = tracking_pipeline(frames);
    let mut found = 0;
    let mut per_stage: Vec<(String, Vec<f64>)> = Vec::new();
    let roi_stereo = median(reps, n, |i| {
        let rep = roi_p.process(&frames[i], None).unwrap();
        found += usize::from(rep.measurement.is_some());
        for (k, (name, t)) in rep.stage_times_s.into_iter().enumerate() {
            if per_stage.len() <= k {
                per_stage.push((name, Vec::new()));
            }
            per_stage[k].1.push(t);
        }
    });
    let window = roi_p.state().left.window;
    let right_window = roi_p.state().right.window;
    assert_eq!(
        found,
        reps * n,
        "the ROI pipeline kept the target in every frame"
    );

    let cv = opencv();
    let get = |k: &str| cv.as_ref().and_then(|v| v.get(k)).and_then(|v| v.as_f64());
    let us = |s: f64| format!("{:9.1}", s * 1e6);
    println!("\nvision pipeline, {w}x{h}, {n} frames, median per call (us), 1 thread");
    if let Some(v) = cv.as_ref().and_then(|v| v.get("opencv_version")) {
        println!("OpenCV {v}, cv2.setNumThreads(1)");
    } else {
        println!("(no OpenCV numbers: run bench/opencv_chain.py, set OPENCV_JSON)");
    }
    println!(
        "{:<44} {:>9} {:>9} {:>8}",
        "step (one image)", "avsim", "OpenCV", "ratio"
    );
    for (name, ours, key) in [
        (
            "segment (HSV LUT | cvtColor+2x inRange+or)",
            seg,
            "segment_s",
        ),
        ("open 3x3", open, "open_s"),
        ("close 3x3", close, "close_s"),
        ("components + stats (8-conn)", comp, "components_s"),
        ("chain: segment, open, close, components", chain, "chain_s"),
    ] {
        match get(key) {
            Some(cv) => println!("{name:<44} {} {} {:8.3}", us(ours), us(cv), ours / cv),
            None => println!("{name:<44} {} {:>9} {:>8}", us(ours), "-", "-"),
        }
    }
    println!(
        "{:<44} {} (avsim open {:.0}x faster)",
        "imageproc open 3x3 (reference)",
        us(ip_open),
        ip_open / open
    );
    println!(
        "{:<44} {} (avsim labelling {:.0}x faster)",
        "imageproc connected_components",
        us(ip_comp),
        ip_comp / comp
    );
    println!("\nwhole pipelines (both images, + select, stereo SAD match, triangulation):");
    let cv_chain = get("chain_s");
    println!(
        "{:<44} {}{}",
        "full frame",
        us(full_stereo),
        cv_chain
            .map(|c| format!(
                "   = {:.3}x of 2 OpenCV chains ({} us)",
                full_stereo / (2.0 * c),
                us(2.0 * c).trim()
            ))
            .unwrap_or_default()
    );
    println!(
        "{:<44} {}   = {:.3}x of the full-frame pipeline",
        "ROI tracking",
        us(roi_stereo),
        roi_stereo / full_stereo
    );
    println!(
        "  ROI windows: left {}x{}, right {}x{}; median per stage (us):",
        window.width, window.height, right_window.width, right_window.height
    );
    for (name, mut t) in per_stage {
        t.sort_by(f64::total_cmp);
        println!("    {name:<16} {}", us(t[t.len() / 2]));
    }
}

fn main() {
    let dir = std::env::var("BENCH_FRAMES").unwrap_or_else(|_| "bench/frames".into());
    let mut frames = load(&dir);
    if frames.is_empty() {
        frames = load(&format!("../{dir}"));
    }
    if frames.is_empty() {
        eprintln!(
            "no frames in {dir}: run `cargo run --release -p vision --example bench_frames -- bench/frames`"
        );
        std::process::exit(2);
    }
    let st = steps(&frames);
    if std::env::var_os("BENCH_QUICK").is_none() {
        criterion_benches(&frames, &st);
    }
    table(&frames, &st);
}
