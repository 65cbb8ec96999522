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
