//! `avsim render`: runs the closed loop to a time and writes the rendered pair with the truth.

mod common;
use common::*;

#[test]
fn render_writes_decodable_pngs_with_the_truth_marked_and_a_truth_file() {
    let out = out_dir("render_cli");
    let o = avsim(&[
        "render",
        "scenarios/rendered_room.toml",
        "--at",
        "1.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("centroid"), "{}", stdout(&o));
    let left = image::open(out.join("left.png"))
        .expect("left.png decodes")
        .to_rgb8();
    let right = image::open(out.join("right.png"))
        .expect("right.png decodes")
        .to_rgb8();
    let both = image::open(out.join("side_by_side.png"))
        .expect("side_by_side.png decodes")
        .to_rgb8();
    assert_eq!(left.dimensions(), (640, 480));
    assert_eq!(right.dimensions(), (640, 480));
    assert_eq!(both.width(), 2 * 640 + sim::render::annotate::GAP_PX);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["t_s"], 1.2);
    let c = &truth["truth"]["left"]["centroid_px"];
    let (cx, cy) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
    // The marks are drawn around the centroid: the centroid pixel is magenta.
    let p = left.get_pixel(cx.floor() as u32, cy.floor() as u32).0;
    assert_eq!(p, sim::render::annotate::CENTROID_COLOUR.0);
    assert!(left
        .pixels()
        .any(|p| *p == sim::render::annotate::CENTRE_COLOUR));
    // Not a flat test card: the room has many distinct colours.
    let mut colours: Vec<[u8; 3]> = left.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 2000, "only {} colours", colours.len());

    let raw = out_dir("render_cli_raw");
    let o = avsim(&[
        "render",
        "scenarios/rendered_room.toml",
        "--at",
        "1.2",
        "--no-marks",
        "--out",
        raw.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plain = image::open(raw.join("left.png")).unwrap().to_rgb8();
    assert!(!plain
        .pixels()
        .any(|p| *p == sim::render::annotate::CENTROID_COLOUR));
    // A shared head's rig is rectified by construction: its rectified pair is its own images.
    let rectified = image::open(raw.join("rectified_left.png"))
        .unwrap()
        .to_rgb8();
    let same = rectified
        .pixels()
        .zip(plain.pixels())
        .filter(|(a, b)| a == b)
        .count();
    assert!(same * 1000 >= 999 * plain.len() / 3, "{same} pixels equal");
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn truth_json_gives_both_cameras_and_the_rectified_projections() {
    let out = out_dir("render_cli_cameras");
    let o = avsim(&[
        "render",
        "scenarios/rendered_room.toml",
        "--at",
        "0.8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let zoom = truth["pose"]["zoom"].as_f64().unwrap();
    let mut centres = vec![];
    for eye in ["left", "right"] {
        let c = &truth["cameras"][eye];
        let (k, r) = (matrix(&c["K"]), matrix(&c["R"]));
        let t: Vec<f64> = c["t"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        // K at the frame's zoom (48 deg across 640 px at zoom 1), zero skew.
        let f = 320.0 / 24f64.to_radians().tan() * zoom;
        assert!(
            (k[0][0] - f).abs() < 1e-9 && (k[1][1] - f).abs() < 1e-9,
            "{k:?}"
        );
        assert_eq!(
            (k[0][1], k[0][2], k[1][2], k[2][2]),
            (0.0, 320.0, 240.0, 1.0)
        );
        // R a rotation, and the optical centre -R^T t.
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|n| r[i][n] * r[j][n]).sum();
                assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
        centres.push([0, 1, 2].map(|j| -(0..3).map(|i| r[i][j] * t[i]).sum::<f64>()));
        // The rectified projection of a shared head is the camera's own K [R | t].
        let p = matrix(&truth["rectified"][format!("P_{eye}")]);
        for i in 0..3 {
            for j in 0..4 {
                let want: f64 = if j < 3 {
                    (0..3).map(|n| k[i][n] * r[n][j]).sum()
                } else {
                    (0..3).map(|n| k[i][n] * t[n]).sum()
                };
                assert!(
                    (p[i][j] - want).abs() < 1e-6 * (1.0 + want.abs()),
                    "P_{eye} {p:?}"
                );
            }
        }
    }
    let baseline = (0..3)
        .map(|i| (centres[1][i] - centres[0][i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((baseline - 0.12).abs() < 1e-12, "baseline {baseline}");
    for name in ["rectified_left.png", "rectified_right.png"] {
        let img = image::open(out.join(name)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (640, 480));
    }
}

#[test]
fn render_refuses_a_time_outside_the_run_and_a_bad_scene() {
    let out = out_dir("render_cli_bad");
    let o = avsim(&[
        "render",
        "scenarios/rendered_room.toml",
        "--at",
        "99",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--at"), "{}", stderr(&o));

    let o = avsim(&[
        "render",
        "scenarios/rendered_room.toml",
        "--at",
        "1",
        "--set",
        "scene.sensor.blur_samples=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("scene.sensor.blur_samples"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_bad_render_mode_names_the_key_and_the_valid_values() {
    let out = out_dir("render_cli_mode");
    let o = avsim(&[
        "run",
        "scenarios/rendered_room.toml",
        "--set",
        "camera.render=bogus",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    for part in [
        "--set camera.render=bogus",
        "`camera.render`",
        "on_demand",
        "full",
    ] {
        assert!(stderr(&o).contains(part), "{part}: {}", stderr(&o));
    }
    let file = out.join("bogus.toml");
    std::fs::write(
        &file,
        "duration_s = 1.0\n[camera]\nmodel = \"rendered\"\nrender = \"bogus\"\n",
    )
    .unwrap();
    let o = avsim(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("bogus.toml:4:"), "{}", stderr(&o));
    assert!(stderr(&o).contains("`camera.render`"), "{}", stderr(&o));
}

#[test]
fn the_animation_draws_whole_frames_whichever_the_render_mode() {
    let gif = |mode: &str| {
        let out = out_dir(&format!("render_cli_anim_{mode}"));
        let o = avsim(&[
            "run",
            "scenarios/rendered_track.toml",
            "--set",
            "duration_s=0.8",
            "--set",
            "latency.kind=fixed",
            "--set",
            "latency.tau_s=0.04",
            "--set",
            &format!("camera.render={mode}"),
            "--animate",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read(out.join("animation.gif")).unwrap()
    };
    assert!(gif("on_demand") == gif("full"), "animation.gif differs");
}
