//! `avsim sweep SCENARIO... --vary KEY=SPEC... [--critical] --out DIR`

use super::finish_output;
use crate::failure::Failure;
use sim::scenario::{AxisName, ScenarioSource};
use sim::sweep::critical::{CriticalSpec, CriticalStatus};
use sim::sweep::{self, report, SweepSpec, Vary};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario files (TOML); the grid is run for each.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Override a scenario key for every point: `--set axes.pan.kc=0.8`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A varied key: `latency.tau_s=0:1.2:0.05` (inclusive range) or `outer.kp=0.5,1,2`
    /// (list). Several give a grid, the first outermost.
    #[arg(long = "vary", value_name = "KEY=SPEC")]
    pub vary: Vec<String>,
    /// Search the stability boundary in fixed latency (latency.tau_s) by bisection.
    #[arg(long)]
    pub critical: bool,
    /// Bracket width the bisection stops at, s [default: the scenario's dt_s].
    #[arg(
        long,
        value_name = "SECONDS",
        requires = "critical",
        allow_negative_numbers = true
    )]
    pub tol: Option<f64>,
    /// Largest latency scanned when latency.tau_s is not varied, s.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 2.0,
        requires = "critical",
        allow_negative_numbers = true
    )]
    pub critical_max: f64,
    /// Swing growth rate (1/s) above which a run counts as unstable in the boundary search:
    /// 0 is the sign test; use e.g. 0.02 for a moving target.
    #[arg(
        long,
        value_name = "PER_S",
        default_value_t = 0.0,
        requires = "critical",
        allow_negative_numbers = true
    )]
    pub growth_threshold: f64,
    /// Axis whose loop the analysis' delay margins are computed for.
    #[arg(long, default_value = "pan")]
    pub axis: String,
    /// Latency quantiles of the real pipeline: a summary.json from `avsim run` (default: each
    /// scenario run once as given).
    #[arg(long, value_name = "SUMMARY_JSON")]
    pub budget: Option<PathBuf>,
    /// Worker threads, at most 1024 [default: one per core].
    #[arg(long, value_parser = super::threads_arg, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// Output directory (created; sweep.csv, sweep.json and sweep.png in it are replaced).
    #[arg(long, value_parser = super::out_dir_arg, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Print sweep.json on stdout instead of a short report.
    #[arg(long)]
    pub json: bool,
}

pub fn main(args: Args) -> Result<(), Failure> {
    let spec = spec_of(&args)?;
    let result = sweep::run(&spec)?;
    sim::result_dirs::write_sweep_dir(
        &args.out,
        &spec.sources,
        &spec.set,
        &result,
        &super::invocation(),
    )?;
    if args.json {
        return super::print_json(&report::json(&result));
    }
    let mut out = std::io::stdout().lock();
    let mut lines = summary_lines(&result);
    lines.push(format!("wrote           {}", args.out.display()));
    finish_output(writeln!(out, "{}", lines.join("\n")))
}

/// The sweep the arguments ask for: overrides, varied keys and scenario files parsed.
fn spec_of(args: &Args) -> Result<SweepSpec, Failure> {
    let set = args
        .set
        .iter()
        .map(|s| s.parse())
        .collect::<Result<Vec<_>, _>>()?;
    let vary = args
        .vary
        .iter()
        .map(|s| s.parse::<Vary>())
        .collect::<Result<Vec<_>, _>>()?;
    let axis: AxisName = args
        .axis
        .parse()
        .map_err(|e: sim::model::UnknownAxis| super::InputError(format!("--axis: {e}")))?;
    let sources = args
        .scenarios
        .iter()
        .map(|p| ScenarioSource::read(p))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SweepSpec {
        sources,
        set,
        vary,
        critical: args.critical.then_some(CriticalSpec {
            tol_s: args.tol,
            max_s: args.critical_max,
            growth_threshold_per_s: args.growth_threshold,
        }),
        axis,
        threads: args.threads,
        budget_from: args.budget.clone(),
    })
}

/// The short report: the points, each line's margins, jitter limit and boundary, and each
/// file's latency budget.
fn summary_lines(result: &sweep::SweepResult) -> Vec<String> {
    let stable = result
        .points
        .iter()
        .filter(|p| p.outcome.as_ref().is_ok_and(|o| o.stable))
        .count();
    let mut lines = vec![format!(
        "points          {} ({stable} stable)",
        result.points.len()
    )];
    for l in &result.lines {
        let label = l.label(&result.scenarios);
        let s = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4} s"));
        let m = &l.margins;
        lines.push(format!(
            "{label}: margins continuous {}, sampled {} ({}{}) ({} axis)",
            s(m.continuous_delay_margin_s),
            s(m.sampled_delay_margin_s),
            m.processing,
            if m.processing == "pipelined" {
                String::new()
            } else {
                format!("; pipelined {}", s(m.pipelined_sampled_delay_margin_s))
            },
            m.axis
        ));
        if let Some(j) = m.jitter_limit_s {
            lines.push(format!(
                "{label}: jitter limit {j:.4} s (largest median whose 1-99 % range the jitter \
                 margin covers)"
            ));
        }
        if let Some(c) = &l.critical {
            lines.push(match c.status {
                CriticalStatus::Found => format!(
                    "{label}: critical latency {} (bracket {:?} s, tolerance {} s)",
                    s(c.critical_latency_s),
                    c.bracket_s.unwrap_or_default(),
                    c.tolerance_s
                ),
                CriticalStatus::UnstableAtZero => format!("{label}: unstable without latency"),
                CriticalStatus::StableThroughout => {
                    format!("{label}: stable up to {} s", c.scanned_to_s)
                }
            });
        }
    }
    for b in &result.budgets {
        let s = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4} s"));
        lines.push(format!(
            "{}: latency p50 {}, p99 {} against limit {} ({}): margin left p99 {}",
            result.scenarios[b.scenario].name,
            s(b.latency_p50_s),
            s(b.latency_p99_s),
            s(b.limit_s),
            match (b.limit_from, b.limit_processing) {
                (Some(f), Some(p)) => format!("{f}, {p}"),
                (Some(f), None) => f.to_string(),
                _ => "none".to_string(),
            },
            s(b.margin_left_p99_s),
        ));
    }
    lines
}
