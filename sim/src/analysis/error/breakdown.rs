//! Why a numerical algorithm of the analysis gave up ([`super::AnalysisError::Numerical`]):
//! reported instead of an answer that would be garbage.

use crate::fmt::short;
use thiserror::Error;

/// A numerical failure of the analysis: the run's, not the input's.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Breakdown {
    /// A breakdown at one of several analysed delays, naming it.
    #[error("at delay {} s: {cause}", short(*tau_s))]
    AtDelay {
        /// The delay analysed, s.
        tau_s: f64,
        /// What broke down there.
        cause: Box<Breakdown>,
    },
    /// The Pade phase error's bisection found no frequency where it meets the tolerance.
    #[error("Pade phase error never reached the tolerance")]
    PadeTolerance,
    /// The sampled loop's factored form overflowed.
    #[error("the sampled loop's poles or zeros are not finite")]
    SampledRootsNotFinite,
    /// A pole on the circle whose encirclements are counted: the count is undefined.
    #[error("a pole of the sampled loop lies on the circle tested")]
    PoleOnCircle,
    /// The sampled loop's log-magnitude is NaN somewhere on the unit circle.
    #[error("the sampled loop's gain is not a number on the unit circle")]
    SampledGainNan,
    /// The stability of the sampled loop flips more often than the search follows.
    #[error("the sampled loop's stability changes more than {budget} times below {frames} frames")]
    StabilityChanges {
        /// Counts allowed.
        budget: u64,
        /// Frames searched up to.
        frames: u64,
    },
    /// The spectral radius' bisection ran past `e^1000`.
    #[error("the sampled loop's spectral radius is beyond e^1000")]
    RadiusOverflow,
    /// `|T(jw)|` is NaN on the jitter margin's grid.
    #[error("jitter margin: |T(jw)| is not a number")]
    JitterNan,
    /// The supremum of `w |T(jw)|` overflowed.
    #[error("jitter margin: sup of w |T(jw)| is not finite")]
    JitterSupNotFinite,
    /// The sampled loop's response is NaN on the sampled jitter margin's grid.
    #[error("sampled jitter margin at delay {tau_s} s: the loop's response is not a number")]
    SampledJitterNan {
        /// Delay, s.
        tau_s: f64,
    },
    /// `jw - A` is singular at the frequency evaluated.
    #[error("j{w_rad_s} is an eigenvalue of A")]
    ImaginaryEigenvalue {
        /// Frequency, rad/s.
        w_rad_s: f64,
    },
    /// The matrix exponential has non-finite entries.
    #[error("matrix exponential overflowed")]
    ExpOverflow,
    /// A matrix with non-finite entries whose eigenvalues were asked for.
    #[error("non-finite matrix entry")]
    NonFiniteMatrix,
    /// The real Schur iteration did not converge.
    #[error("eigenvalues did not converge")]
    EigenvaluesNotConverged,
    /// The companion matrix of a polynomial overflowed.
    #[error("polynomial coefficients overflow the companion matrix")]
    CompanionOverflow,
    /// The companion matrix' Schur iteration did not converge.
    #[error("companion-matrix eigenvalues did not converge")]
    CompanionNotConverged,
    /// A polynomial root overflowed after polishing.
    #[error("non-finite polynomial root")]
    NonFiniteRoot,
    /// A bracket without a sign change (or with a non-finite end value) given to a root search.
    #[error("no sign change on [{a:.6e}, {b:.6e}] (f = {fa:.3e}, {fb:.3e})")]
    NoSignChange {
        /// Bracket's lower end.
        a: f64,
        /// Bracket's upper end.
        b: f64,
        /// `f(a)`.
        fa: f64,
        /// `f(b)`.
        fb: f64,
    },
    /// The function of a root search is not finite at a point it stepped to.
    #[error("f({x}) = {fx}")]
    NotFiniteAt {
        /// The point.
        x: f64,
        /// `f(x)`.
        fx: f64,
    },
    /// The step response overflowed.
    #[error("step response overflowed (unstable loop over a long horizon)")]
    StepOverflow,
    /// The short-delay step's implicit equation is singular.
    #[error("short-delay step matrix is singular")]
    SingularStepMatrix,
    /// A frame cycle without any interval.
    #[error("empty frame cycle")]
    EmptyFrameCycle,
    /// More crossings of the negative real axis than the stability count holds.
    #[error("too many axis crossings to count")]
    TooManyCrossings,
}
