//! The model vocabulary every layer shares, and nothing else: the axes and their inner loops,
//! the outer law's settings and its linear form, the camera, the latency, the time base. A
//! leaf: it imports nothing of this crate, so the analysis maths, the laws, the scenario
//! loader, the engine and the studies all build on it without pointing at one another.

pub mod axis;
pub mod camera;
pub mod error_kind;
pub mod fmt;
pub mod head;
pub mod latency;
pub mod log;
pub mod outer;
pub mod predictor;
pub mod timebase;

pub use axis::{Axes, Axis, AxisName, DcMotor, Drive, FieldError, InnerLoop, UnknownAxis};
pub use camera::{Camera, CameraModelKind, RenderMode};
pub use error_kind::ErrorKind;
pub use fmt::short;
pub use head::{Belief, CameraUnit, HeadLayout, PoseError};
pub use latency::{Latency, LatencySource, ProcessingKind};
pub use log::{Log, StabilityRules};
pub use outer::{LawSpec, LinearLaw, Outer, PixelToAngleKind, ZoomLaw, ZoomModeKind};
pub use predictor::{Horizon, PredictorKind, PredictorSpec};
pub use timebase::{
    frame_step, frames_captured, latency_steps, steps_to_latency, trace_values_needed,
};
