//! `avsim analyze SCENARIO [--axis A] [--delay S]... [--pade-order N] [--json] [--out DIR]`

use super::ScenarioArgs;
use crate::Failure;
use sim::analysis::report::{analyze, AnalysisReport, AnalyzeOptions};
use sim::analysis::AnalysisError;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Axis to analyse: pan, tilt or zoom.
    #[arg(long, default_value = "pan")]
    pub axis: String,
    /// Dead time to analyse, s (repeatable); default: the scenario's latency.
    #[arg(long = "delay", value_name = "S", allow_negative_numbers = true)]
    pub delays: Vec<f64>,
    /// Order of the Pade approximant compared with the exact delay (1..=20).
    #[arg(long, default_value_t = 3, allow_negative_numbers = true)]
    pub pade_order: i64,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write Bode and step plots, CSV data, the zoom x kp table and analysis.json here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Analysis errors caused by the input exit with 2, numerical failures with 1.
fn failure(e: AnalysisError) -> Failure {
    Failure {
        code: if e.is_input_error() { 2 } else { 1 },
        error: e.into(),
    }
}

pub fn main(args: Args) -> Result<(), Failure> {
    let axis = sim::analysis::parse_axis(&args.axis).map_err(failure)?;
    let pade_order = usize::try_from(args.pade_order).map_err(|_| {
        super::InputError(format!(
            "Pade order must be in 1..=20, got {}",
            args.pade_order
        ))
    })?;
    sim::analysis::pade::check_order(pade_order).map_err(failure)?;
    for &d in &args.delays {
        sim::analysis::error::check_delay(d).map_err(failure)?;
    }
    let scenario = args.scenario.load()?;
    let opts = AnalyzeOptions {
        axis,
        delays: args.delays.clone(),
        pade_order,
    };
    let report = analyze(&scenario, &opts).map_err(failure)?;
    let mut written = Vec::new();
    if let Some(dir) = &args.out {
        let (files, figures) = sim::analysis::files::write_outputs_with_figures(&report, dir)?;
        written = files;
        written.push(sim::report::analyze::write(
            dir,
            &report,
            &scenario,
            &figures,
            &super::invocation(),
        )?);
    }
    let text = if args.json {
        serde_json::to_string_pretty(&report)? + "\n"
    } else {
        table(&report, &written)
    };
    super::finish_output(std::io::stdout().lock().write_all(text.as_bytes()))
}

fn o(v: Option<f64>, prec: usize) -> String {
    v.map_or("inf".to_string(), |v| format!("{v:.prec$}"))
}

/// The allmargin-like table.
fn table(r: &AnalysisReport, written: &[PathBuf]) -> String {
    let mut s = String::new();
    let gain = match r.ki_per_s {
        Some(ki) => format!("kp {} ki {} 1/s", r.kp, ki),
        None => format!("kp {}", r.kp),
    };
    s += &format!(
        "scenario {}  axis {}  law {} ({gain}, error scale {})\n",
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
        "delay margin, sampled at {:.1} fps        {} s\n\n",
        1.0 / r.frame_period_s,
        o(r.sampled_delay_margin_s, 4)
    );
    s += "  delay s    GM dB  w_pc rad/s   PM deg  w_gc rad/s     DM s  stable  sampled  Pade GM dB  Pade PM deg\n";
    for p in &r.points {
        s += &format!(
            "{:>9.4} {:>8} {:>11} {:>8} {:>11} {:>8} {:>7} {:>8} {:>11} {:>12}\n",
            p.delay_s,
            o(p.gain_margin_db, 2),
            o(p.phase_crossover_rad_s, 4),
            o(p.phase_margin_deg, 2),
            o(p.gain_crossover_rad_s, 4),
            o(p.delay_margin_s, 4),
            if p.stable { "yes" } else { "NO" },
            p.sampled_stable
                .map_or("-", |b| if b { "yes" } else { "NO" }),
            o(p.pade.gain_margin_db, 2),
            o(p.pade.phase_margin_deg, 2),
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
    for n in &r.notes {
        s += &format!("note: {n}\n");
    }
    for w in written {
        s += &format!("wrote {}\n", w.display());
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
