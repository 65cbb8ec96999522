//! Helpers shared by the vision integration tests.
#![allow(dead_code)]

use vision::camera::Intrinsics;
use vision::pipeline::{default_specs, Pipeline, StageSpec};
use vision::registry::Registry;
use vision::stage::CameraModel;

pub const W: u32 = 320;
pub const H: u32 = 240;

pub fn camera(width: u32, height: u32) -> CameraModel {
    CameraModel {
        intrinsics: Intrinsics::from_hfov(width, height, 48f64.to_radians()),
        baseline_m: 0.12,
    }
}

pub fn pipeline(roi: bool) -> Pipeline {
    Pipeline::build(&default_specs(roi), &Registry::builtin(), camera(W, H)).unwrap()
}

pub fn specs(text: &str) -> Vec<StageSpec> {
    #[derive(serde::Deserialize)]
    struct File {
        stages: Vec<StageSpec>,
    }
    toml::from_str::<File>(text).unwrap().stages
}
