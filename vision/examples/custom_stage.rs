//! A stage written outside the vision crate, registered under its own kind and used from a
//! scenario-style `[[vision.stages]]` list like any built-in stage.
//!
//! `BrightestPixel` ignores colour and takes the brightest pixel of the left image as the
//! target (a laser-pointer tracker). Run it:
//!
//! ```text
//! cargo run --release -p vision --example custom_stage
//! ```

use nalgebra::Point2;
use serde::Deserialize;
use vision::frame::StereoFrame;
use vision::measurement::Measurement;
use vision::pipeline::{Pipeline, PipelineConfig};
use vision::registry::{parse_params, Registry, StageKind, StageParamError};
use vision::stage::{
    CameraModel, Flow, LostReason, PipelineState, Stage, StageContext, StageError,
};

/// The kind: a unit struct behind [`StageKind`], like the built-in ones.
pub struct BrightestPixel;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    /// Grey level (R+G+B, 0..=765) below which nothing counts as the target.
    min_level: u32,
}

impl StageKind for BrightestPixel {
    fn name(&self) -> &'static str {
        "brightest_pixel"
    }
    fn summary(&self) -> &'static str {
        "the brightest pixel of the left image is the target (example of an outside stage)"
    }
    fn build(&self, params: &toml::Table) -> Result<Box<dyn Stage>, StageParamError> {
        let p: Params = parse_params(params)?;
        if p.min_level > 765 {
            return Err(StageParamError::new(
                "min_level",
                format!("must be <= 765, got {}", p.min_level),
            ));
        }
        Ok(Box::new(BrightestPixelStage {
            min_level: p.min_level,
        }))
    }
}

pub struct BrightestPixelStage {
    min_level: u32,
}

impl Stage for BrightestPixelStage {
    fn process(
        &mut self,
        frame: &StereoFrame,
        ctx: &StageContext<'_>,
        state: &mut PipelineState,
    ) -> Result<Flow, StageError> {
        let best = frame
            .left
            .enumerate_pixels()
            .map(|(x, y, p)| (p.0.iter().map(|&c| u32::from(c)).sum::<u32>(), x, y))
            .max_by_key(|(level, x, y)| (*level, std::cmp::Reverse((*y, *x))));
        match best {
            Some((level, x, y)) if level >= self.min_level => {
                let left_px = Point2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
                state.target_px = Some(left_px);
                state.measurement = Some(Measurement::from_stereo(
                    &ctx.camera.intrinsics,
                    frame.pose.zoom,
                    ctx.camera.baseline_m,
                    left_px,
                    None,
                    0.5,
                    1.0,
                ));
                Ok(Flow::Continue)
            }
            _ => Ok(Flow::Lost(LostReason::NoTarget)),
        }
    }
}

/// The registry with the built-in kinds plus this one.
pub fn registry() -> Registry {
    Registry::builtin()
        .with(BrightestPixel)
        .expect("`brightest_pixel` is not a built-in kind")
}

fn main() {
    let config: PipelineConfig = toml::from_str(
        r#"
[[stages]]
kind = "brightest_pixel"
min_level = 600
"#,
    )
    .expect("valid TOML");
    let camera = CameraModel {
        intrinsics: vision::camera::Intrinsics::from_hfov(64, 48, 48f64.to_radians()),
        baseline_m: 0.12,
    };
    let mut pipeline = match Pipeline::build(&config.stages, &registry(), camera) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let mut frame = StereoFrame::new(64, 48);
    frame.pose.zoom = 1.0;
    frame.left.put_pixel(40, 10, image::Rgb([255, 255, 250]));
    let report = pipeline
        .process(&frame, None)
        .expect("the stage cannot fail");
    let m = report.measurement.expect("a bright pixel is there");
    println!(
        "brightest pixel at ({:.1}, {:.1}); error from the principal point ({:+.1}, {:+.1}) px; \
         stage time {:.1} us",
        m.left_px.x,
        m.left_px.y,
        m.err_x_px,
        m.err_y_px,
        report.stage_times_s[0].1 * 1e6
    );
    println!("known kinds: {}", registry().names().join(", "));
}
