//! Why the analysis refuses a request ([`super::AnalysisError::InvalidInput`]): each case with
//! the numbers it was refused for, worded as the message a person reads.

use crate::fmt::{short, Short};
use thiserror::Error;

/// ` unit` after a number, or nothing for a pure number.
fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// An input the analysis does not take, or a request it will not compute (too large, not
/// covered for this law): the user's to change.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Refusal {
    /// A quantity that must be strictly positive (a period, a step, a zoom, a tolerance).
    #[error("{what} must be > 0{}, got {}", unit_suffix(unit), short(*value))]
    NotPositive {
        /// The quantity, as named in the message.
        what: &'static str,
        /// Its unit (`s`, `deg`), empty for a pure number.
        unit: &'static str,
        /// The value received.
        value: f64,
    },
    /// A quantity that must not be negative (a discretisation step, which may be 0).
    #[error("{what} must be >= 0, got {}", short(*value))]
    Negative {
        /// The quantity, as named in the message.
        what: &'static str,
        /// The value received.
        value: f64,
    },
    /// A delay above [`crate::analysis::inputs::MAX_ANALYSIS_DELAY_S`].
    #[error("delay {} s is above the analysis' limit of {limit_s} s", short(*tau_s), limit_s = Short(*limit_s))]
    DelayAboveLimit {
        /// The delay asked for, s.
        tau_s: f64,
        /// The largest delay taken, s.
        limit_s: f64,
    },
    /// An empty list of latency values: nothing to analyse.
    #[error("no latency values: there is no latency to analyse")]
    NoLatencyValues,
    /// A latency trace without a single value: no delay to analyse.
    #[error("latency trace is empty: there is no delay to analyse")]
    EmptyLatencyTrace,
    /// A measured latency is only known after a run, not to an analysis before it.
    #[error("latency.kind = \"measured\" has no delay before a run")]
    MeasuredLatency,
    /// More latency values than the analysis holds in memory.
    #[error("{count} latency values, more than the {most} the analysis takes")]
    TooManyLatencyValues {
        /// Values given.
        count: usize,
        /// Most taken.
        most: usize,
    },
    /// An empty latency sample (a distribution needs at least one value).
    #[error("latency sample is empty")]
    EmptyLatencySample,
    /// A latency distribution without any probability mass left to analyse.
    #[error("empty latency distribution")]
    EmptyLatencyDistribution,
    /// Lognormal latency parameters out of range.
    #[error("lognormal latency needs median > 0 and sigma >= 0, got {median_s}, {sigma}", median_s = Short(*median_s), sigma = Short(*sigma))]
    Lognormal {
        /// Median received, s.
        median_s: f64,
        /// Sigma received.
        sigma: f64,
    },
    /// A uniform latency whose bounds are the wrong way round.
    #[error("uniform latency: max {max_s} < min {min_s}", max_s = Short(*max_s), min_s = Short(*min_s))]
    UniformBounds {
        /// Lower bound, s.
        min_s: f64,
        /// Upper bound, s.
        max_s: f64,
    },
    /// A latency distribution needing more delay bins than the mean-square analysis builds.
    #[error("{bins} delay bins of {grid_s} s (most {most})", grid_s = Short(*grid_s))]
    DelayBins {
        /// Bins needed.
        bins: u64,
        /// Bin width, s.
        grid_s: f64,
        /// Most built.
        most: usize,
    },
    /// Latencies beyond the mean-square analysis' delay range.
    #[error("latencies up to {hi_s} s: the mean-square analysis takes delays up to 1e4 s", hi_s = Short(*hi_s))]
    MeanSquareLatency {
        /// Largest latency, s.
        hi_s: f64,
    },
    /// The sampled-data analysis has no lifted form of the Smith predictor's model delay.
    #[error(
        "the sampled-data analysis does not cover law `smith` (its controller holds a model \
         delay)"
    )]
    SampledSmith,
    /// The step response of law `smith` would need its model delay inside the controller.
    #[error(
        "the step response of law `smith` is not computed by the analysis (its controller \
         holds a model delay); run the scenario instead"
    )]
    SmithStep,
    /// The fixed-model-delay analysis asked of another law.
    #[error("the fixed-model-delay analysis is for law `smith`")]
    NotSmith,
    /// The Smith predictor's grids together would exceed their limit at this delay.
    #[error(
        "delay {} s: the Smith predictor's analysis (its loop and the mismatch region) \
         resolves the model delay's ripple with about {total:.1e} frequencies, more than its \
         limit of {most:.1e}; this loop takes delays up to about {} s",
        short(*tau_s),
        short(*max_delay_s)
    )]
    SmithAnalysisSize {
        /// The larger of the delay and the model delay, s.
        tau_s: f64,
        /// Frequencies all grids would take.
        total: f64,
        /// Most frequencies allowed.
        most: f64,
        /// Largest delay this loop takes within the limit, s.
        max_delay_s: f64,
    },
    /// One Smith grid would exceed its limit at this model delay.
    #[error(
        "model delay {} s: the Smith analysis resolves the model delay's ripple with at most \
         {most} frequencies, fewer than this delay needs",
        short(*tau_m_s)
    )]
    SmithGrid {
        /// Model delay, s.
        tau_m_s: f64,
        /// Most frequencies of one grid.
        most: u64,
    },
    /// The jitter margin's search would need more frequencies than it builds.
    #[error(
        "jitter margin at {} s: resolving the delay's ripple up to {w_rad_s:.3e} rad/s needs \
         {needed:.3e} frequencies (most {most})",
        short(*tau_s)
    )]
    JitterGrid {
        /// Delay, s.
        tau_s: f64,
        /// Top of the ripple's band, rad/s.
        w_rad_s: f64,
        /// Frequencies needed.
        needed: f64,
        /// Most built.
        most: usize,
    },
    /// A jitter spread outside `0 < a <= 1 <= b`.
    #[error("jitter limit: the spread must be 0 < a <= 1 <= b, got a = {a}, b = {b}", a = Short(*a), b = Short(*b))]
    JitterSpread {
        /// Lower factor on the delay.
        a: f64,
        /// Upper factor on the delay.
        b: f64,
    },
    /// The inner loop's Gramian (Lyapunov) equation has no unique solution.
    #[error("the inner loop's Gramian equation is singular")]
    SingularGramian,
    /// An inner loop with direct feedthrough: its sampled jitter margin is 0, not computed.
    #[error(
        "the inner loop passes its setpoint straight through (biproper): a jitter pulse \
         reaches the camera undamped, the sampled jitter margin is 0"
    )]
    BiproperInnerLoop,
    /// An inner loop with a pole on or right of the imaginary axis.
    #[error("the inner loop is not asymptotically stable: its aliased spectrum is unbounded")]
    UnstableInnerLoop,
    /// The sampled jitter margin's search would need more frequencies than it builds.
    #[error(
        "delay {tau_s} s spans {frames} frames: the sampled jitter margin searches at most \
         {most} frequencies",
        tau_s = Short(*tau_s))]
    SampledJitterGrid {
        /// Delay, s.
        tau_s: f64,
        /// Whole frames in the delay.
        frames: usize,
        /// Most frequencies searched.
        most: usize,
    },
    /// A delay of more frames than the lifted sampled-data matrix is built for.
    #[error(
        "delay {tau_s} s is {frames} frames of {t_frame_s} s: the lifted matrix is built for at \
         most {most} frames",
        tau_s = Short(*tau_s), t_frame_s = Short(*t_frame_s))]
    LiftedFrames {
        /// Delay, s.
        tau_s: f64,
        /// Whole frames in the delay.
        frames: usize,
        /// Frame period, s.
        t_frame_s: f64,
        /// Most frames of this loop.
        most: usize,
    },
    /// State-space matrices whose shapes do not fit together.
    #[error("state-space dimensions do not match")]
    StateSpaceShape,
    /// A transfer function with a zero denominator.
    #[error("transfer function denominator is zero")]
    ZeroDenominator,
    /// The zero polynomial has no roots to compute.
    #[error("roots of the zero polynomial are undefined")]
    ZeroPolynomialRoots,
    /// A Bode plot of a loop that is 0 at every frequency (its magnitude has no dB value).
    #[error("Bode plot of an identically zero loop")]
    ZeroLoopBode,
    /// Margin search options out of range.
    #[error("bad margin search options")]
    MarginOptions,
    /// A step response's horizon or step not positive.
    #[error("step response needs t_end > 0 and h > 0 (got {t_end_s}, {h_s})", t_end_s = Short(*t_end_s), h_s = Short(*h_s))]
    StepHorizon {
        /// End time, s.
        t_end_s: f64,
        /// Step, s.
        h_s: f64,
    },
    /// A step response of more integration steps than it computes.
    #[error("{steps} integration steps requested: choose a larger step or shorter horizon", steps = Short(*steps))]
    StepCount {
        /// Steps the horizon needs.
        steps: f64,
    },
    /// The method of steps, whose step is at most the delay, needs too many steps.
    #[error(
        "the method of steps needs steps no longer than the delay ({} s): {steps:.3e} steps \
         over {t_end_s} s, more than {most:.0e}",
        short(*tau_s)
    , t_end_s = Short(*t_end_s))]
    MethodOfSteps {
        /// Delay, s.
        tau_s: f64,
        /// Steps needed.
        steps: f64,
        /// Horizon, s.
        t_end_s: f64,
        /// Most steps computed.
        most: f64,
    },
    /// Step metrics of series of different or zero length.
    #[error("step_info needs equally long, non-empty t and y (got {t_len} and {y_len})")]
    StepInfoLengths {
        /// Time samples.
        t_len: usize,
        /// Output samples.
        y_len: usize,
    },
    /// Time samples not in ascending order.
    #[error("time samples must be ascending")]
    TimeNotAscending,
    /// Step metric limits out of range.
    #[error("bad step_info limits: threshold {threshold}, rise {rise:?}", threshold = Short(*threshold))]
    StepInfoLimits {
        /// Settling band, relative.
        threshold: f64,
        /// Rise fractions (low, high).
        rise: (f64, f64),
    },
    /// Step metrics relative to a final value of 0 are undefined.
    #[error("step_info is relative to the final value, which is 0")]
    ZeroFinalValue,
    /// A response that never reaches the rise limit, so it has no rise time.
    #[error("response never reaches {fraction} of the final value {final_value}", fraction = Short(*fraction), final_value = Short(*final_value))]
    NeverRises {
        /// The rise fraction not reached.
        fraction: f64,
        /// The final value.
        final_value: f64,
    },
    /// A delay of more frames than the ideal timing counts.
    #[error("delay {tau_s} s spans more than 1e12 frames", tau_s = Short(*tau_s))]
    DelayFrames {
        /// Delay, s.
        tau_s: f64,
    },
    /// A delay of more physics steps than the engine's timing counts.
    #[error("delay {tau_s} s is more than {most} physics steps of {dt_s} s", tau_s = Short(*tau_s), dt_s = Short(*dt_s))]
    DelaySteps {
        /// Delay, s.
        tau_s: f64,
        /// Most steps.
        most: u64,
        /// Physics step, s.
        dt_s: f64,
    },
    /// A frame period whose phase on the physics-step grid does not repeat soon enough.
    #[error(
        "the frame period {t_frame_s} s does not repeat on the physics-step grid ({dt_s} s) \
         within {most} frames",
        t_frame_s = Short(*t_frame_s), dt_s = Short(*dt_s))]
    NoScheduleCycle {
        /// Frame period, s.
        t_frame_s: f64,
        /// Physics step, s.
        dt_s: f64,
        /// Most frames of a cycle.
        most: u64,
    },
}
