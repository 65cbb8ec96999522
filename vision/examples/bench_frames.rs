//! Writes the 640x480 stereo frames that both benchmarks read (the Rust criterion bench
//! `vision/benches/pipeline.rs` and `bench/opencv_chain.py`), so both time identical pixels.
//!
//! ```text
//! cargo run --release -p vision --example bench_frames -- bench/frames
//! ```
//!
//! Eight frames of a shaded red ball (radius 28 px, disparity 18 px) moving 3 px per frame
//! across a textured background with sensor noise: `frame_KK_left.png`, `frame_KK_right.png`.

use vision::synth::SynthScene;

/// Number of frames written.
pub const FRAMES: usize = 8;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "bench/frames".into());
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: cannot create {dir}: {e}");
        std::process::exit(1);
    }
    for k in 0..FRAMES {
        let mut scene = SynthScene::ball(
            640,
            480,
            [300.0 + 3.0 * k as f64, 220.0 + k as f64],
            28.0,
            18.0,
        );
        scene.seed = k as u64;
        let f = scene.frame();
        for (eye, img) in [("left", &f.left), ("right", &f.right)] {
            let path = format!("{dir}/frame_{k:02}_{eye}.png");
            if let Err(e) = img.save(&path) {
                eprintln!("error: cannot write {path}: {e}");
                std::process::exit(1);
            }
        }
    }
    println!("wrote {FRAMES} stereo frames to {dir}");
}
