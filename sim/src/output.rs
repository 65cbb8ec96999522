//! Files of a run: `timeseries.csv` (one row per logged step), `frames.csv` (one row per
//! camera frame, the latency record a `trace` replays), `stages.csv` (per-stage pipeline
//! times), `summary.json`, and PNG plots.
//!
//! Numbers are written in Rust's shortest round-trip form, so a CSV read back gives the
//! same `f64` bits; a missing value (NaN) is an empty cell.

use crate::engine::{FrameRecord, Recorder, RunOutcome, StepRecord};
use crate::metrics::Summary;
use crate::plot::{self, Figure, Panel, Quantity, Series};
use crate::scenario::Scenario;
use crate::SimError;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Columns of `timeseries.csv` (a contract: add columns at the end, never rename).
pub const TIMESERIES_COLUMNS: &str = "t_s,pan_rad,tilt_rad,zoom,target_pan_rad,target_tilt_rad,\
err_x_px,err_y_px,latency_s,measurement_ok,pan_setpoint_rad,tilt_setpoint_rad,zoom_setpoint,\
gaze_error_rad,depth_m,saturated";

/// Columns of `frames.csv`.
pub const FRAMES_COLUMNS: &str = "frame,t_capture_s,dropped,latency_s,processing_s,found,\
err_x_px,err_y_px,depth_m,true_err_x_px,true_err_y_px,true_depth_m,in_view";

/// Appends a number, empty for NaN.
fn num(out: &mut String, v: f64) {
    if !v.is_nan() {
        let _ = write!(out, "{v}");
    }
}

fn csv_row(values: &[f64]) -> String {
    let mut s = String::with_capacity(values.len() * 12);
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        num(&mut s, *v);
    }
    s.push('\n');
    s
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Writes a run's files into a directory as the run goes.
pub struct RunWriter {
    dir: PathBuf,
    timeseries: BufWriter<File>,
    frames: BufWriter<File>,
    stages: Option<BufWriter<File>>,
    /// The command line that made the run, for `report.html` (empty: not recorded).
    command: Vec<String>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn create(path: &Path, header: &str) -> Result<BufWriter<File>, SimError> {
    let mut w = BufWriter::new(File::create(path).map_err(io(path))?);
    writeln!(w, "{header}").map_err(io(path))?;
    Ok(w)
}

impl RunWriter {
    pub fn create(dir: &Path) -> Result<Self, SimError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            timeseries: create(&dir.join("timeseries.csv"), TIMESERIES_COLUMNS)?,
            frames: create(&dir.join("frames.csv"), FRAMES_COLUMNS)?,
            stages: None,
            command: Vec::new(),
        })
    }

    /// Records the command line that made the run (shown, re-quoted, in `report.html`).
    pub fn with_command(mut self, command: crate::report::Invocation) -> Self {
        self.command = command.into_args();
        self
    }

    /// Flushes the CSVs and writes `summary.json`, the plots and `report.html`.
    pub fn finish(
        mut self,
        scenario: &Scenario,
        outcome: &RunOutcome,
        summary: &Summary,
    ) -> Result<(), SimError> {
        let dir = self.dir.clone();
        self.timeseries
            .flush()
            .map_err(io(&dir.join("timeseries.csv")))?;
        self.frames.flush().map_err(io(&dir.join("frames.csv")))?;
        if let Some(s) = &mut self.stages {
            s.flush().map_err(io(&dir.join("stages.csv")))?;
        }
        write_json(&dir.join("summary.json"), &summary_json(scenario, summary))?;
        let figures = if scenario.log.plots {
            plot_run(&dir, outcome)?
        } else {
            Vec::new()
        };
        crate::report::run::write(&dir, scenario, summary, &figures, &self.command)?;
        Ok(())
    }
}

impl Recorder for RunWriter {
    fn step(&mut self, r: &StepRecord) -> Result<(), SimError> {
        let row = csv_row(&[
            r.t_s,
            r.pan_rad,
            r.tilt_rad,
            r.zoom,
            r.target_pan_rad,
            r.target_tilt_rad,
            r.err_x_px,
            r.err_y_px,
            r.latency_s,
            flag(r.measurement_ok),
            r.pan_setpoint_rad,
            r.tilt_setpoint_rad,
            r.zoom_setpoint,
            r.gaze_error_rad,
            r.depth_m,
            flag(r.saturated),
        ]);
        let path = self.dir.join("timeseries.csv");
        self.timeseries.write_all(row.as_bytes()).map_err(io(&path))
    }

    fn frame(&mut self, r: &FrameRecord) -> Result<(), SimError> {
        let row = csv_row(&[
            r.frame as f64,
            r.t_capture_s,
            flag(r.dropped),
            r.latency_s,
            r.processing_s,
            flag(r.found),
            r.err_x_px,
            r.err_y_px,
            r.depth_m,
            r.truth.err_x_px,
            r.truth.err_y_px,
            r.truth.depth_m,
            flag(r.truth.in_view),
        ]);
        let path = self.dir.join("frames.csv");
        self.frames.write_all(row.as_bytes()).map_err(io(&path))?;
        if !r.stage_times_s.is_empty() {
            let path = self.dir.join("stages.csv");
            if self.stages.is_none() {
                self.stages = Some(create(&path, "frame,stage,index,time_s")?);
            }
            let w = self.stages.as_mut().expect("created above");
            for (i, (name, t)) in r.stage_times_s.iter().enumerate() {
                writeln!(w, "{},{name},{i},{t}", r.frame).map_err(io(&path))?;
            }
        }
        Ok(())
    }
}

/// `summary.json`: the metrics, then the scenario as resolved (file units, defaults filled).
pub fn summary_json(scenario: &Scenario, summary: &Summary) -> serde_json::Value {
    let mut v = serde_json::to_value(summary).unwrap_or_default();
    if let serde_json::Value::Object(m) = &mut v {
        m.insert("scenario_name".into(), scenario.name.clone().into());
        m.insert("scenario_hash".into(), scenario.hash.clone().into());
        m.insert(
            "scenario".into(),
            serde_json::to_value(&scenario.resolved).unwrap_or_default(),
        );
    }
    v
}

/// Writes JSON to a temporary file and renames it into place, so a reader never sees half a
/// file and an existing file is replaced only by a complete one.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), SimError> {
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).unwrap_or_default();
    std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// `angles.png` (head vs true bearings) and `tracking_error.png`, each with its SVG.
pub fn plot_run(dir: &Path, outcome: &RunOutcome) -> Result<Vec<Figure>, SimError> {
    let tr = &outcome.trace;
    let stride = (tr.t_s.len() / 4000).max(1);
    let series = |label, y: &[f64], color| Series {
        label,
        points: tr
            .t_s
            .iter()
            .zip(y)
            .step_by(stride)
            .map(|(t, v)| (*t, v.to_degrees()))
            .collect(),
        color,
    };
    let angles = plot::draw(
        &dir.join("angles.png"),
        &[
            Panel {
                title: "Pan",
                x_label: "t [s]",
                y_label: "angle [deg]",
                log_x: false,
                series: vec![
                    series(
                        "target bearing",
                        &tr.target_pan_rad,
                        Quantity::Target.color(),
                    ),
                    series("head pan", &tr.pan_rad, Quantity::Response.color()),
                ],
                markers: vec![],
                bands: vec![],
            },
            Panel {
                title: "Tilt",
                x_label: "t [s]",
                y_label: "angle [deg]",
                log_x: false,
                series: vec![
                    series(
                        "target bearing",
                        &tr.target_tilt_rad,
                        Quantity::Target.color(),
                    ),
                    series("head tilt", &tr.tilt_rad, Quantity::Response.color()),
                ],
                markers: vec![],
                bands: vec![],
            },
        ],
        1000,
        350,
    )?;
    let error = plot::draw(
        &dir.join("tracking_error.png"),
        &[Panel {
            title: "Tracking error (angle between gaze and target)",
            x_label: "t [s]",
            y_label: "error [deg]",
            log_x: false,
            series: vec![series(
                "gaze error",
                &tr.gaze_error_rad,
                Quantity::TrackingError.color(),
            )],
            markers: vec![],
            bands: vec![],
        }],
        1000,
        400,
    )?;
    Ok(vec![angles, error])
}
