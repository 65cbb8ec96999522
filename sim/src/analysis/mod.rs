//! Frequency-domain and loop analysis of the head's axis loops (the paper's Section 2):
//! polynomials and transfer functions, Pade approximants of any order, exact-delay margins,
//! the sampled-data limit at the camera frame rate (every frame processed, or a single worker
//! that drops frames while busy), the jitter margin, mean-square stability with random
//! delays, step responses and their metrics.

pub mod error;
pub mod freq;
pub mod inputs;
pub mod jitter;
pub mod law_gains;
pub mod margins;
pub mod model;
pub mod pade;
pub mod poly;
pub mod random;
pub mod roots1d;
pub mod sampled;
pub mod sampled_jitter;
pub mod smith;
pub mod ss;
pub mod step;
pub mod tf;
pub mod timing;
pub mod unit_circle;
pub mod zoom_kp;

pub use crate::model::{AxisName, DcMotor, Drive, InnerLoop, LinearLaw};
pub use error::{AnalysisError, Breakdown, Refusal, Result, Uncovered};
pub use model::LoopModel;
