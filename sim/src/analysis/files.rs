//! Files of `avsim analyze --out DIR`: Bode plots (exact delay vs Pade, margins marked) and
//! their data, step responses, the zoom x kp margin table and plot, and the report as JSON.

use super::error::AnalysisError;
use super::freq::{logspace, LoopFreq};
use super::pade::pade;
use super::report::AnalysisReport;
use crate::output::write_json;
use crate::plot::{self, family, Figure, Marker, Panel, Quantity, Series};
use crate::SimError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn analysis_err(e: AnalysisError) -> SimError {
    SimError::Config(e.to_string())
}

fn write(path: &Path, text: &str) -> Result<(), SimError> {
    std::fs::write(path, text).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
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
    format!("tau{}", super::report::short(tau))
}

/// Writes every file into `dir` (created) and returns their paths.
pub fn write_outputs(report: &AnalysisReport, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    Ok(write_outputs_with_figures(report, dir)?.0)
}

/// [`write_outputs`], also returning the figures drawn (each PNG with its SVG), for
/// `report.html`.
pub fn write_outputs_with_figures(
    report: &AnalysisReport,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<Figure>), SimError> {
    let mut figures = Vec::new();
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    let Some(model) = &report.model else {
        return Err(SimError::Config("analysis report without a model".into()));
    };
    let g0 = model.open_loop().map_err(analysis_err)?;
    let r = report.pade_order;

    for p in &report.points {
        let tau = p.delay_s;
        let exact = LoopFreq::new(&g0, tau).map_err(analysis_err)?;
        if g0.num.is_zero() {
            continue; // nothing to plot: the loop has no feedback
        }
        // no Pade curve where the report has no Pade point (not representable there)
        let approx = match &p.pade {
            Some(_) => {
                let lp = g0.series(&pade(tau, r).map_err(analysis_err)?);
                Some(LoopFreq::new(&lp, 0.0).map_err(analysis_err)?)
            }
            None => None,
        };
        let extra: Vec<f64> = [p.gain_crossover_rad_s, p.phase_crossover_rad_s]
            .into_iter()
            .flatten()
            .collect();
        let ws = bode_grid(&exact, &extra);
        // closed loop |T| = |L / (1 + L)| and the Kao-Lincoln bound 1 / (J w) it stays under
        let mut csv = String::from(
            "w_rad_s,mag_db,phase_exact_deg,phase_pade_deg,closed_loop_db,jitter_bound_db\n",
        );
        let mut t_db = Vec::new();
        let mut bound_db = Vec::new();
        let mut mag = Vec::new();
        let mut ph_exact = Vec::new();
        let mut ph_pade = Vec::new();
        for &w in &ws {
            let db = 20.0 * exact.mag(w).log10();
            let pe = exact.phase(w).to_degrees();
            let pp = approx.as_ref().map(|a| a.phase(w).to_degrees());
            let l = nalgebra::Complex::from_polar(exact.mag(w), exact.phase(w));
            let tdb = 20.0 * (l / (l + 1.0)).norm().log10();
            let bdb = p.jitter_margin_s.map(|j| -20.0 * (j * w).log10());
            let _ = writeln!(
                csv,
                "{w},{db},{pe},{},{tdb},{}",
                pp.map_or(String::new(), |v| v.to_string()),
                bdb.map_or(String::new(), |b| b.to_string())
            );
            t_db.push((w, tdb));
            if let Some(b) = bdb {
                bound_db.push((w, b));
            }
            mag.push((w, db));
            ph_exact.push((w, pe));
            if let Some(pp) = pp {
                ph_pade.push((w, pp));
            }
        }
        let csv_path = dir.join(format!("bode_{}.csv", tag(tau)));
        write(&csv_path, &csv)?;
        written.push(csv_path);

        let gc_label = match (p.gain_crossover_rad_s, p.phase_margin_deg) {
            (Some(w), Some(pm)) => format!("w_gc {w:.3} rad/s: PM {pm:.1} deg"),
            _ => String::new(),
        };
        let pc_label = match (p.phase_crossover_rad_s, p.gain_margin_db) {
            (Some(w), Some(gm)) => format!("w_pc {w:.3} rad/s: GM {gm:.2} dB"),
            _ => String::new(),
        };
        let markers = || {
            let mut v = Vec::new();
            if let Some(w) = p.gain_crossover_rad_s {
                v.push(Marker {
                    label: &gc_label,
                    x: w,
                    color: Quantity::GainCrossover.color(),
                });
            }
            if let Some(w) = p.phase_crossover_rad_s {
                v.push(Marker {
                    label: &pc_label,
                    x: w,
                    color: Quantity::PhaseCrossover.color(),
                });
            }
            v
        };
        let (w0, w1) = (ws[0], ws[ws.len() - 1]);
        let flat = |y: f64| vec![(w0, y), (w1, y)];
        let grey = Quantity::Reference.color();
        let mag_title = format!(
            "{} {} loop, tau = {tau} s: |L(jw)| (exact delay and Pade-{r} coincide){}",
            report.scenario,
            report.axis,
            p.jitter_margin_s
                .map_or(String::new(), |j| format!(", jitter margin {j:.4} s"))
        );
        let jitter_label = p
            .jitter_margin_s
            .map_or(String::new(), |j| format!("1/(J w), J = {j:.4} s"));
        let pade_label = format!("Pade order {r}");
        let dm_title = match p.delay_margin_s {
            Some(d) => format!("phase: exact delay vs Pade-{r} (delay margin {d:.4} s)"),
            None => format!("phase: exact delay vs Pade-{r} (delay margin infinite)"),
        };
        // keep the phase panel readable: the exact delay phase falls without bound
        let floor = ph_pade
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min)
            .min(-200.0)
            - 90.0;
        let clip = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
            v.iter().copied().take_while(|p| p.1 >= floor).collect()
        };
        let panels = [
            Panel {
                title: &mag_title,
                x_label: "w [rad/s]",
                y_label: "|L| [dB]",
                log_x: true,
                series: [
                    Series {
                        label: "|L|",
                        points: mag,
                        color: Quantity::Response.color(),
                    },
                    Series {
                        label: "0 dB",
                        points: flat(0.0),
                        color: grey,
                    },
                    Series {
                        label: "|T| closed loop",
                        points: t_db,
                        color: Quantity::ClosedLoop.color(),
                    },
                ]
                .into_iter()
                .chain((!bound_db.is_empty()).then(|| Series {
                    label: &jitter_label,
                    points: bound_db.clone(),
                    color: Quantity::JitterBound.color(),
                }))
                .collect(),
                markers: markers(),
                bands: vec![],
            },
            Panel {
                title: &dm_title,
                x_label: "w [rad/s]",
                y_label: "phase [deg]",
                log_x: true,
                series: vec![
                    Series {
                        label: "exact e^{-s tau}",
                        points: clip(&ph_exact),
                        color: Quantity::Response.color(),
                    },
                    Series {
                        label: &pade_label,
                        points: clip(&ph_pade),
                        color: Quantity::Pade.color(),
                    },
                    Series {
                        label: "-180 deg",
                        points: flat(-180.0),
                        color: grey,
                    },
                ],
                markers: markers(),
                bands: vec![],
            },
        ];
        let png = dir.join(format!("bode_{}.png", tag(tau)));
        let fig = plot::draw(&png, &panels, 1000, 380)?;
        written.push(png);
        written.push(fig.svg_path.clone());
        figures.push(fig);
    }

    if !report.steps.is_empty() {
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
        let path = dir.join("step.csv");
        write(&path, &csv)?;
        written.push(path);
        let title = format!(
            "{} {} loop: unit step, exact delay (final value {:.3})",
            report.scenario, report.axis, report.steps[0].final_value
        );
        let png = dir.join("step.png");
        let fig = plot::draw(
            &png,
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
        written.push(png);
        written.push(fig.svg_path.clone());
        figures.push(fig);
    }

    if let Some(t) = &report.zoom_kp {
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
        let path = dir.join("zoom_kp.csv");
        write(&path, &csv)?;
        written.push(path);
        let mut kps: Vec<f64> = Vec::new();
        for r in &t.rows {
            if !kps.contains(&r.kp) {
                kps.push(r.kp);
            }
        }
        let labels: Vec<String> = kps.iter().map(|k| format!("kp = {k}")).collect();
        let curves = |f: &dyn Fn(&super::report::ZoomKpRowOut) -> Option<f64>| -> Vec<Series> {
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
        let png = dir.join("zoom_kp.png");
        let fig = plot::draw(
            &png,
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
        written.push(png);
        written.push(fig.svg_path.clone());
        figures.push(fig);
    }

    let json = dir.join("analysis.json");
    write_json(
        &json,
        &serde_json::to_value(report).map_err(|e| SimError::Config(e.to_string()))?,
    )?;
    written.push(json);
    Ok((written, figures))
}
