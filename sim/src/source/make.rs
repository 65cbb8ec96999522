//! The scenario's measurement source: the ideal camera or rendered frames through the vision
//! pipeline, as `camera.model` says.

use super::ideal::IdealCamera;
use super::interface::MeasurementSource;
use super::rendered::RenderedPipelineSource;
use crate::model::CameraModelKind;
use crate::scenario::Scenario;
use crate::SimError;

/// Builds the measurement source a scenario asks for.
pub fn make_source(scenario: &Scenario) -> Result<Box<dyn MeasurementSource>, SimError> {
    match scenario.camera.model {
        CameraModelKind::Ideal => Ok(Box::new(
            IdealCamera::new(
                scenario.head(),
                scenario.object.radius_m,
                scenario.camera.pixel_noise_px,
                scenario.seed,
            )
            .with_belief(scenario.layout.belief(&scenario.camera.rig)),
        )),
        CameraModelKind::Rendered => Ok(Box::new(RenderedPipelineSource::new(scenario)?)),
    }
}
