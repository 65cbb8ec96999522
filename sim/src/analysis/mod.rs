//! Frequency-domain and loop analysis of the head's axis loops (the paper's Section 2):
//! polynomials and transfer functions, Pade approximants of any order, exact-delay margins,
//! the sampled-data limit at the camera frame rate, step responses and their metrics.

pub mod error;
pub mod freq;
pub mod margins;
pub mod pade;
pub mod poly;
pub mod roots1d;
pub mod tf;

pub use error::{AnalysisError, Result};
