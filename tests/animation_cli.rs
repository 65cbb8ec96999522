//! `avsim run --animate`: `animation.gif` of a shipped rendered scenario is byte-identical on
//! rerun (non-measured latency), decodes, has one frame per camera frame (or every k-th), the
//! overlays' colours, and stays within the size bound; bad animation keys are input errors.

mod common;
use common::*;

/// Frames, size and the first frame (RGB) of a GIF.
fn decode(bytes: &[u8]) -> (usize, (u32, u32), Vec<u8>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(bytes).expect("a GIF");
    let size = (u32::from(d.width()), u32::from(d.height()));
    let mut first = Vec::new();
    let mut n = 0;
    while let Some(f) = d.read_next_frame().expect("frames decode") {
        if n == 0 {
            assert_eq!(
                (u32::from(f.width), u32::from(f.height)),
                size,
                "first frame is whole"
            );
            first = f
                .buffer
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
        }
        n += 1;
    }
    (n, size, first)
}

fn run(scenario: &str, out: &std::path::Path, sets: &[&str]) -> String {
    let mut args = vec!["run", scenario, "--animate", "--out", out.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = avsim(&args);
    assert!(o.status.success(), "avsim {args:?}: {}", stderr(&o));
    stdout(&o)
}

#[test]
fn a_seeded_rendered_run_gives_the_same_animation_twice() {
    let sets = ["duration_s=1.0", "latency.kind=fixed", "latency.tau_s=0.1"];
    let (a, b) = (out_dir("anim_a"), out_dir("anim_b"));
    let report = run("scenarios/rendered_track.toml", &a, &sets);
    run("scenarios/rendered_track.toml", &b, &sets);
    assert!(report.contains("animation       26 frames in"), "{report}");
    let (ga, gb) = (
        std::fs::read(a.join("animation.gif")).unwrap(),
        std::fs::read(b.join("animation.gif")).unwrap(),
    );
    assert!(
        ga == gb,
        "animation.gif differs between two runs of the same seed"
    );
    assert!(ga.len() < 10 << 20, "{} bytes", ga.len());
    // report.html embeds it (a data: URI of these very bytes).
    let page = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert!(
        page.contains("data:image/gif;base64,") && page.contains("animation of the run"),
        "report.html does not embed the animation"
    );
    let (frames, (w, h), first) = decode(&ga);
    // 25 fps for 1 s: frames at 0, 0.04, ..., 1.0; each eye 320 px wide (640 / 2).
    assert_eq!(frames, 26);
    assert_eq!(w, 2 * 320 + 4);
    let eye_h = 240;
    let bar = h - eye_h;
    // The image-centre crosshair of each eye (principal point 320, 240 -> 160, 120): of its
    // four arms 5 px from the centre, the target's boxes (it starts near the centre) may
    // cover one or two.
    let px = |x: u32, y: u32| {
        let i = ((y * w + x) * 3) as usize;
        [first[i], first[i + 1], first[i + 2]]
    };
    for x0 in [0, 324] {
        let (cx, cy) = (x0 + 160, bar + 120);
        let arms = [(cx - 5, cy), (cx + 5, cy), (cx, cy - 5), (cx, cy + 5)];
        let green = arms
            .iter()
            .filter(|&&(x, y)| px(x, y) == [0, 255, 0])
            .count();
        assert!(green >= 2, "crosshair of the eye at x = {x0}: {green} arms");
    }
    // Text in the bar.
    let white = (0..w).flat_map(|x| (0..bar).map(move |y| (x, y)));
    assert!(white.filter(|&(x, y)| px(x, y) == [255, 255, 255]).count() > 200);
    // Without --animate there is none (and a rerun into the same directory removes it).
    let o = avsim(&[
        "run",
        "scenarios/rendered_track.toml",
        "--out",
        a.to_str().unwrap(),
        "--set",
        "duration_s=0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!a.join("animation.gif").exists());
    let page = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert!(!page.contains("data:image/gif"));
}

#[test]
fn the_shipped_rendered_scenarios_stay_within_the_size_bound() {
    // Default settings (their own latency models, every frame, 320 px per eye), shortened to
    // 1 s; the size per frame times the frames of the full run must stay under 10 MB (the
    // full runs measure 1.8 to 3.9 MB, see README).
    for name in ["rendered_track", "rendered_room", "rendered_decoy"] {
        let out = out_dir(&format!("anim_size_{name}"));
        let path = format!("scenarios/{name}.toml");
        run(&path, &out, &["duration_s=1.0"]);
        let bytes = std::fs::read(out.join("animation.gif")).unwrap();
        let (frames, _, _) = decode(&bytes);
        assert_eq!(frames, 26, "{name}");
        let text = std::fs::read_to_string(repo(&path)).unwrap();
        let duration: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("duration_s = "))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .expect("duration_s in the file");
        let full_frames = (duration * 25.0).floor() + 1.0;
        let projected = bytes.len() as f64 / frames as f64 * full_frames;
        assert!(
            projected < 10.0 * 1024.0 * 1024.0,
            "{name}: {} bytes for {frames} frames, {projected:.0} projected",
            bytes.len()
        );
    }
}

#[test]
fn every_kth_frame_and_bad_animation_keys() {
    let out = out_dir("anim_every");
    run(
        "scenarios/paper_step.toml",
        &out,
        &[
            "duration_s=1.0",
            "log.animation_every_n_frames=5",
            "log.animation_width_px=100",
        ],
    );
    let (frames, (w, _), _) = decode(&std::fs::read(out.join("animation.gif")).unwrap());
    assert_eq!(frames, 6, "frames 0, 5, ..., 25");
    assert_eq!(w, 2 * 100 + 4);
    for (set, key) in [
        (
            "log.animation_every_n_frames=0",
            "log.animation_every_n_frames",
        ),
        ("log.animation_width_px=8", "log.animation_width_px"),
        ("log.animation_width_px=5000", "log.animation_width_px"),
        ("log.animation=3", "log.animation"),
    ] {
        let o = avsim(&[
            "run",
            "scenarios/paper_step.toml",
            "--out",
            out.to_str().unwrap(),
            "--set",
            set,
        ]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{set}: {}", stderr(&o));
    }
}

/// The animation of a run with `sets`, or its exit 2: it never panics.
fn animate_or_refuse(name: &str, sets: &[&str]) -> Option<(usize, (u32, u32))> {
    let out = out_dir(name);
    let mut args = vec![
        "run",
        "scenarios/paper_step.toml",
        "--animate",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "duration_s=0.2",
    ];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = avsim(&args);
    match o.status.code() {
        Some(0) => {
            let (frames, size, _) = decode(&std::fs::read(out.join("animation.gif")).unwrap());
            Some((frames, size))
        }
        Some(2) => {
            let e = stderr(&o);
            assert!(e.contains("camera.") || e.contains("log.animation"), "{e}");
            None
        }
        c => panic!("{sets:?}: exit {c:?}: {}", stderr(&o)),
    }
}

#[test]
fn narrow_and_tall_cameras_animate_scaled_to_fit() {
    // 2 x 480: at 320 px per eye the eye would be 76,800 px tall (a GIF side is at most
    // 65,535); it is scaled to at most 2048 px tall, 9 px wide.
    let (frames, (w, h)) = animate_or_refuse("anim_narrow", &["camera.width_px=2"]).unwrap();
    assert_eq!(frames, 6, "25 fps for 0.2 s");
    assert!(h <= 2048 + 64 && w < 64, "{w} x {h}");
    // 16 x 16384 at 2048 px per eye: 2048 px tall, 2 px wide.
    let (_, (w, h)) = animate_or_refuse(
        "anim_tall",
        &[
            "camera.width_px=16",
            "camera.height_px=16384",
            "log.animation_width_px=2048",
        ],
    )
    .unwrap();
    assert!(h <= 2048 + 64 && w == 2 * 2 + 4, "{w} x {h}");
    // The extremes the schema accepts.
    for (name, sets) in [
        (
            "anim_1x16384",
            ["camera.width_px=1", "camera.height_px=16384"],
        ),
        (
            "anim_16384x1",
            ["camera.width_px=16384", "camera.height_px=1"],
        ),
        ("anim_1x1", ["camera.width_px=1", "camera.height_px=1"]),
    ] {
        if let Some((_, (w, h))) = animate_or_refuse(name, &sets) {
            assert!(w <= 2 * 2048 + 4 && h <= 2048 + 64, "{sets:?}: {w} x {h}");
        }
    }
}

#[test]
fn a_run_longer_than_the_frame_budget_is_decimated_and_the_report_says_so() {
    let out = out_dir("anim_budget");
    let o = avsim(&[
        "run",
        "scenarios/paper_step.toml",
        "--animate",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "duration_s=2.0",
        "--set",
        "log.animation_max_frames=10",
        "--set",
        "log.animation_every_n_frames=2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 51 camera frames (0..=2 s at 25 fps), every 2nd is 26 > 10: every 6th (3 x 2), frames
    // 0, 6, ..., 48.
    let want = serde_json::json!({
        "frames_kept": 9, "frames_total": 51, "every_nth": 6, "every_n_frames_asked": 2,
        "max_frames": 10, "eye_width_px": 320, "eye_height_px": 240,
    });
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed["animation"], want);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(written["animation"], want);
    let (frames, _, _) = decode(&std::fs::read(out.join("animation.gif")).unwrap());
    assert_eq!(frames, 9);
    // The text report says which frames were kept.
    let report = run(
        "scenarios/paper_step.toml",
        &out,
        &["duration_s=2.0", "log.animation_max_frames=10"],
    );
    assert!(
        report.contains("9 frames in")
            && report.contains("camera frames 0, 6, 12, ... of 51")
            && report.contains("budget of 10 frames"),
        "{report}"
    );
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        page.contains("9 animation frames: camera frames 0, 6, 12, ... of the run"),
        "report.html does not say which frames were kept"
    );
    // Without --animate summary.json has no `animation`; a bad budget is an input error.
    let o = avsim(&[
        "run",
        "scenarios/paper_step.toml",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "duration_s=0.2",
    ]);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(printed.get("animation").is_none());
    for bad in [
        "log.animation_max_frames=0",
        "log.animation_max_frames=100001",
    ] {
        let o = avsim(&["run", "scenarios/paper_step.toml", "--set", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains("log.animation_max_frames"), "{bad}");
    }
}

/// Heads whose cameras move apart animate their rectified pair (the images the stages read,
/// with the boxes where the stages drew them): one GIF frame per camera frame, both cameras.
#[test]
fn two_camera_heads_animate_their_rectified_pairs() {
    for name in ["evi_d70_pair", "vergence_head"] {
        let out = out_dir(&format!("animation_two_cameras_{name}"));
        run(&format!("scenarios/{name}.toml"), &out, &["duration_s=0.4"]);
        let (frames, (w, h), first) = decode(&std::fs::read(out.join("animation.gif")).unwrap());
        assert_eq!(
            frames, 11,
            "{name}: one per camera frame of 0.4 s at 25 fps"
        );
        assert!(w > 2 * h, "{name}: two images side by side, {w} x {h}");
        assert!(first.iter().any(|&c| c > 0), "{name}: drawn");
    }
}
