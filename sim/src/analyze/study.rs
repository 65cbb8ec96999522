//! One axis of a scenario analysed at a list of delays: the content of `avsim analyze`, as a
//! serialisable report (infinite margins are `None`, i.e. JSON `null`, with a note).

use super::request::{AnalyzeOptions, AnalyzeRequest};
use crate::analysis::error::{AnalysisError, Breakdown, Result};
use crate::analysis::inputs::MAX_ANALYSIS_DELAY_S;
use crate::analysis::jitter::jitter_margin;
use crate::analysis::margins::{all_margins, pade_critical_delay, AllMargins};
use crate::analysis::model::LoopModel;
use crate::analysis::pade::{pade, pade_accurate_bandwidth};
use crate::analysis::random::{random_latency_report, LatencyDistribution, RandomLatencyReport};
use crate::analysis::sampled::sampled_delay_margin;
use crate::analysis::sampled_jitter::sampled_jitter_margin;
use crate::analysis::smith::{
    fixed_model_delay, mismatch_region, FixedDelayPoint, FixedModelDelay, MismatchCell,
    MISMATCH_DELAY_RATIOS, MISMATCH_GAINS,
};
use crate::analysis::step::{step_response, StepInfo, StepResponse, DEFAULT_STEP_H};
use crate::analysis::timing::{
    mode_stability, processing_name, single_worker_delay_margin, Timing,
};
use crate::analysis::zoom_kp::{zoom_kp_table, PixelToAngle, ZoomKpTable};
use crate::model::{short, LinearLaw};
use crate::scenario::{AxisName, LatencySource, PixelToAngleKind, ProcessingKind, Scenario};
use serde::Serialize;

/// A gain crossover as reported.
#[derive(Debug, Clone, Serialize)]
pub struct GainCrossoverOut {
    /// rad/s.
    pub w_rad_s: f64,
    /// deg.
    pub phase_margin_deg: f64,
    /// Extra delay that destabilises through this crossover, s.
    pub delay_margin_s: f64,
}

/// A phase crossover as reported.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseCrossoverOut {
    /// rad/s.
    pub w_rad_s: f64,
    /// dB.
    pub gain_margin_db: f64,
}

/// Margins of the Pade-approximated loop at one delay.
#[derive(Debug, Clone, Serialize)]
pub struct PadePoint {
    /// Order.
    pub order: usize,
    /// dB, `None` = infinite.
    pub gain_margin_db: Option<f64>,
    /// deg, `None` = infinite.
    pub phase_margin_deg: Option<f64>,
    /// rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Closed-loop poles all in the left half plane.
    pub stable: bool,
    /// Frequency up to which the approximant's phase error is below 1 deg, rad/s.
    pub phase_error_1deg_rad_s: Option<f64>,
}

/// Step metrics as reported (python-control `step_info` names).
#[derive(Debug, Clone, Serialize)]
pub struct StepOut {
    /// s.
    pub rise_time_s: f64,
    /// s, `None` if not settled within the horizon.
    pub settling_time_s: Option<f64>,
    /// Percent of the final value.
    pub overshoot_pct: f64,
    /// Largest |y|.
    pub peak: f64,
    /// s.
    pub peak_time_s: f64,
    /// Closed-loop DC gain (unit step).
    pub final_value: f64,
}

impl From<StepInfo> for StepOut {
    fn from(s: StepInfo) -> Self {
        Self {
            rise_time_s: s.rise_time,
            settling_time_s: s.settling_time,
            overshoot_pct: s.overshoot,
            peak: s.peak,
            peak_time_s: s.peak_time,
            final_value: s.steady_state_value,
        }
    }
}

/// Everything at one delay.
#[derive(Debug, Clone, Serialize)]
pub struct DelayPoint {
    /// s.
    pub delay_s: f64,
    /// Exact-delay gain margin, dB (`None` = infinite).
    pub gain_margin_db: Option<f64>,
    /// Exact-delay phase margin, deg (`None` = infinite).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of the reported gain margin, rad/s.
    pub phase_crossover_rad_s: Option<f64>,
    /// Frequency of the reported phase margin, rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// Extra delay tolerated, s (`None` = any).
    pub delay_margin_s: Option<f64>,
    /// Exact-delay closed-loop stability (continuous time).
    pub stable: bool,
    /// Stability of the sampled loop at the camera frame rate for the scenario's processing
    /// mode (`None` if not computable).
    pub sampled_stable: Option<bool>,
    /// Spectral radius of the sampled loop (per processed frame).
    pub sampled_spectral_radius: Option<f64>,
    /// Continuous jitter margin (Kao-Lincoln) at this delay, s: any time-varying extra delay
    /// in `[0, J]` keeps the loop stable. `None` where the loop is unstable at this delay.
    pub jitter_margin_s: Option<f64>,
    /// Sampled-data jitter margin at this delay, s ([`crate::analysis::sampled_jitter`]: every frame
    /// processed, the hold and the frame period included). `None` where the sampled loop is
    /// unstable at this delay, or for a single worker (not covered; see the notes).
    pub sampled_jitter_margin_s: Option<f64>,
    /// All gain crossovers.
    pub gain_crossovers: Vec<GainCrossoverOut>,
    /// The first phase crossovers (at most 10; a delay makes infinitely many).
    pub phase_crossovers: Vec<PhaseCrossoverOut>,
    /// The Pade loop at this delay (`None`: its approximant is not representable in floating
    /// point at this delay and order; a note says so).
    pub pade: Option<PadePoint>,
    /// Exact-delay unit-step metrics (stable loops only).
    pub step: Option<StepOut>,
}

/// The analysis of one axis.
#[derive(Debug, Clone, Serialize)]
pub struct AnalysisReport {
    /// Scenario name.
    pub scenario: String,
    /// Axis (`vergence`: a vergence head's vergence loop).
    pub axis: &'static str,
    /// The camera analysed, for a head with two (`left`, `right`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<&'static str>,
    /// Outer law (`look_at` for zoom).
    pub law: &'static str,
    /// Outer proportional gain.
    pub kp: f64,
    /// Outer integral gain, 1/s (pi law only).
    pub ki_per_s: Option<f64>,
    /// Factor on the measured error (pixel-to-angle at the analysed zoom).
    pub error_scale: f64,
    /// Delay-free open loop `G0 = Cf Gcl`, descending coefficients.
    pub open_loop_num: Vec<f64>,
    /// Denominator, descending coefficients.
    pub open_loop_den: Vec<f64>,
    /// Camera frame period, s.
    pub frame_period_s: f64,
    /// Largest total delay for continuous-time stability (exact delay), s; `None` = any.
    pub delay_margin_s: Option<f64>,
    /// Gain crossover that sets it, rad/s.
    pub delay_margin_w_rad_s: Option<f64>,
    /// Pade order used.
    pub pade_order: usize,
    /// Critical delay of the Pade-approximated loop, s.
    pub pade_critical_delay_s: Option<f64>,
    /// Processing mode of the scenario (`single_worker` or `pipelined`): what
    /// `sampled_delay_margin_s` and `points[].sampled_*` assume.
    pub processing: &'static str,
    /// Physics step of the scenario, s (the single-worker analysis follows its timing).
    pub dt_s: f64,
    /// Smallest total delay at which the sampled loop at the frame rate is unstable, for the
    /// scenario's processing mode, s.
    pub sampled_delay_margin_s: Option<f64>,
    /// The same with every frame processed (`pipelined`), whatever the scenario's mode, s.
    pub pipelined_sampled_delay_margin_s: Option<f64>,
    /// The scenario's own (nominal) delay: fixed value, or the median of its distribution, s.
    pub scenario_delay_s: Option<f64>,
    /// Continuous jitter margin at `scenario_delay_s`, s (`None`: unstable there, or no
    /// nominal delay).
    pub jitter_margin_s: Option<f64>,
    /// Sampled-data jitter margin at `scenario_delay_s`, s (pipelined processing only).
    pub sampled_jitter_margin_s: Option<f64>,
    /// What a random latency implies (random latency kinds, or `latency` given).
    pub random_latency: Option<RandomLatencyReport>,
    /// One entry per delay.
    pub points: Vec<DelayPoint>,
    /// Margins over zoom x kp at the first delay (pan and tilt only).
    pub zoom_kp: Option<ZoomKpTableOut>,
    /// Remarks: infinite margins, assumptions, what the figures ignore.
    pub notes: Vec<String>,
    /// Step responses behind `points[].step` (not serialised; for plots and CSV).
    #[serde(skip)]
    pub steps: Vec<StepResponse>,
    /// Exact-delay margins behind `points` (not serialised; for plots).
    #[serde(skip)]
    pub margins: Vec<AllMargins>,
    /// The model analysed.
    #[serde(skip)]
    pub model: Option<LoopModel>,
    /// Law `smith`: the loop with its model delay fixed, and the mismatch region.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smith: Option<SmithReport>,
    /// `[outer.predictor]` of the scenario, when one is active.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predictor: Option<crate::control::PredictorSpec>,
}

/// The Smith predictor's own section of `avsim analyze`.
#[derive(Debug, Clone, Serialize)]
pub struct SmithReport {
    /// `[outer.params] model_gain_factor`.
    pub model_gain_factor: f64,
    /// `[outer.params] assumed_delay_s` (`None`: each measurement's own dead-time).
    pub assumed_delay_s: Option<f64>,
    /// The loop with the model delay fixed at `assumed_delay_s` (or, without one, at the
    /// first analysed delay), and plant delays around it.
    pub fixed_model_delay: FixedModelDelay,
    /// `fixed_model_delay` at each analysed delay.
    pub points: Vec<FixedDelayPoint>,
    /// Plant delay of the mismatch region, s (the first analysed delay).
    pub mismatch_delay_s: f64,
    /// Stability over model gain factor x model delay / plant delay at `mismatch_delay_s`.
    pub mismatch: Vec<MismatchCell>,
}

/// Serialisable zoom x kp table.
#[derive(Debug, Clone, Serialize)]
pub struct ZoomKpTableOut {
    /// Delay, s.
    pub delay_s: f64,
    /// Rows.
    pub rows: Vec<ZoomKpRowOut>,
}

/// One zoom x kp cell.
#[derive(Debug, Clone, Serialize)]
pub struct ZoomKpRowOut {
    /// Zoom factor.
    pub zoom: f64,
    /// Outer gain.
    pub kp: f64,
    /// Factor on the measured error.
    pub error_scale: f64,
    /// dB.
    pub gain_margin_db: Option<f64>,
    /// deg.
    pub phase_margin_deg: Option<f64>,
    /// Extra delay tolerated, s.
    pub delay_margin_s: Option<f64>,
    /// Largest total delay, s.
    pub critical_delay_s: Option<f64>,
    /// Stable at the delay.
    pub stable: bool,
}

fn table_out(t: &ZoomKpTable) -> ZoomKpTableOut {
    ZoomKpTableOut {
        delay_s: t.tau,
        rows: t
            .rows
            .iter()
            .map(|r| ZoomKpRowOut {
                zoom: r.zoom,
                kp: r.kp,
                error_scale: r.error_scale,
                gain_margin_db: r.gain_margin_db,
                phase_margin_deg: r.phase_margin_deg,
                delay_margin_s: r.delay_margin_s.is_finite().then_some(r.delay_margin_s),
                critical_delay_s: r.critical_delay_s,
                stable: r.stable,
            })
            .collect(),
    }
}

/// The scenario's nominal delay: the fixed value, or the median of its distribution (a
/// trace's median value); `None` for a measured latency.
pub fn scenario_nominal_delay(sc: &Scenario) -> Option<f64> {
    scenario_distribution(sc).map(|d| d.quantile(0.5))
}

/// The scenario's latency as a distribution (`None` for a measured latency).
pub fn scenario_distribution(sc: &Scenario) -> Option<LatencyDistribution> {
    Some(match &sc.latency.source {
        LatencySource::Fixed { tau_s } => LatencyDistribution::Fixed(*tau_s),
        LatencySource::Lognormal { median_s, sigma } => LatencyDistribution::Lognormal {
            median_s: *median_s,
            sigma: *sigma,
        },
        LatencySource::Uniform { min_s, max_s } => LatencyDistribution::Uniform {
            min_s: *min_s,
            max_s: *max_s,
        },
        LatencySource::Trace { values_s, .. } if !values_s.is_empty() => {
            LatencyDistribution::Samples(values_s.clone())
        }
        LatencySource::Trace { .. } | LatencySource::Measured => return None,
    })
}

fn opt(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Analyses one axis of a scenario (the request checked first, [`AnalyzeRequest`]).
pub fn analyze(sc: &Scenario, opts: &AnalyzeOptions) -> Result<AnalysisReport> {
    AnalyzeRequest::checked(sc, opts.clone())
        .map_err(|e| e.error)?
        .run()
}

impl AnalyzeRequest<'_> {
    /// Analyses the request's axis at its delays.
    pub fn run(&self) -> Result<AnalysisReport> {
        run(self)
    }
}

fn run(req: &AnalyzeRequest) -> Result<AnalysisReport> {
    let (sc, opts, delays) = (req.scenario, &req.options, &req.delays);
    let model = sc.loop_model(opts.axis)?;
    let label = req.head_loop.as_ref();
    let mut notes: Vec<String> = label.iter().flat_map(|l| l.notes.iter().cloned()).collect();
    notes.extend(req.delay_note.iter().cloned());
    if let LinearLaw::Smith {
        assumed_delay_s, ..
    } = model.outer
    {
        crate::analysis::smith::check_analysis_size(
            &model,
            assumed_delay_s.unwrap_or(delays[0]),
            delays[0],
        )?;
    }
    let dt = sc.dt_s;
    let processing = sc.latency.processing;
    let g0 = model.open_loop()?;
    let t_frame = sc.camera.frame_period_s();
    let crit = all_margins(&g0, 0.0)?;
    let delay_margin = opt(crit.delay_margin_s);
    let pade_crit = pade_critical_delay(&g0, opts.pade_order)?;
    let (pipelined, sampled) = sampled_margins(sc, &model, &crit, &mut notes)?;
    if processing == ProcessingKind::SingleWorker {
        notes.push(format!(
            "latency.processing = single_worker: a frame is processed only when the worker is \
             free, so the loop samples every ceil(tau / T) frames; the sampled figures follow \
             the simulator's timing at dt = {dt} s (pipelined_sampled_delay_margin_s: every \
             frame processed)"
        ));
    }
    notes.push(
        "linear analysis: output, rate, voltage and current limits and anti-windup are ignored"
            .into(),
    );

    let (points, steps, margins) =
        delay_points(sc, &model, &g0, opts.pade_order, delays, &mut notes)?;

    let zoom_kp = zoom_kp_section(sc, &model, opts.axis, delays[0], &mut notes)?;
    let (scenario_delay, jitter_at_scenario, sampled_jitter_at_scenario) =
        scenario_jitter(sc, &model, &g0, opts, &mut notes)?;
    let random_latency = random_section(sc, &model, opts, sampled, &mut notes)?;
    let smith = smith_section(&model, delays, &mut notes)?;
    let predictor = Some(sc.outer.law.predictor).filter(|p| p.is_active());
    if predictor.is_some() {
        notes.push(
            "predictor: the target's angle is estimated from head angle at capture + error, so \
             the predictor and its velocity feedforward act on the reference only: the \
             margins above are those of the law's feedback loop, unchanged by the predictor"
                .into(),
        );
    }
    let (law, kp, ki) = match model.outer {
        LinearLaw::Paper { kp } => ("paper", kp, None),
        LinearLaw::LookAt { kp } => ("look_at", kp, None),
        LinearLaw::Pi { kp, ki_per_s } => ("pi", kp, Some(ki_per_s)),
        LinearLaw::Smith { kp, ki_per_s, .. } => ("smith", kp, Some(ki_per_s)),
    };
    Ok(AnalysisReport {
        scenario: sc.name.clone(),
        axis: label.and_then(|l| l.axis).unwrap_or(opts.axis.as_str()),
        camera: label.and_then(|l| l.camera),
        law,
        kp,
        ki_per_s: ki,
        error_scale: model.error_scale,
        open_loop_num: g0.num.coeffs().iter().rev().copied().collect(),
        open_loop_den: g0.den.coeffs().iter().rev().copied().collect(),
        frame_period_s: t_frame,
        delay_margin_s: delay_margin,
        delay_margin_w_rad_s: crit.delay_margin_w,
        pade_order: opts.pade_order,
        pade_critical_delay_s: pade_crit,
        processing: processing_name(processing),
        dt_s: dt,
        sampled_delay_margin_s: sampled,
        pipelined_sampled_delay_margin_s: pipelined,
        scenario_delay_s: scenario_delay,
        jitter_margin_s: jitter_at_scenario,
        sampled_jitter_margin_s: sampled_jitter_at_scenario,
        random_latency,
        points,
        zoom_kp,
        notes,
        steps,
        margins,
        model: Some(model),
        smith,
        predictor,
    })
}

/// The sampled jitter margin at `tau` for a pipelined loop (`None` for a single worker, an
/// unstable loop, or a loop it does not cover, the reason noted).
fn sampled_jitter(
    model: &LoopModel,
    processing: ProcessingKind,
    t_frame: f64,
    tau: f64,
    notes: &mut Vec<String>,
) -> Result<Option<f64>> {
    if processing != ProcessingKind::Pipelined {
        return Ok(None);
    }
    match sampled_jitter_margin(model, t_frame, tau) {
        Ok(j) => Ok(j.map(|j| j.j_s)),
        Err(AnalysisError::InvalidInput(msg)) => {
            notes.push(format!(
                "delay {tau} s: sampled jitter margin not computed: {msg}"
            ));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// Everything at one delay: the exact-delay margins, the sampled and jitter figures, the
/// Pade loop and the step response (each figure that cannot be computed `None`, noted).
fn delay_point(
    sc: &Scenario,
    model: &LoopModel,
    g0: &crate::analysis::tf::Tf,
    pade_order: usize,
    tau: f64,
    notes: &mut Vec<String>,
) -> Result<(DelayPoint, Option<StepResponse>, AllMargins)> {
    let (processing, t_frame, dt) = (sc.latency.processing, sc.camera.frame_period_s(), sc.dt_s);
    let d = short(tau);
    let m = all_margins(g0, tau)?;
    let ss = mode_stability(model, processing, t_frame, dt, tau).ok();
    let jm = match jitter_margin(g0, tau) {
        Ok(j) => j.and_then(|j| opt(j.j_s)),
        Err(AnalysisError::InvalidInput(msg)) => {
            notes.push(format!("delay {d} s: jitter margin not computed: {msg}"));
            None
        }
        Err(e) => return Err(e),
    };
    let sjm = sampled_jitter(model, processing, t_frame, tau, notes)?;
    let mut response = None;
    let step = if m.stable {
        match step_response(model, tau, sc.duration_s, DEFAULT_STEP_H) {
            Ok(r) => {
                let info = r.info().ok().map(StepOut::from);
                response = Some(r);
                info
            }
            Err(AnalysisError::InvalidInput(msg)) => {
                notes.push(format!("delay {d} s: step response not computed: {msg}"));
                None
            }
            Err(e) => return Err(e),
        }
    } else {
        None
    };
    if m.gain_margin.is_none() {
        notes.push(format!(
            "delay {d} s: gain margin = null (infinite): the phase never reaches -180 deg{}",
            range_note(g0, tau)
        ));
    }
    if m.phase_margin_deg.is_none() {
        notes.push(format!(
            "delay {d} s: phase margin = null (infinite): |L| never crosses 1"
        ));
    }
    let pade = pade_point(g0, tau, pade_order, notes)?;
    let point = DelayPoint {
        delay_s: tau,
        gain_margin_db: m.gain_margin_db(),
        phase_margin_deg: m.phase_margin_deg,
        phase_crossover_rad_s: m.phase_crossover_w,
        gain_crossover_rad_s: m.gain_crossover_w,
        delay_margin_s: opt(m.delay_margin_s),
        stable: m.stable,
        sampled_stable: ss.map(|s| s.stable),
        sampled_spectral_radius: ss.map(|s| s.spectral_radius),
        jitter_margin_s: jm,
        sampled_jitter_margin_s: sjm,
        gain_crossovers: m
            .gain_crossovers
            .iter()
            .map(|g| GainCrossoverOut {
                w_rad_s: g.w,
                phase_margin_deg: g.phase_margin_deg,
                delay_margin_s: g.delay_margin_s,
            })
            .collect(),
        phase_crossovers: m
            .phase_crossovers
            .iter()
            .take(10)
            .map(|p| PhaseCrossoverOut {
                w_rad_s: p.w,
                gain_margin_db: p.gain_margin_db,
            })
            .collect(),
        pade,
        step,
    };
    Ok((point, response, m))
}

/// For a note on a missing phase crossover: where the search stopped, when it stopped
/// short of `1/tau` because `|G0(jw)|` is not representable beyond (a negligible delay).
fn range_note(g0: &crate::analysis::tf::Tf, tau: f64) -> String {
    match crate::analysis::freq::LoopFreq::new(g0, tau) {
        Ok(f) if f.range_clipped() => format!(
            " up to {:.3e} rad/s, where the search stops: beyond it |G0(jw)| is not \
             representable in floating point, and the delay's phase lag there is {:.3e} deg",
            f.default_range().1,
            (f.default_range().1 * tau).to_degrees()
        ),
        _ => String::new(),
    }
}

/// The Pade loop's margins at `tau`; `None` with a note where the approximant's
/// coefficients `c_k tau^k` are not representable in floating point (a delay far from the
/// loop's time scale at a high order), or its margins cannot be computed.
fn pade_point(
    g0: &crate::analysis::tf::Tf,
    tau: f64,
    order: usize,
    notes: &mut Vec<String>,
) -> Result<Option<PadePoint>> {
    let why = if !crate::analysis::pade::representable(tau, order) {
        "its coefficients c_k tau^k are not representable in floating point".to_string()
    } else {
        let lp = g0.series(&pade(tau, order)?);
        match all_margins(&lp, 0.0) {
            Ok(pm) => {
                return Ok(Some(PadePoint {
                    order,
                    gain_margin_db: pm.gain_margin_db(),
                    phase_margin_deg: pm.phase_margin_deg,
                    phase_crossover_rad_s: pm.phase_crossover_w,
                    gain_crossover_rad_s: pm.gain_crossover_w,
                    stable: pm.stable,
                    phase_error_1deg_rad_s: pade_accurate_bandwidth(tau, order, 1.0)
                        .ok()
                        .and_then(opt),
                }))
            }
            Err(e @ AnalysisError::Numerical(_)) => e.to_string(),
            Err(e) => return Err(e),
        }
    };
    notes.push(format!(
        "delay {} s: pade = null: the order-{order} Pade approximant at this delay is not \
         usable ({why})",
        short(tau)
    ));
    Ok(None)
}

/// Law `smith`: the loop with its model delay fixed, and the mismatch region (`None` for
/// other laws). Where its frequency search breaks down numerically (a model delay far from
/// the loop's time scale) the section is `None` with a note naming the model delay.
fn smith_section(
    model: &LoopModel,
    delays: &[f64],
    notes: &mut Vec<String>,
) -> Result<Option<SmithReport>> {
    let LinearLaw::Smith {
        model_gain_factor,
        assumed_delay_s,
        ..
    } = model.outer
    else {
        return Ok(None);
    };
    notes.push(match assumed_delay_s {
        None => format!(
            "law smith: the model delay follows each measurement's dead-time, so the \
             margins above are of 1 + k C Gcl + (s_e - k) C Gcl e^{{-s tau}} (k = \
             {model_gain_factor}); a matched model (k = s_e) has no delay in its \
             characteristic equation; smith.fixed_model_delay holds the model delay \
             at {} s while the plant's varies",
            short(delays[0])
        ),
        Some(d) => format!(
            "law smith with assumed_delay_s = {d} s: the margins above assume a model \
             delay equal to each analysed delay; with the model delay fixed at {d} s \
             see smith.points and smith.fixed_model_delay.stable_interval_s",
            d = short(d)
        ),
    });
    let tau_m = assumed_delay_s.unwrap_or(delays[0]);
    let section = fixed_model_delay(model, tau_m).and_then(|fd| {
        let mismatch = mismatch_region(model, delays[0], &MISMATCH_GAINS, &MISMATCH_DELAY_RATIOS)?;
        Ok(SmithReport {
            model_gain_factor,
            assumed_delay_s,
            points: delays.iter().map(|&d| fd.at(d)).collect(),
            fixed_model_delay: fd,
            mismatch_delay_s: delays[0],
            mismatch,
        })
    });
    match section {
        Ok(r) => Ok(Some(r)),
        Err(e @ AnalysisError::Numerical(_)) => {
            let key = if assumed_delay_s.is_some() {
                "outer.params.assumed_delay_s"
            } else {
                "the first analysed delay"
            };
            notes.push(format!(
                "smith = null: the fixed-model-delay section at model delay {} s ({key}) is \
                 not computable: {e}",
                short(tau_m)
            ));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// The sampled-data limits: every frame processed, and for the scenario's processing mode
/// (`None` where not computed or not reached in the scanned range, the reason noted, after
/// the note on a continuous delay margin `crit` without one).
fn sampled_margins(
    sc: &Scenario,
    model: &LoopModel,
    crit: &AllMargins,
    notes: &mut Vec<String>,
) -> Result<(Option<f64>, Option<f64>)> {
    let (processing, t_frame, dt) = (sc.latency.processing, sc.camera.frame_period_s(), sc.dt_s);
    let pipelined = match sampled_delay_margin(model, t_frame) {
        Ok(v) => v,
        Err(AnalysisError::InvalidInput(m)) => {
            notes.push(format!("sampled delay margin not computed: {m}"));
            None
        }
        Err(e) => return Err(e),
    };
    let sampled = match processing {
        ProcessingKind::Pipelined => pipelined,
        ProcessingKind::SingleWorker => {
            match single_worker_delay_margin(model, t_frame, Timing::Engine { dt }) {
                Ok(v) => v,
                Err(AnalysisError::InvalidInput(m)) => {
                    notes.push(format!(
                        "single-worker sampled delay margin not computed: {m}"
                    ));
                    None
                }
                Err(e) => return Err(e),
            }
        }
    };
    if !crit.delay_margin_s.is_finite() {
        notes.push(if crit.stable {
            "delay_margin_s = null: no gain crossover, the loop is stable for any delay".into()
        } else {
            "delay_margin_s = null: unstable without delay".into()
        });
    }
    if sampled.is_none() && !matches!(model.outer, LinearLaw::Smith { .. }) {
        // both processing modes scan the same range
        let scanned = crate::analysis::sampled::sampled_scan_limit(model, t_frame)?;
        notes.push(format!(
            "sampled_delay_margin_s = null: the sampled loop stays stable for every delay up \
             to {scanned:.3} s (the scanned range)"
        ));
    }
    Ok((pipelined, sampled))
}

/// The zoom x kp margin table at the first delay (pan and tilt only).
fn zoom_kp_section(
    sc: &Scenario,
    model: &LoopModel,
    axis: AxisName,
    delay: f64,
    notes: &mut Vec<String>,
) -> Result<Option<ZoomKpTableOut>> {
    Ok(match axis {
        AxisName::Zoom => None,
        _ => {
            let z = &sc.axes.zoom;
            let n = 8;
            let zooms: Vec<f64> = if z.max > z.min {
                crate::analysis::freq::logspace(z.min, z.max, n)
            } else {
                vec![z.min]
            };
            let kp = model.outer.kp();
            let kps: Vec<f64> = [0.5, 1.0, 1.5, 2.0].iter().map(|f| f * kp).collect();
            let mode = match sc.outer.pixel_to_angle {
                PixelToAngleKind::CurrentFocal => PixelToAngle::CurrentFocal,
                PixelToAngleKind::Calibrated => PixelToAngle::CalibratedAt {
                    z_cal: sc.outer.calibration_zoom,
                },
            };
            let t = zoom_kp_table(model, delay, &zooms, &kps, mode)?;
            notes.extend(t.notes.iter().cloned());
            Some(table_out(&t))
        }
    })
}

/// What a random latency implies (random latency kinds, or a latency given), against the
/// sampled limit `sampled`.
fn random_section(
    sc: &Scenario,
    model: &LoopModel,
    opts: &AnalyzeOptions,
    sampled: Option<f64>,
    notes: &mut Vec<String>,
) -> Result<Option<RandomLatencyReport>> {
    let (processing, t_frame, dt) = (sc.latency.processing, sc.camera.frame_period_s(), sc.dt_s);
    let dist = match &opts.latency {
        Some((d, src)) => Some((d.clone(), src.clone())),
        None => match (&sc.latency.source, scenario_distribution(sc)) {
            (LatencySource::Fixed { .. }, _) | (_, None) => None,
            (_, Some(d)) => Some((d, "scenario".to_string())),
        },
    };
    if matches!(sc.latency.source, LatencySource::Measured) && opts.latency.is_none() {
        notes.push(
            "latency.kind = measured: give a run's frames.csv (latency file) for the random-latency \
             analysis"
                .into(),
        );
    }
    let is_smith = matches!(model.outer, LinearLaw::Smith { .. });
    Ok(match dist {
        Some(_) if is_smith => {
            notes.push(
                "law smith: the random-latency (mean-square) analysis is not computed: it \
                 is built on the sampled loop, which does not cover a controller holding a \
                 model delay"
                    .into(),
            );
            None
        }
        Some((d, src)) => Some(random_latency_report(
            model, processing, t_frame, dt, &d, src, sampled,
        )?),
        None => None,
    })
}

/// The scenario's nominal delay (or the given latency's median) with the continuous and
/// sampled jitter margins there.
fn scenario_jitter(
    sc: &Scenario,
    model: &LoopModel,
    g0: &crate::analysis::tf::Tf,
    opts: &AnalyzeOptions,
    notes: &mut Vec<String>,
) -> Result<(Option<f64>, Option<f64>, Option<f64>)> {
    let (processing, t_frame) = (sc.latency.processing, sc.camera.frame_period_s());
    let scenario_delay = match &opts.latency {
        Some((d, _)) => Some(d.quantile(0.5)),
        None => scenario_nominal_delay(sc),
    };
    let jitter_at_scenario = match scenario_delay {
        Some(d) if d <= MAX_ANALYSIS_DELAY_S => match jitter_margin(g0, d) {
            Ok(j) => j.and_then(|j| opt(j.j_s)),
            Err(AnalysisError::InvalidInput(_)) => None,
            Err(e) => return Err(e),
        },
        _ => None,
    };
    let sampled_jitter_at_scenario = match scenario_delay {
        Some(d) if d <= MAX_ANALYSIS_DELAY_S => {
            sampled_jitter(model, processing, t_frame, d, &mut Vec::new())?
        }
        _ => None,
    };
    if processing == ProcessingKind::SingleWorker {
        notes.push(
            "sampled_jitter_margin_s = null: it assumes every frame processed (pipelined); a \
             single worker's sampling changes with the delay, so its random delays are \
             covered by the mean-square analysis (random_latency)"
                .into(),
        );
    }
    Ok((
        scenario_delay,
        jitter_at_scenario,
        sampled_jitter_at_scenario,
    ))
}

/// [`delay_point`] at each delay; a numerical failure names the delay.
fn delay_points(
    sc: &Scenario,
    model: &LoopModel,
    g0: &crate::analysis::tf::Tf,
    pade_order: usize,
    delays: &[f64],
    notes: &mut Vec<String>,
) -> Result<(Vec<DelayPoint>, Vec<StepResponse>, Vec<AllMargins>)> {
    let mut points = Vec::new();
    let mut steps = Vec::new();
    let mut margins = Vec::new();
    for &tau in delays {
        let (point, step, m) =
            delay_point(sc, model, g0, pade_order, tau, notes).map_err(|e| match e {
                AnalysisError::Numerical(cause) => AnalysisError::Numerical(Breakdown::AtDelay {
                    tau_s: tau,
                    cause: Box::new(cause),
                }),
                e => e,
            })?;
        points.push(point);
        steps.extend(step);
        margins.push(m);
    }
    Ok((points, steps, margins))
}
