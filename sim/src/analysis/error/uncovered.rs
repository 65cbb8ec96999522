//! Which loop structures the linear analysis does not represent
//! ([`super::AnalysisError::LoopNotCovered`]).

use thiserror::Error;

/// A loop the linear analysis cannot represent: the scenario is valid, its analysis is not
/// defined.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Uncovered {
    /// An analysis report written without a loop model has no plots to draw.
    #[error("the report has no loop model")]
    NoLoopModel,
    /// The zoom axis with its vision feedback off is open loop.
    #[error("the zoom axis has no vision feedback (outer.zoom.mode = \"off\")")]
    ZoomOff,
    /// A law kind without a linear form.
    #[error("law `{law}` has no linear model")]
    NoLinearModel {
        /// The law's kind, as registered.
        law: String,
    },
    /// A predictor with calibrated pixel-to-angle off the calibration zoom: the predictor
    /// sits inside the feedback loop.
    #[error(
        "with a predictor and pixel_to_angle = \"calibrated\" away from the calibration zoom \
         the measured target angle depends on the head's, which puts the predictor inside the \
         feedback loop; analyse at pixel_to_angle = \"current_focal\""
    )]
    PredictorCalibrated,
    /// More zeros than poles: the open loop is improper.
    #[error("improper open loop (more zeros than poles)")]
    Improper,
    /// A biproper loop with `|L(inf)| >= 1` and a delay: a neutral delay equation.
    #[error("biproper loop with |L(inf)| >= 1 and a delay is of neutral type")]
    Neutral,
}
