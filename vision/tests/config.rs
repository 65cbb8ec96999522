//! Building pipelines from configuration: errors that name the stage, the field and the known
//! kinds; a stage kind from outside the crate (the `custom_stage` example) used by name.

mod common;

use common::{camera, specs};
use vision::pipeline::{default_specs, Pipeline};
use vision::registry::{ConfigError, Registry};

#[path = "../examples/custom_stage.rs"]
#[allow(dead_code)]
mod custom_stage;

fn build(text: &str) -> Result<Pipeline, ConfigError> {
    Pipeline::build(&specs(text), &Registry::builtin(), camera(64, 48))
}

#[test]
fn unknown_kind_names_the_index_and_lists_known_kinds() {
    let e = build(
        "[[stages]]\nkind = \"segment\"\nhsv = { h_min_deg = 0.0, h_max_deg = 20.0 }\n\
         [[stages]]\nkind = \"blur\"\n",
    )
    .unwrap_err();
    assert_eq!(e.index(), Some(1));
    let msg = e.to_string();
    assert!(
        msg.contains("vision.stages[1]") && msg.contains("`blur`"),
        "{msg}"
    );
    for k in [
        "roi",
        "segment",
        "morphology",
        "components",
        "select",
        "stereo",
        "triangulate",
        "external",
    ] {
        assert!(msg.contains(k), "{msg} lacks {k}");
    }
}

#[test]
fn unknown_field_and_bad_values_name_stage_field_and_kinds() {
    let e = build("[[stages]]\nkind = \"morphology\"\nop = \"open\"\nradius = 1\nradus = 2\n")
        .unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.field(), Some("radus"), "{msg}");
    assert!(
        msg.contains("vision.stages[0] (kind = \"morphology\")") && msg.contains("known kinds"),
        "{msg}"
    );

    let e = build("[[stages]]\nkind = \"morphology\"\nop = \"thin\"\n").unwrap_err();
    assert_eq!(e.field(), Some("op"), "{e}");
    assert!(e.to_string().contains("open"), "lists the valid ops: {e}");

    let e = build("[[stages]]\nkind = \"morphology\"\nop = \"open\"\nradius = 99\n").unwrap_err();
    assert_eq!(e.field(), Some("radius"), "{e}");

    let e = build("[[stages]]\nkind = \"segment\"\nhsv = { h_min_deg = 0.0, h_max_deg = 20.0, s_min = 2.0 }\n").unwrap_err();
    assert_eq!(e.field(), Some("hsv.s_min"), "{e}");

    let e = build("[[stages]]\nkind = \"segment\"\n").unwrap_err();
    assert!(e.to_string().contains("exactly one colour model"), "{e}");

    let e = build("[[stages]]\nkind = \"stereo\"\ndisparity_px = [10.0, 1.0]\n").unwrap_err();
    assert_eq!(e.field(), Some("disparity_px"), "{e}");

    let e = build("[[stages]]\nkind = \"external\"\ncommand = []\n").unwrap_err();
    assert_eq!(e.field(), Some("command"), "{e}");

    let e = Pipeline::build(&[], &Registry::builtin(), camera(64, 48)).unwrap_err();
    assert!(matches!(e, ConfigError::Empty { .. }));
}

#[test]
fn default_specs_build_and_duplicate_kinds_are_numbered() {
    let p = Pipeline::build(&default_specs(true), &Registry::builtin(), camera(64, 48)).unwrap();
    let names: Vec<_> = p.stage_names().collect();
    assert_eq!(names[0], "roi");
    assert!(
        names.contains(&"morphology#2") && names.contains(&"morphology#3"),
        "{names:?}"
    );
    let p = build("[[stages]]\nkind = \"triangulate\"\nname = \"tri\"\n").unwrap();
    assert_eq!(p.stage_names().collect::<Vec<_>>(), ["tri"]);
}

#[test]
fn registry_keeps_registration_order_and_refuses_duplicates() {
    let r = custom_stage::registry();
    let names = r.names();
    assert_eq!(names.last().map(String::as_str), Some("brightest_pixel"));
    assert_eq!(names[0], "roi");
    assert!(matches!(
        Registry::builtin().with(vision::stages::segment::Segment),
        Err(ConfigError::DuplicateKind(k)) if k == "segment"
    ));
}

#[test]
fn an_outside_stage_is_used_from_a_stage_list() {
    let r = custom_stage::registry();
    let text = "[[stages]]\nkind = \"brightest_pixel\"\nmin_level = 600\n";
    let mut p = Pipeline::build(&specs(text), &r, camera(64, 48)).unwrap();
    let mut f = vision::frame::StereoFrame::new(64, 48);
    f.pose.zoom = 1.0;
    f.left.put_pixel(7, 30, image::Rgb([250, 250, 250]));
    let m = p.process(&f, None).unwrap().measurement.unwrap();
    assert_eq!((m.left_px.x, m.left_px.y), (7.5, 30.5));
    assert_eq!(m.err_x_px, 7.5 - 32.0);
    // Its parameters are checked like a built-in stage's, and the builtin registry does not know it.
    let e = Pipeline::build(
        &specs("[[stages]]\nkind = \"brightest_pixel\"\nmin_level = 900\n"),
        &r,
        camera(64, 48),
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("min_level"));
    assert!(build(text)
        .unwrap_err()
        .to_string()
        .contains("unknown stage kind `brightest_pixel`"));
}
