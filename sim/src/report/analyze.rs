//! `report.html` of `avsim analyze --out DIR`: the margins (exact delay, Pade, sampled at the
//! frame rate), the table per delay, the step metrics, the zoom x kp table, the Bode plots
//! with the crossovers marked, the step responses, the scenario and the commands.

use super::{
    commands_section, figure_blocks, fmt_opt, key_values, resolved_scenario_section, Block, Cell,
    Invocation, Page, Section, Table,
};
use crate::analyze::study::AnalysisReport;
use crate::plot::Figure;
use crate::scenario::Scenario;
use crate::SimError;
use std::path::{Path, PathBuf};

fn o(v: Option<f64>, prec: usize) -> String {
    v.map_or("infinite".to_string(), |v| format!("{v:.prec$}"))
}

fn coeffs(v: &[f64]) -> String {
    v.iter()
        .map(|c| format!("{c:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn caption(f: &Figure) -> String {
    let name = f
        .svg_path
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    if name.starts_with("bode_") {
        format!(
            "Bode plot, {}: magnitude and phase of L(jw) with the exact delay against the \
             Pade approximant; dashed: the gain crossover (phase margin) and the phase \
             crossover (gain margin).",
            f.title
        )
    } else if name == "step.svg" {
        "Closed-loop unit-step responses with the exact delay, one per analysed delay.".into()
    } else if name == "zoom_kp.svg" {
        "Gain margin and largest total delay for stability against zoom, one curve per kp.".into()
    } else {
        f.title.clone()
    }
}

/// The page of an analysis.
pub fn page(
    report: &AnalysisReport,
    scenario: &Scenario,
    figures: &[Figure],
    inv: &Invocation,
) -> Page {
    let r = report;
    let mut sections = vec![summary_section(r)];
    sections.extend(zoom_kp_section(r));
    sections.push(plots_section(figures));
    sections.push(resolved_scenario_section(scenario));
    sections.push(commands_section(inv, Vec::new()));
    Page {
        title: format!("avsim analyze: {} ({} axis)", r.scenario, r.axis),
        subtitle: format!(
            "delay margin {} s, sampled {} s",
            o(r.delay_margin_s, 4),
            o(r.sampled_delay_margin_s, 4)
        ),
        sections,
    }
}

/// The summary: the loop and its margins, the table per delay, the step metrics, the notes.
fn summary_section(r: &AnalysisReport) -> Section {
    let steps = steps_table(r);
    let mut blocks = vec![
        Block::Table(summary_table(r)),
        Block::Table(points_table(r)),
    ];
    if !steps.rows.is_empty() {
        blocks.push(Block::Table(steps));
    }
    if !r.notes.is_empty() {
        blocks.push(Block::Text("Notes:".into()));
        blocks.push(Block::List(r.notes.clone()));
    }
    Section {
        id: "summary".into(),
        heading: "Summary".into(),
        blocks,
    }
}

/// The loop (law, open loop) and its margins.
fn summary_table(r: &AnalysisReport) -> Table {
    let gain = match r.ki_per_s {
        Some(ki) => format!("kp {}, ki {ki} 1/s", r.kp),
        None => format!("kp {}", r.kp),
    };
    key_values(
        None,
        vec![
            ("scenario", Cell::text(&r.scenario)),
            ("axis", Cell::text(r.axis)),
            ("outer law", Cell::text(format!("{} ({gain})", r.law))),
            ("error scale", Cell::num(format!("{}", r.error_scale))),
            (
                "open loop G0(s) numerator (descending powers)",
                Cell::text(coeffs(&r.open_loop_num)),
            ),
            (
                "open loop G0(s) denominator",
                Cell::text(coeffs(&r.open_loop_den)),
            ),
            (
                "delay margin (exact delay, continuous)",
                Cell::num(format!(
                    "{} s{}",
                    o(r.delay_margin_s, 4),
                    r.delay_margin_w_rad_s
                        .map_or(String::new(), |w| format!(" at w_gc {w:.4} rad/s"))
                )),
            ),
            (
                "critical delay, Pade approximant",
                Cell::num(format!(
                    "{} s (order {})",
                    o(r.pade_critical_delay_s, 4),
                    r.pade_order
                )),
            ),
            (
                "delay margin, sampled at the frame rate",
                Cell::num(format!(
                    "{} s at {:.1} fps",
                    o(r.sampled_delay_margin_s, 4),
                    1.0 / r.frame_period_s
                )),
            ),
        ],
    )
}

/// The margins per delay, exact and Pade.
fn points_table(r: &AnalysisReport) -> Table {
    Table {
        caption: Some(format!(
            "Margins per delay (exact delay; Pade order {} beside)",
            r.pade_order
        )),
        header: [
            "delay [s]",
            "GM [dB]",
            "w_pc [rad/s]",
            "PM [deg]",
            "w_gc [rad/s]",
            "DM [s]",
            "stable",
            "sampled stable",
            "Pade GM [dB]",
            "Pade PM [deg]",
        ]
        .map(String::from)
        .to_vec(),
        rows: r
            .points
            .iter()
            .map(|p| {
                vec![
                    Cell::num(format!("{:.4}", p.delay_s)),
                    Cell::num(o(p.gain_margin_db, 2)),
                    Cell::num(o(p.phase_crossover_rad_s, 4)),
                    Cell::num(o(p.phase_margin_deg, 2)),
                    Cell::num(o(p.gain_crossover_rad_s, 4)),
                    Cell::num(o(p.delay_margin_s, 4)),
                    Cell::yes_no(p.stable),
                    p.sampled_stable.map_or(Cell::text("-"), Cell::yes_no),
                    Cell::num(o(p.pade.as_ref().and_then(|q| q.gain_margin_db), 2)),
                    Cell::num(o(p.pade.as_ref().and_then(|q| q.phase_margin_deg), 2)),
                ]
            })
            .collect(),
    }
}

/// The unit-step metrics of the stable delays (no rows when none is).
fn steps_table(r: &AnalysisReport) -> Table {
    Table {
        caption: Some("Unit-step metrics with the exact delay (stable loops)".into()),
        header: [
            "delay [s]",
            "overshoot [%]",
            "settling (2 %) [s]",
            "rise [s]",
            "peak",
            "peak time [s]",
            "final value",
        ]
        .map(String::from)
        .to_vec(),
        rows: r
            .points
            .iter()
            .filter_map(|p| {
                let s = p.step.as_ref()?;
                Some(vec![
                    Cell::num(format!("{:.4}", p.delay_s)),
                    Cell::num(format!("{:.2}", s.overshoot_pct)),
                    Cell::num(fmt_opt(s.settling_time_s, 3, "")),
                    Cell::num(format!("{:.3}", s.rise_time_s)),
                    Cell::num(format!("{:.4}", s.peak)),
                    Cell::num(format!("{:.3}", s.peak_time_s)),
                    Cell::num(format!("{:.4}", s.final_value)),
                ])
            })
            .collect(),
    }
}

/// The margins over zoom and kp, when the report has the table.
fn zoom_kp_section(r: &AnalysisReport) -> Option<Section> {
    let t = r.zoom_kp.as_ref()?;
    Some(Section {
        id: "zoom-kp".into(),
        heading: "Zoom x kp".into(),
        blocks: vec![Block::Table(Table {
            caption: Some(format!("Margins over zoom and kp at tau = {} s", t.delay_s)),
            header: [
                "zoom [1]",
                "kp",
                "error scale",
                "GM [dB]",
                "PM [deg]",
                "DM [s]",
                "critical delay [s]",
                "stable",
            ]
            .map(String::from)
            .to_vec(),
            rows: t
                .rows
                .iter()
                .map(|z| {
                    vec![
                        Cell::num(format!("{:.3}", z.zoom)),
                        Cell::num(format!("{}", z.kp)),
                        Cell::num(format!("{:.4}", z.error_scale)),
                        Cell::num(o(z.gain_margin_db, 2)),
                        Cell::num(o(z.phase_margin_deg, 2)),
                        Cell::num(o(z.delay_margin_s, 4)),
                        Cell::num(o(z.critical_delay_s, 4)),
                        Cell::yes_no(z.stable),
                    ]
                })
                .collect(),
        })],
    })
}

/// The Bode, step and zoom x kp figures, each with its caption.
fn plots_section(figures: &[Figure]) -> Section {
    let captioned: Vec<(String, &Figure)> = figures.iter().map(|f| (caption(f), f)).collect();
    Section {
        id: "plots".into(),
        heading: "Plots".into(),
        blocks: if figures.is_empty() {
            vec![Block::Text("No plots (the loop has no feedback).".into())]
        } else {
            figure_blocks(&captioned)
        },
    }
}

/// Writes `dir/report.html` of an analysis.
pub fn write(
    dir: &Path,
    report: &AnalysisReport,
    scenario: &Scenario,
    figures: &[Figure],
    inv: &Invocation,
) -> Result<PathBuf, SimError> {
    super::write(dir, &page(report, scenario, figures, inv))
}
