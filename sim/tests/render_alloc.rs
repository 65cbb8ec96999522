//! Rendering into an existing frame must not allocate: a counting global allocator watches the
//! heap during renders after the first. (Own test binary: the allocator is process-wide.)

use nalgebra::Point3;
use sim::render::{ExposureSample, Renderer, SceneConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use vision::camera::{HeadPose, Intrinsics, StereoRig};
use vision::frame::StereoFrame;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(new_size, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn rendering_into_an_existing_frame_does_not_allocate() {
    let mut scene: SceneConfig = toml::from_str(include_str!(
        "../../assets/scenes/similar_colour_distractor.toml"
    ))
    .unwrap();
    scene.sensor.blur_samples = 4;
    let rig = StereoRig {
        intrinsics: Intrinsics::from_hfov(640, 480, 60f64.to_radians()),
        baseline_m: 0.12,
        head_position: Point3::origin(),
    };
    let mut r = Renderer::new(&scene, rig, 7).unwrap();
    let mut frame = StereoFrame::new(640, 480);
    let samples: Vec<ExposureSample> = (0..4)
        .map(|k| ExposureSample {
            object: Point3::new(0.1 * k as f64, 3.0, 0.0),
            pose: HeadPose {
                pan: 0.01 * k as f64,
                tilt: 0.0,
                zoom: 1.5,
            }
            .into(),
        })
        .collect();
    // Warm-up: the thread pool starts and keeps its own bookkeeping.
    r.render(&samples, 0, &mut frame);
    let (a0, b0) = (ALLOCS.load(Ordering::SeqCst), BYTES.load(Ordering::SeqCst));
    for k in 1..=20 {
        r.render(&samples, k, &mut frame);
    }
    let (allocs, bytes) = (
        ALLOCS.load(Ordering::SeqCst) - a0,
        BYTES.load(Ordering::SeqCst) - b0,
    );
    eprintln!("20 renders: {allocs} allocations, {bytes} bytes");
    // The thread pool may allocate a little for its job queues; frame-sized buffers never.
    assert!(
        bytes < 16 * 1024,
        "{allocs} allocations, {bytes} bytes in 20 renders"
    );
}
