//! `avsim analyze SCENARIO [--axis A] [--camera C] [--delay S]... [--pade-order N]
//! [--latency FILE] [--json] [--out DIR]`

use super::ScenarioArgs;
use crate::failure::Failure;
use sim::analysis::random::LatencyDistribution;
use sim::analysis::AnalysisError;
use sim::analyze::request::{AnalyzeRequest, RequestError, RequestInput};
use sim::analyze::study::AnalysisReport;
use sim::model::short;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Axis to analyse: pan, tilt or zoom; `vergence` for a vergence head's vergence loop.
    #[arg(long, default_value = "pan")]
    pub axis: String,
    /// Camera whose loops to analyse, for a head with two: left or right (default left).
    #[arg(long)]
    pub camera: Option<String>,
    /// Dead time to analyse, s (repeatable); default: the scenario's latency.
    #[arg(long = "delay", value_name = "S", allow_negative_numbers = true)]
    pub delays: Vec<f64>,
    /// Order of the Pade approximant compared with the exact delay (1..=20).
    #[arg(long, default_value_t = 3, allow_negative_numbers = true)]
    pub pade_order: i64,
    /// Latency distribution to analyse (random-latency section): a run's `frames.csv`, or a
    /// file of latencies one per line; default: the scenario's latency distribution.
    #[arg(long, value_name = "FILE")]
    pub latency: Option<PathBuf>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write Bode and step plots, CSV data, the zoom x kp table and analysis.json here.
    #[arg(long, value_parser = super::out_dir_arg)]
    pub out: Option<PathBuf>,
}

/// An analysis error re-worded to name where the value came from, with its kind.
fn failure_msg(e: &AnalysisError, message: String) -> Failure {
    Failure {
        kind: e.kind(),
        error: anyhow::anyhow!(message),
    }
}

/// A refused request, worded with the flag or the file it came from.
fn refused(e: &RequestError, args: &Args, latency_path: Option<&Path>) -> Failure {
    let file = args.scenario.scenario.display();
    let err = &e.error;
    let message = match &e.input {
        RequestInput::Axis | RequestInput::PadeOrder => err.to_string(),
        RequestInput::Camera => format!("--camera: {err}"),
        RequestInput::Delay { value, .. } => format!("--delay {}: {err}", short(*value)),
        RequestInput::Latency => match latency_path {
            Some(path) => format!("--latency {}: {err}", path.display()),
            None => format!("latency: {err}"),
        },
        RequestInput::ScenarioLatency => format!("{file}: latency: {err}; give --delay"),
        RequestInput::ScenarioDelay { .. } => {
            format!("{file}: the scenario's latency ([latency]): {err}; give --delay")
        }
        RequestInput::Scenario => format!("{file}: {err}"),
    };
    failure_msg(err, message)
}

/// Largest `--latency` file read, bytes (checked before reading).
const MAX_LATENCY_FILE_BYTES: u64 = 1 << 30;

/// The values of a `--latency` file (checked as the analysis' input by [`AnalyzeRequest`]).
fn read_latency_file(path: &Path) -> Result<(LatencyDistribution, String), Failure> {
    let bad = |m: String| -> Failure {
        super::InputError(format!("--latency {}: {m}", path.display())).into()
    };
    let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    if meta.len() > MAX_LATENCY_FILE_BYTES {
        return Err(bad(format!(
            "{} bytes, more than the {MAX_LATENCY_FILE_BYTES} read",
            meta.len()
        )));
    }
    let values = sim::latency::read_trace(path).map_err(|e| bad(e.to_string()))?;
    Ok((
        LatencyDistribution::Samples(values),
        path.display().to_string(),
    ))
}

pub fn main(args: Args) -> Result<(), Failure> {
    let pade_order = usize::try_from(args.pade_order).map_err(|_| {
        super::InputError(format!(
            "Pade order must be in 1..=20, got {}",
            args.pade_order
        ))
    })?;
    let latency = match &args.latency {
        Some(path) => Some(read_latency_file(path)?),
        None => None,
    };
    let scenario = args.scenario.load()?;
    let head_loop = sim::analyze::head_loop(&scenario, args.camera.as_deref(), &args.axis)
        .map_err(|e| refused(&e, &args, None))?;
    let req = AnalyzeRequest::new(
        &head_loop.scenario,
        &head_loop.axis,
        args.delays.clone(),
        pade_order,
        latency,
    )
    .map(|req| head_loop.label(req))
    .map_err(|e| refused(&e, &args, args.latency.as_deref()))?;
    let report = req.run().map_err(|e| {
        failure_msg(
            &e,
            format!(
                "{} (axis {}): {e}",
                args.scenario.scenario.display(),
                args.axis
            ),
        )
    })?;
    let mut written = Vec::new();
    if let Some(dir) = &args.out {
        written =
            sim::result_dirs::write_analysis_dir(dir, &report, &scenario, &super::invocation())?;
    }
    if args.json {
        return super::print_json(&report);
    }
    let text = table(&report, &written);
    super::finish_output(std::io::stdout().lock().write_all(text.as_bytes()))
}

fn o(v: Option<f64>, prec: usize) -> String {
    v.map_or("inf".to_string(), |v| format!("{v:.prec$}"))
}

/// A jitter margin to 4 places, or `none` where there is none (an unstable loop).
fn jitter(v: Option<f64>, none: &str) -> String {
    v.map_or(none.to_string(), |j| format!("{j:.4}"))
}

/// The allmargin-like table.
fn table(r: &AnalysisReport, written: &[PathBuf]) -> String {
    let mut s = String::new();
    s += &margins_text(r);
    if let Some(rl) = &r.random_latency {
        s += &random_latency_text(rl);
    }
    s += &points_text(r);
    if let Some(sm) = &r.smith {
        s += &smith_table(sm);
    }
    if let Some(p) = &r.predictor {
        s += &format!(
            "predictor: {} (horizon {}), outside the feedback loop\n",
            serde_json::to_string(&p.kind).unwrap_or_default(),
            match p.horizon {
                sim::control::Horizon::Latency => "each measurement's latency".to_string(),
                sim::control::Horizon::Fixed(h) => format!("{h} s"),
            }
        );
    }
    for n in &r.notes {
        s += &format!("note: {n}\n");
    }
    for w in written {
        s += &format!("wrote {}\n", w.display());
    }
    s
}

/// The table's head: the loop, its delay margins (continuous, Pade, sampled) and the jitter
/// margins at the scenario's delay.
fn margins_text(r: &AnalysisReport) -> String {
    let mut s = String::new();
    let gain = match r.ki_per_s {
        Some(ki) => format!("kp {} ki {} 1/s", r.kp, ki),
        None => format!("kp {}", r.kp),
    };
    let camera = r.camera.map_or(String::new(), |c| format!("  camera {c}"));
    s += &format!(
        "scenario {}{camera}  axis {}  law {} ({gain}, error scale {})\n",
        r.scenario, r.axis, r.law, r.error_scale
    );
    s += &format!(
        "open loop G0(s) = [{}] / [{}]  (descending powers), L(s) = G0(s) e^(-s tau)\n",
        join(&r.open_loop_num),
        join(&r.open_loop_den)
    );
    s += &format!(
        "delay margin (exact delay, continuous)   {} s{}\n",
        o(r.delay_margin_s, 4),
        r.delay_margin_w_rad_s
            .map_or(String::new(), |w| format!("  at w_gc {w:.4} rad/s"))
    );
    s += &format!(
        "critical delay, Pade order {:<2}           {} s\n",
        r.pade_order,
        o(r.pade_critical_delay_s, 4)
    );
    s += &format!(
        "delay margin, sampled at {:.1} fps        {} s  ({})\n",
        1.0 / r.frame_period_s,
        o(r.sampled_delay_margin_s, 4),
        r.processing
    );
    if r.processing != "pipelined" {
        s += &format!(
            "  (every frame processed, pipelined      {} s)\n",
            o(r.pipelined_sampled_delay_margin_s, 4)
        );
    }
    if let Some(d) = r.scenario_delay_s {
        s += &format!(
            "jitter margin at {d:.4} s (continuous)    {} s\n",
            jitter(r.jitter_margin_s, "- (unstable)")
        );
        if r.processing == "pipelined" {
            s += &format!(
                "jitter margin at {d:.4} s (sampled)       {} s\n",
                jitter(r.sampled_jitter_margin_s, "- (unstable)")
            );
        }
    }
    s
}

/// The random latency's quantiles, its share above the sampled limit, the jitter margin at
/// its median and the mean-square stability verdict.
fn random_latency_text(rl: &sim::analysis::random::RandomLatencyReport) -> String {
    let mut s = String::new();
    s += &format!(
        "latency ({}, {}): p50 {:.4} s, p90 {:.4} s, p99 {:.4} s{}\n",
        rl.kind,
        rl.source,
        rl.p50_s,
        rl.p90_s,
        rl.p99_s,
        rl.max_s
            .map_or(String::new(), |m| format!(", max {m:.4} s"))
    );
    if let (Some(l), Some(f)) = (rl.limit_s, rl.fraction_above_limit) {
        s += &format!(
            "  against the sampled limit {l:.4} s: {:.3} % of frames above it\n",
            100.0 * f
        );
    }
    s += &format!(
        "  jitter margin at the median {} s, jitter p50 -> p99 {:.4} s\n",
        o(rl.jitter_margin_at_median_s, 4),
        rl.jitter_p50_to_p99_s
    );
    match &rl.mean_square {
        Some(ms) => {
            s += &format!(
                "  mean-square stability with i.i.d. delays: {} (spectral radius {:.6} per processed frame, {} bins of {} s)\n",
                if ms.stable { "stable" } else { "UNSTABLE" },
                ms.spectral_radius,
                ms.bins,
                ms.grid_s
            );
        }
        None => s += "  mean-square stability: not computed (see notes)\n",
    }
    for n in &rl.notes {
        s += &format!("  note: {n}\n");
    }
    s
}

/// The margins at each delay of the grid, then the step metrics of the points that have one.
fn points_text(r: &AnalysisReport) -> String {
    let mut s = String::new();
    s += "\n";
    s += "  delay s    GM dB  w_pc rad/s   PM deg  w_gc rad/s     DM s  stable  sampled  Pade GM dB  Pade PM deg  jitter s  sampled jitter s\n";
    for p in &r.points {
        s += &format!(
            "{:>9.4} {:>8} {:>11} {:>8} {:>11} {:>8} {:>7} {:>8} {:>11} {:>12} {:>9} {:>17}\n",
            p.delay_s,
            o(p.gain_margin_db, 2),
            o(p.phase_crossover_rad_s, 4),
            o(p.phase_margin_deg, 2),
            o(p.gain_crossover_rad_s, 4),
            o(p.delay_margin_s, 4),
            if p.stable { "yes" } else { "NO" },
            p.sampled_stable
                .map_or("-", |b| if b { "yes" } else { "NO" }),
            o(p.pade.as_ref().and_then(|q| q.gain_margin_db), 2),
            o(p.pade.as_ref().and_then(|q| q.phase_margin_deg), 2),
            jitter(p.jitter_margin_s, "-"),
            jitter(p.sampled_jitter_margin_s, "-"),
        );
    }
    for p in &r.points {
        if let Some(st) = &p.step {
            s += &format!(
                "step, tau {} s: overshoot {:.2} %, settling (2 %) {} s, rise {:.3} s, peak {:.4} at {:.3} s\n",
                p.delay_s,
                st.overshoot_pct,
                o(st.settling_time_s, 3),
                st.rise_time_s,
                st.peak,
                st.peak_time_s
            );
        }
    }
    s
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|&c| {
            if c == 0.0 || c.abs() >= 0.01 {
                format!("{c:.6}")
            } else {
                format!("{c:.4e}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The Smith predictor's fixed-model-delay lines and its mismatch region.
fn smith_table(sm: &sim::analyze::study::SmithReport) -> String {
    let fd = &sm.fixed_model_delay;
    let mut s = format!(
        "smith: model gain factor {}, model delay {} s ({})\n",
        sm.model_gain_factor,
        fd.model_delay_s,
        if sm.assumed_delay_s.is_some() {
            "assumed_delay_s"
        } else {
            "fixed at the first delay for this section; the law uses each measurement's own"
        }
    );
    match fd.stable_interval_s {
        Some((lo, hi)) => {
            s += &format!(
                "  plant delays kept stable with the model delay fixed: ({lo:.4}, {}) s\n",
                hi.map_or("inf".to_string(), |h| format!("{h:.4}"))
            )
        }
        None => s += "  unstable with the plant delay equal to the model delay\n",
    }
    for p in &sm.points {
        s += &format!(
            "  delay {:.4} s: {}  PM {} deg  DM {} s\n",
            p.delay_s,
            if p.stable { "stable" } else { "unstable" },
            o(p.phase_margin_deg, 2),
            o(p.delay_margin_s, 4)
        );
    }
    s += &format!(
        "  mismatch region at plant delay {} s (rows: model gain factor, columns: model delay / plant delay; + stable, x unstable)\n",
        sm.mismatch_delay_s
    );
    let mut ratios: Vec<f64> = sm.mismatch.iter().map(|c| c.delay_ratio).collect();
    ratios.dedup();
    ratios.truncate(
        sm.mismatch
            .iter()
            .filter(|c| c.model_gain_factor == sm.mismatch[0].model_gain_factor)
            .count(),
    );
    s += "     k \\ ratio";
    for r in &ratios {
        s += &format!(" {r:>5}");
    }
    s += "\n";
    for row in sm.mismatch.chunks(ratios.len().max(1)) {
        s += &format!("  {:>11}", row[0].model_gain_factor);
        for c in row {
            s += &format!(" {:>5}", if c.stable { "+" } else { "x" });
        }
        s += "\n";
    }
    s
}
