//! `avsim analyze` as a study: a request checked whole ([`request`]), one axis of a scenario
//! analysed at its delays into a serialisable report ([`study`]), and the report's files and
//! figures ([`files`]). It sits on top of the analysis maths ([`crate::analysis`]) and the
//! scenario, beside the sweep and the batch.

pub mod files;
pub mod head_loop;
pub mod request;
pub mod study;

pub use head_loop::{head_loop, HeadLoop};
pub use request::{scenario_delays, AnalyzeOptions, AnalyzeRequest, RequestError, RequestInput};
pub use study::{analyze, AnalysisReport, DelayPoint, SmithReport};
