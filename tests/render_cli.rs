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
