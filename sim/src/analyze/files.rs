//! Files of `avsim analyze --out DIR`: Bode plots (exact delay vs Pade, margins marked) and
//! their data, step responses, the zoom x kp margin table and plot, and the report as JSON.

use super::study::{AnalysisReport, DelayPoint, ZoomKpRowOut, ZoomKpTableOut};
use crate::analysis::error::{AnalysisError, Uncovered};
use crate::analysis::freq::{logspace, LoopFreq};
use crate::analysis::pade::pade;
use crate::atomic;
use crate::plot::{self, family, Figure, Marker, Panel, Quantity, Series};
use crate::SimError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn write(path: &Path, text: &str) -> Result<(), SimError> {
    Ok(atomic::write(path, text)?)
}

/// Frequencies for a Bode plot: a decade beyond the open loop's corners and the crossovers.
fn bode_grid(f: &LoopFreq, extra: &[f64]) -> Vec<f64> {
    let mut c: Vec<f64> = f
        .zeros()
        .iter()
        .chain(f.poles())
        .map(|z| z.norm())
        .filter(|m| *m > 0.0 && m.is_finite())
        .chain(extra.iter().copied().filter(|w| w.is_finite() && *w > 0.0))
        .collect();
    if c.is_empty() {
        c.push(1.0);
    }
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = c.iter().copied().fold(0.0, f64::max);
    let lo = 10f64.powf(lo.log10().floor() - 1.0);
    let hi = 10f64.powf(hi.log10().ceil() + 1.0);
    logspace(lo, hi, 600)
}

/// The delay in a file name: as written for moderate delays (`tau0.1`), in scientific
/// notation beyond (`tau1e-300`, whose plain form is longer than a file name may be).
fn tag(tau: f64) -> String {
    format!("tau{}", crate::model::short(tau))
}

/// The files written and the figures drawn, in order.
#[derive(Default)]
struct Written {
    files: Vec<PathBuf>,
    figures: Vec<Figure>,
}

impl Written {
    /// Writes a data file whole.
    fn file(&mut self, path: PathBuf, text: &str) -> Result<(), SimError> {
        write(&path, text)?;
        self.files.push(path);
        Ok(())
    }

    /// A figure drawn: its PNG, then its SVG.
    fn figure(&mut self, fig: Figure) {
        self.files.push(fig.png.clone());
        self.files.push(fig.svg_path.clone());
        self.figures.push(fig);
    }
}

/// Writes every file into `dir` (created): per delay a Bode plot with its data, the step
/// responses, the zoom x kp table and `analysis.json`. Returns the paths written and the
/// figures drawn (each PNG with its SVG), for `report.html`.
pub fn write_outputs(
    report: &AnalysisReport,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<Figure>), SimError> {
    atomic::create_dir_all(dir)?;
    let Some(model) = &report.model else {
        return Err(AnalysisError::LoopNotCovered(Uncovered::NoLoopModel).into());
    };
    let g0 = model.open_loop()?;
    let mut out = Written::default();
    for p in &report.points {
        bode(&mut out, dir, report, &g0, p)?;
    }
    if !report.steps.is_empty() {
        steps(&mut out, dir, report)?;
    }
    if let Some(t) = &report.zoom_kp {
        zoom_kp(&mut out, dir, t)?;
    }
    let json = dir.join("analysis.json");
    atomic::write_json(&json, &serde_json::to_value(report)?)?;
    out.files.push(json);
    Ok((out.files, out.figures))
}

/// The Bode data of one delay: the CSV and the curves drawn from it.
struct BodeData {
    csv: String,
    /// `|L|` in dB.
    mag: Vec<(f64, f64)>,
    /// The exact delay's phase and the Pade approximant's, deg.
    phase_exact: Vec<(f64, f64)>,
    phase_pade: Vec<(f64, f64)>,
    /// The closed loop `|T|` and the jitter bound `1 / (J w)` it stays under, dB.
    closed_loop: Vec<(f64, f64)>,
    jitter_bound: Vec<(f64, f64)>,
}

impl BodeData {
    fn sample(
        exact: &LoopFreq,
        approx: Option<&LoopFreq>,
        ws: &[f64],
        jitter: Option<f64>,
    ) -> Self {
        // closed loop |T| = |L / (1 + L)| and the Kao-Lincoln bound 1 / (J w) it stays under
        let mut d = BodeData {
            csv: String::from(
                "w_rad_s,mag_db,phase_exact_deg,phase_pade_deg,closed_loop_db,jitter_bound_db\n",
            ),
            mag: Vec::new(),
            phase_exact: Vec::new(),
            phase_pade: Vec::new(),
            closed_loop: Vec::new(),
            jitter_bound: Vec::new(),
        };
        for &w in ws {
            let db = 20.0 * exact.mag(w).log10();
            let pe = exact.phase(w).to_degrees();
            let pp = approx.map(|a| a.phase(w).to_degrees());
            let l = nalgebra::Complex::from_polar(exact.mag(w), exact.phase(w));
            let tdb = 20.0 * (l / (l + 1.0)).norm().log10();
            let bdb = jitter.map(|j| -20.0 * (j * w).log10());
            let _ = writeln!(
                d.csv,
                "{w},{db},{pe},{},{tdb},{}",
                pp.map_or(String::new(), |v| v.to_string()),
                bdb.map_or(String::new(), |b| b.to_string())
            );
            d.closed_loop.push((w, tdb));
            if let Some(b) = bdb {
                d.jitter_bound.push((w, b));
            }
            d.mag.push((w, db));
            d.phase_exact.push((w, pe));
            if let Some(pp) = pp {
                d.phase_pade.push((w, pp));
            }
        }
        d
    }
}

/// `bode_TAU.csv` and `bode_TAU.png` (with its SVG) of one delay; nothing when the loop has
/// no feedback.
fn bode(
    out: &mut Written,
    dir: &Path,
    report: &AnalysisReport,
    g0: &crate::analysis::tf::Tf,
    p: &DelayPoint,
) -> Result<(), SimError> {
    let tau = p.delay_s;
    let exact = LoopFreq::new(g0, tau)?;
    if g0.num.is_zero() {
        return Ok(()); // nothing to plot: the loop has no feedback
    }
    // no Pade curve where the report has no Pade point (not representable there)
    let approx = match &p.pade {
        Some(_) => {
            let lp = g0.series(&pade(tau, report.pade_order)?);
            Some(LoopFreq::new(&lp, 0.0)?)
        }
        None => None,
    };
    let extra: Vec<f64> = [p.gain_crossover_rad_s, p.phase_crossover_rad_s]
        .into_iter()
        .flatten()
        .collect();
    let ws = bode_grid(&exact, &extra);
    let data = BodeData::sample(&exact, approx.as_ref(), &ws, p.jitter_margin_s);
    out.file(dir.join(format!("bode_{}.csv", tag(tau))), &data.csv)?;
    let labels = BodeLabels::new(report, p);
    let panels = [
        magnitude_panel(&labels, p, &ws, &data),
        phase_panel(&labels, p, &ws, &data),
    ];
    let png = dir.join(format!("bode_{}.png", tag(tau)));
    out.figure(plot::draw(&png, &panels, 1000, 380)?);
    Ok(())
}

/// The titles and legend texts of one Bode figure.
struct BodeLabels {
    gain_crossover: String,
    phase_crossover: String,
    magnitude_title: String,
    jitter: String,
    pade: String,
    phase_title: String,
}

impl BodeLabels {
    fn new(report: &AnalysisReport, p: &DelayPoint) -> Self {
        let (tau, r) = (p.delay_s, report.pade_order);
        BodeLabels {
            gain_crossover: match (p.gain_crossover_rad_s, p.phase_margin_deg) {
                (Some(w), Some(pm)) => format!("w_gc {w:.3} rad/s: PM {pm:.1} deg"),
                _ => String::new(),
            },
            phase_crossover: match (p.phase_crossover_rad_s, p.gain_margin_db) {
                (Some(w), Some(gm)) => format!("w_pc {w:.3} rad/s: GM {gm:.2} dB"),
                _ => String::new(),
            },
            magnitude_title: format!(
                "{} {} loop, tau = {tau} s: |L(jw)| (exact delay and Pade-{r} coincide){}",
                report.scenario,
                report.axis,
                p.jitter_margin_s
                    .map_or(String::new(), |j| format!(", jitter margin {j:.4} s"))
            ),
            jitter: p
                .jitter_margin_s
                .map_or(String::new(), |j| format!("1/(J w), J = {j:.4} s")),
            pade: format!("Pade order {r}"),
            phase_title: match p.delay_margin_s {
                Some(d) => format!("phase: exact delay vs Pade-{r} (delay margin {d:.4} s)"),
                None => format!("phase: exact delay vs Pade-{r} (delay margin infinite)"),
            },
        }
    }
}

/// The gain and phase crossovers, marked.
fn crossover_markers<'a>(labels: &'a BodeLabels, p: &DelayPoint) -> Vec<Marker<'a>> {
    let mut v = Vec::new();
    if let Some(w) = p.gain_crossover_rad_s {
        v.push(Marker {
            label: &labels.gain_crossover,
            x: w,
            color: Quantity::GainCrossover.color(),
        });
    }
    if let Some(w) = p.phase_crossover_rad_s {
        v.push(Marker {
            label: &labels.phase_crossover,
            x: w,
            color: Quantity::PhaseCrossover.color(),
        });
    }
    v
}

/// A horizontal reference line over the grid.
fn flat(ws: &[f64], y: f64) -> Vec<(f64, f64)> {
    vec![(ws[0], y), (ws[ws.len() - 1], y)]
}

/// `|L|`, 0 dB, the closed loop `|T|` and the jitter bound.
fn magnitude_panel<'a>(
    labels: &'a BodeLabels,
    p: &DelayPoint,
    ws: &[f64],
    data: &BodeData,
) -> Panel<'a> {
    Panel {
        title: &labels.magnitude_title,
        x_label: "w [rad/s]",
        y_label: "|L| [dB]",
        log_x: true,
        series: [
            Series {
                label: "|L|",
                points: data.mag.clone(),
                color: Quantity::Response.color(),
            },
            Series {
                label: "0 dB",
                points: flat(ws, 0.0),
                color: Quantity::Reference.color(),
            },
            Series {
                label: "|T| closed loop",
                points: data.closed_loop.clone(),
                color: Quantity::ClosedLoop.color(),
            },
        ]
        .into_iter()
        .chain((!data.jitter_bound.is_empty()).then(|| Series {
            label: &labels.jitter,
            points: data.jitter_bound.clone(),
            color: Quantity::JitterBound.color(),
        }))
        .collect(),
        markers: crossover_markers(labels, p),
        bands: vec![],
    }
}

/// The exact delay's phase against the Pade approximant's, and -180 deg.
fn phase_panel<'a>(
    labels: &'a BodeLabels,
    p: &DelayPoint,
    ws: &[f64],
    data: &BodeData,
) -> Panel<'a> {
    // keep the phase panel readable: the exact delay phase falls without bound
    let floor = data
        .phase_pade
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .min(-200.0)
        - 90.0;
    let clip = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
        v.iter().copied().take_while(|p| p.1 >= floor).collect()
    };
    Panel {
        title: &labels.phase_title,
        x_label: "w [rad/s]",
        y_label: "phase [deg]",
        log_x: true,
        series: vec![
            Series {
                label: "exact e^{-s tau}",
                points: clip(&data.phase_exact),
                color: Quantity::Response.color(),
            },
            Series {
                label: &labels.pade,
                points: clip(&data.phase_pade),
                color: Quantity::Pade.color(),
            },
            Series {
                label: "-180 deg",
                points: flat(ws, -180.0),
                color: Quantity::Reference.color(),
            },
        ],
        markers: crossover_markers(labels, p),
        bands: vec![],
    }
}

/// `step.csv` and `step.png`: the closed-loop unit-step responses, one per delay.
fn steps(out: &mut Written, dir: &Path, report: &AnalysisReport) -> Result<(), SimError> {
    let mut csv = String::from("delay_s,t_s,y\n");
    let mut series = Vec::new();
    let labels: Vec<String> = report
        .steps
        .iter()
        .map(|s| format!("tau = {} s", s.tau))
        .collect();
    for (i, s) in report.steps.iter().enumerate() {
        let stride = (s.t.len() / 3000).max(1);
        let mut pts = Vec::new();
        for (t, y) in s.t.iter().zip(&s.y).step_by(stride) {
            let _ = writeln!(csv, "{},{t},{y}", s.tau);
            pts.push((*t, *y));
        }
        series.push(Series {
            label: &labels[i],
            points: pts,
            color: family(i),
        });
    }
    out.file(dir.join("step.csv"), &csv)?;
    let title = format!(
        "{} {} loop: unit step, exact delay (final value {:.3})",
        report.scenario, report.axis, report.steps[0].final_value
    );
    let fig = plot::draw(
        &dir.join("step.png"),
        &[Panel {
            title: &title,
            x_label: "t [s]",
            y_label: "y [1] (output per unit step)",
            log_x: false,
            series,
            markers: vec![],
            bands: vec![],
        }],
        1000,
        450,
    )?;
    out.figure(fig);
    Ok(())
}

/// `zoom_kp.csv` and `zoom_kp.png`: the margins over zoom, one curve per kp.
fn zoom_kp(out: &mut Written, dir: &Path, t: &ZoomKpTableOut) -> Result<(), SimError> {
    let o = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let mut csv = String::from(
        "zoom,kp,error_scale,gain_margin_db,phase_margin_deg,delay_margin_s,critical_delay_s,stable\n",
    );
    for r in &t.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            r.zoom,
            r.kp,
            r.error_scale,
            o(r.gain_margin_db),
            o(r.phase_margin_deg),
            o(r.delay_margin_s),
            o(r.critical_delay_s),
            r.stable
        );
    }
    out.file(dir.join("zoom_kp.csv"), &csv)?;
    let mut kps: Vec<f64> = Vec::new();
    for r in &t.rows {
        if !kps.contains(&r.kp) {
            kps.push(r.kp);
        }
    }
    let labels: Vec<String> = kps.iter().map(|k| format!("kp = {k}")).collect();
    let curves = |f: &dyn Fn(&ZoomKpRowOut) -> Option<f64>| -> Vec<Series> {
        kps.iter()
            .enumerate()
            .map(|(i, k)| Series {
                label: &labels[i],
                points: t
                    .rows
                    .iter()
                    .filter(|r| r.kp == *k)
                    .filter_map(|r| f(r).map(|v| (r.zoom, v)))
                    .collect(),
                color: family(i),
            })
            .collect()
    };
    let t1 = format!("gain margin vs zoom at tau = {} s", t.delay_s);
    let fig = plot::draw(
        &dir.join("zoom_kp.png"),
        &[
            Panel {
                title: &t1,
                x_label: "zoom factor [1]",
                y_label: "GM [dB]",
                log_x: true,
                series: curves(&|r| r.gain_margin_db),
                markers: vec![],
                bands: vec![],
            },
            Panel {
                title: "largest total delay for stability vs zoom",
                x_label: "zoom factor [1]",
                y_label: "critical delay [s]",
                log_x: true,
                series: curves(&|r| r.critical_delay_s),
                markers: vec![],
                bands: vec![],
            },
        ],
        1000,
        380,
    )?;
    out.figure(fig);
    Ok(())
}
