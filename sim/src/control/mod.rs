//! The outer (vision) loop as plugins: a [`Law`] turns an arriving, delayed measurement into
//! pan and tilt setpoints for the inner axis loops, the way a vision stage turns a frame into
//! a measurement. Laws are found by `[outer] law = "..."` in a [`LawRegistry`]; the built-in
//! `paper`, `look_at`, `pi` and `smith` are registered like any other (`builtin.rs`), and a
//! crate of its own registers more (`sim/examples/custom_law/`).
//!
//! The framework around the law ([`OuterController`]) does what every law shares: the pixel
//! error to angle conversion, the clamp into the axes' position ranges, and the zoom law
//! (zoom keeps the target's image size, from stereo depth or apparent radius).

pub mod anti_windup;
mod builtin;
pub mod law;
pub mod outer;
pub mod predictor;
mod registry;
pub mod smith;

pub use crate::model::{Horizon, LawSpec, PredictorKind, PredictorSpec};
pub use builtin::{velocity_lag_s, LookAt, Paper, Pi};
pub use law::{
    angular_error, parse_params, Arrival, Law, LawContext, LawError, LawKind, LawOutput, Setpoints,
};
pub use outer::OuterController;
pub use predictor::Predicted;
pub use registry::LawRegistry;
pub use smith::{Smith, SmithParams};
