//! `avsim._avsim`: the compiled half of the `avsim` Python package. The Python half
//! (`python/avsim/__init__.py`) gives it its documented, typed face; everything numeric runs
//! in the `sim` crate, the same code the `avsim` command runs.
//!
//! What is here:
//! * scenarios loaded and validated by `sim::scenario` (errors raised as `ScenarioError`, a
//!   `ValueError` that carries the file, line and dotted key);
//! * runs driven through `sim::engine::Loop` with an observer that keeps every logged step and
//!   frame, handed to Python as numpy columns, and written with the CLI's `RunWriter` on
//!   `save`;
//! * the `python` law kind: a `sim::control::Law` around a Python object, registered in the
//!   scenario's `LawRegistry` like the built-in laws;
//! * analyze / sweep / batch as the JSON the commands print (the Python half turns it into
//!   dicts of numpy arrays), run without the GIL.

mod convert;
mod errors;
mod law;

use convert::{chain, gray_or_rgb, overrides_from, sim_err};
use errors::{InputError, ScenarioError, SimulationError};
use law::{python_registry, ErrorSlot};
use numpy::PyArray1;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use sim::control::LawRegistry;
use sim::engine::{FrameRecord, Loop, Observer, RunOutcome, StepRecord};
use sim::scenario::{Override, Scenario, ScenarioSource};
use sim::source::MeasurementSource;
use sim::SimError;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Steps between two looks at Python's signal handlers (Ctrl-C) during a run.
const SIGNAL_CHECK_STEPS: u64 = 4096;

// ---------------------------------------------------------------------------------------
// Scenarios

/// A validated scenario with the file and overrides it came from.
#[pyclass(name = "Scenario", module = "avsim._avsim", frozen)]
pub struct PyScenario {
    source: ScenarioSource,
    set: Vec<Override>,
    scenario: Scenario,
}

impl PyScenario {
    fn build(py: Python<'_>, source: ScenarioSource, set: Vec<Override>) -> PyResult<Self> {
        let scenario = source
            .build(&set)
            .map_err(|e| convert::scenario_err(py, &e))?;
        Ok(Self {
            source,
            set,
            scenario,
        })
    }

    fn load(
        py: Python<'_>,
        path: PathBuf,
        set: Option<&Bound<'_, PyAny>>,
        extra: &[Override],
    ) -> PyResult<Self> {
        let source = ScenarioSource::read(&path)
            .map_err(|e| convert::scenario_err(py, &e))?
            .with_law_registry(python_registry(None));
        let mut overrides = overrides_from(set)?;
        overrides.extend_from_slice(extra);
        Self::build(py, source, overrides)
    }

    /// The same scenario with `law = "python"` (when it names another law).
    fn with_python_law(&self, py: Python<'_>) -> PyResult<Self> {
        if self.scenario.outer.law.kind == law::KIND {
            return Ok(Self {
                source: self.source.clone(),
                set: self.set.clone(),
                scenario: self.scenario.clone(),
            });
        }
        let mut set = self.set.clone();
        set.push(Override::new(
            "outer.law",
            toml_edit::Value::from(law::KIND),
        ));
        Self::build(py, self.source.clone(), set)
    }
}

#[pymethods]
impl PyScenario {
    /// Scenario name.
    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }
    /// Stable hash of the resolved scenario (file plus overrides), hex.
    #[getter]
    fn hash(&self) -> &str {
        &self.scenario.hash
    }
    /// The file the scenario came from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.source.path().to_path_buf()
    }
    /// Overrides applied, as `key=value` texts.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.set.iter().map(|o| o.text.clone()).collect()
    }
    #[getter]
    fn duration_s(&self) -> f64 {
        self.scenario.duration_s
    }
    #[getter]
    fn dt_s(&self) -> f64 {
        self.scenario.dt_s
    }
    #[getter]
    fn law(&self) -> &str {
        &self.scenario.outer.law.kind
    }
    #[getter]
    fn camera_model(&self) -> &str {
        match self.scenario.camera.model {
            sim::scenario::CameraModelKind::Ideal => "ideal",
            sim::scenario::CameraModelKind::Rendered => "rendered",
        }
    }
    /// The resolved scenario (file units, defaults filled in) as JSON text.
    fn resolved_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.scenario.resolved)
            .map_err(|e| InputError::new_err(e.to_string()))
    }
    /// The resolved scenario as TOML text (what `report.html` shows).
    fn resolved_toml(&self) -> String {
        sim::report::scenario_text(&self.scenario.resolved)
    }
    /// A new scenario: these overrides applied after the ones already in force.
    #[pyo3(signature = (set))]
    fn with_set(&self, py: Python<'_>, set: &Bound<'_, PyAny>) -> PyResult<Self> {
        let mut all = self.set.clone();
        all.extend(overrides_from(Some(set))?);
        Self::build(py, self.source.clone(), all)
    }
}

/// Loads and validates a scenario file with overrides (a dict of dotted keys to values).
#[pyfunction]
#[pyo3(signature = (path, set=None))]
fn load(py: Python<'_>, path: PathBuf, set: Option<&Bound<'_, PyAny>>) -> PyResult<PyScenario> {
    PyScenario::load(py, path, set, &[])
}

/// Names of the outer laws a scenario may use, with a line on each.
#[pyfunction]
fn laws() -> Vec<(String, String)> {
    python_registry(None)
        .list()
        .map(|(name, summary)| (name.to_string(), summary.to_string()))
        .collect()
}

// ---------------------------------------------------------------------------------------
// Runs

/// Keeps every logged step and every frame of a run.
#[derive(Default)]
struct Recorder {
    steps: Vec<StepRecord>,
    frames: Vec<FrameRecord>,
}

impl Observer for Recorder {
    fn step(&mut self, record: &StepRecord) -> Result<(), SimError> {
        self.steps.push(*record);
        Ok(())
    }
    /// The records are all it keeps: a rendered camera draws only what the pipeline reads.
    fn reads_frames(&self) -> bool {
        false
    }
    fn frame(
        &mut self,
        record: &FrameRecord,
        _source: &dyn MeasurementSource,
    ) -> Result<(), SimError> {
        self.frames.push(record.clone());
        Ok(())
    }
}

/// A source that measures nothing: what `Run.save` hands the file writer, which does not look.
struct Replay;

impl MeasurementSource for Replay {
    fn name(&self) -> &str {
        "replay"
    }
    fn observe(
        &mut self,
        _capture: &sim::source::Capture,
    ) -> Result<sim::source::Observation, SimError> {
        Err(SimError::NotObservable {
            source_name: "replay",
        })
    }
}

/// The scenario to run and the law kinds to build its law from: a Python law brings a
/// `python` kind holding the object.
fn runnable(
    py: Python<'_>,
    sc: &PyScenario,
    law_obj: Option<Py<PyAny>>,
) -> PyResult<(Scenario, Arc<ErrorSlot>, Arc<LawRegistry>)> {
    let slot = Arc::new(ErrorSlot::default());
    match law_obj {
        Some(obj) => {
            let scenario = sc.with_python_law(py)?.scenario;
            let laws = python_registry(Some((Arc::new(obj), slot.clone())));
            Ok((scenario, slot, laws))
        }
        None if sc.scenario.outer.law.kind == law::KIND => Err(InputError::new_err(
            "the scenario's outer.law is \"python\": give the law object (law=...)",
        )),
        None => Ok((sc.scenario.clone(), slot, python_registry(None))),
    }
}

/// Builds the scenario's laws, one per law the head runs (an instance of a Python law class
/// each; a function or an object serves them all); a Python law whose constructor raised
/// raises that exception.
fn built_laws(
    py: Python<'_>,
    scenario: &Scenario,
    laws: &LawRegistry,
    slot: &ErrorSlot,
) -> PyResult<Vec<Box<dyn sim::control::Law>>> {
    (0..scenario.layout.law_count())
        .map(|i| {
            scenario
                .build_camera_law(i, laws)
                .map_err(|e| slot.take().unwrap_or_else(|| sim_err(py, e.into())))
        })
        .collect()
}

/// Builds a loop around the scenario's law.
fn make_loop(
    py: Python<'_>,
    scenario: Scenario,
    laws: &LawRegistry,
    slot: &ErrorSlot,
) -> PyResult<(Loop<Recorder>, String)> {
    let built = built_laws(py, &scenario, laws, slot)?;
    let source = sim::make_source(&scenario).map_err(|e| sim_err(py, e))?;
    let name = source.name().to_string();
    let lp = built
        .into_iter()
        .fold(Loop::builder(scenario, source), |b, law| b.law(law))
        .observer(Recorder::default())
        .build()
        .map_err(|e| sim_err(py, e))?;
    Ok((lp, name))
}

/// Steps `lp` without the GIL until it finishes or reaches step `until` (None: the end).
/// A Python law's exception or a Ctrl-C stops it and is raised.
fn drive(
    py: Python<'_>,
    lp: &mut Loop<Recorder>,
    slot: &ErrorSlot,
    until: Option<u64>,
) -> PyResult<()> {
    let result: Result<(), Option<SimError>> = py.detach(|| {
        let mut k = 0u64;
        loop {
            if until.is_some_and(|n| lp.step_index() >= n) {
                return Ok(());
            }
            match lp.step() {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(Some(e)),
            }
            if slot.failed() {
                return Err(None);
            }
            k += 1;
            if k.is_multiple_of(SIGNAL_CHECK_STEPS) {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    slot.set(e);
                    return Err(None);
                }
            }
        }
    });
    match result {
        Ok(()) => match slot.take() {
            Some(e) => Err(e),
            None => Ok(()),
        },
        Err(e) => Err(slot.take().unwrap_or_else(|| match e {
            Some(e) => sim_err(py, e),
            None => PyRuntimeError::new_err("the run stopped"),
        })),
    }
}

/// A finished run: its records, outcome and summary.
#[pyclass(name = "_Run", module = "avsim._avsim", frozen)]
pub struct PyRun {
    scenario: Scenario,
    outcome: RunOutcome,
    summary: sim::metrics::Summary,
    recorder: Recorder,
    source_name: String,
}

impl PyRun {
    fn finish(lp: Loop<Recorder>, source_name: String) -> Self {
        let scenario = lp.scenario().clone();
        let (outcome, recorder) = lp.into_outcome();
        let summary = sim::metrics::summarize(&scenario, &outcome);
        Self {
            scenario,
            outcome,
            summary,
            recorder,
            source_name,
        }
    }
}

fn column<'py, T: numpy::Element, R>(
    py: Python<'py>,
    rows: &[R],
    f: impl Fn(&R) -> T,
) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, rows.iter().map(f).collect())
}

/// The columns `timeseries.csv` and `frames.csv` add for a head whose cameras move apart: each
/// camera's (`left_*`, `right_*`, as `cells` gives a row's camera `0` or `1`) and a vergence
/// head's `vergence_depth_m`.
fn camera_columns<R>(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    layout: &sim::model::HeadLayout,
    names: &[&str],
    rows: &[R],
    cells: impl Fn(&R, usize) -> Option<Vec<sim::output::Cell>>,
    vergence_depth_m: impl Fn(&R) -> Option<f64>,
) -> PyResult<()> {
    use sim::output::Cell;
    if layout.is_shared() {
        return Ok(());
    }
    for (i, side) in ["left", "right"].into_iter().enumerate() {
        let table: Vec<Vec<Cell>> = rows
            .iter()
            .map(|r| cells(r, i).unwrap_or_default())
            .collect();
        for (j, name) in names.iter().enumerate() {
            let key = format!("{side}_{name}");
            let cell = |row: &Vec<Cell>| row.get(j).copied();
            match table.first().and_then(cell) {
                Some(Cell::Flag(_)) => d.set_item(
                    key,
                    column(py, &table, |row| {
                        matches!(cell(row), Some(Cell::Flag(true)))
                    }),
                )?,
                _ => d.set_item(
                    key,
                    column(py, &table, |row| match cell(row) {
                        Some(Cell::Num(v)) => v,
                        Some(Cell::Int(v)) => v as f64,
                        _ => f64::NAN,
                    }),
                )?,
            }
        }
    }
    if matches!(layout, sim::model::HeadLayout::Vergence { .. }) {
        d.set_item(
            sim::output::VERGENCE_DEPTH_COLUMN,
            column(py, rows, |r| vergence_depth_m(r).unwrap_or(f64::NAN)),
        )?;
    }
    Ok(())
}

/// A `timeseries.csv` column: its name and how a step gives it.
type Column = (&'static str, fn(&StepRecord) -> f64);

#[pymethods]
impl PyRun {
    /// `timeseries.csv` as columns (numpy arrays; flags as bool).
    fn timeseries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = &self.recorder.steps;
        let cols: [Column; 14] = [
            ("t_s", |r| r.t_s),
            ("pan_rad", |r| r.pan_rad),
            ("tilt_rad", |r| r.tilt_rad),
            ("zoom", |r| r.zoom),
            ("target_pan_rad", |r| r.target_pan_rad),
            ("target_tilt_rad", |r| r.target_tilt_rad),
            ("err_x_px", |r| r.err_x_px),
            ("err_y_px", |r| r.err_y_px),
            ("latency_s", |r| r.latency_s),
            ("pan_setpoint_rad", |r| r.pan_setpoint_rad),
            ("tilt_setpoint_rad", |r| r.tilt_setpoint_rad),
            ("zoom_setpoint", |r| r.zoom_setpoint),
            ("gaze_error_rad", |r| r.gaze_error_rad),
            ("depth_m", |r| r.depth_m),
        ];
        for name in sim::output::TIMESERIES_COLUMNS.split(',') {
            match name {
                "measurement_ok" => d.set_item(name, column(py, s, |r| r.measurement_ok))?,
                "saturated" => d.set_item(name, column(py, s, |r| r.saturated))?,
                _ => {
                    let f = cols
                        .iter()
                        .find(|(n, _)| *n == name)
                        .map(|(_, f)| *f)
                        .ok_or_else(|| PyRuntimeError::new_err(format!("no column {name}")))?;
                    d.set_item(name, column(py, s, f))?
                }
            }
        }
        camera_columns(
            py,
            &d,
            &self.scenario.layout,
            sim::output::TIMESERIES_CAMERA_COLUMNS,
            s,
            |r, i| {
                r.cameras
                    .map(|c| sim::output::camera_step_cells(&c[i]).to_vec())
            },
            |r| r.vergence_depth_m,
        )?;
        Ok(d)
    }

    /// `frames.csv` as columns.
    fn frames<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let f = &self.recorder.frames;
        for name in sim::output::FRAMES_COLUMNS.split(',') {
            match name {
                "frame" => d.set_item(name, column(py, f, |r| r.frame))?,
                "t_capture_s" => d.set_item(name, column(py, f, |r| r.t_capture_s))?,
                "dropped" => d.set_item(name, column(py, f, |r| r.dropped))?,
                "latency_s" => d.set_item(name, column(py, f, |r| r.latency_s))?,
                "processing_s" => d.set_item(name, column(py, f, |r| r.processing_s))?,
                "found" => d.set_item(name, column(py, f, |r| r.found))?,
                "err_x_px" => d.set_item(name, column(py, f, |r| r.err_x_px))?,
                "err_y_px" => d.set_item(name, column(py, f, |r| r.err_y_px))?,
                "depth_m" => d.set_item(name, column(py, f, |r| r.depth_m))?,
                "true_err_x_px" => d.set_item(name, column(py, f, |r| r.truth.err_x_px))?,
                "true_err_y_px" => d.set_item(name, column(py, f, |r| r.truth.err_y_px))?,
                "true_depth_m" => d.set_item(name, column(py, f, |r| r.truth.depth_m))?,
                "in_view" => d.set_item(name, column(py, f, |r| r.truth.in_view))?,
                other => return Err(PyRuntimeError::new_err(format!("no column {other}"))),
            }
        }
        camera_columns(
            py,
            &d,
            &self.scenario.layout,
            sim::output::FRAMES_CAMERA_COLUMNS,
            f,
            |r, i| {
                r.cameras
                    .map(|c| sim::output::camera_frame_cells(&c[i]).to_vec())
            },
            |r| r.vergence_depth_m,
        )?;
        if !self.scenario.layout.is_shared() {
            for (j, name) in sim::output::FRAMES_TARGET_COLUMNS.iter().enumerate() {
                let cell = |r: &FrameRecord| match sim::output::target_cells(r)[j] {
                    sim::output::Cell::Num(v) => v,
                    _ => f64::NAN,
                };
                d.set_item(*name, column(py, f, cell))?;
            }
        }
        Ok(d)
    }

    /// `stages.csv` as columns (empty without a measured pipeline).
    fn stages<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (mut frame, mut stage, mut index, mut time) = (vec![], vec![], vec![], vec![]);
        for r in &self.recorder.frames {
            for (i, (name, t)) in r.stage_times_s.iter().enumerate() {
                frame.push(r.frame);
                stage.push(name.clone());
                index.push(i as u64);
                time.push(*t);
            }
        }
        let d = PyDict::new(py);
        d.set_item("frame", PyArray1::from_vec(py, frame))?;
        d.set_item("stage", PyList::new(py, stage)?)?;
        d.set_item("index", PyArray1::from_vec(py, index))?;
        d.set_item("time_s", PyArray1::from_vec(py, time))?;
        Ok(d)
    }

    /// `summary.json` as JSON text.
    fn summary_json(&self) -> String {
        sim::output::summary_json(&self.scenario, &self.summary).to_string()
    }

    /// The measurement source's name (`ideal`, `rendered+pipeline`, ...).
    #[getter]
    fn source(&self) -> &str {
        &self.source_name
    }

    /// Writes the run's files into `dir` as `avsim run --out DIR` does.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        let write = || -> Result<(), SimError> {
            let mut w = sim::output::RunWriter::create(&dir, &self.scenario)?;
            for r in &self.recorder.steps {
                w.step(r)?;
            }
            for f in &self.recorder.frames {
                w.frame(f, &Replay)?;
            }
            w.finish(&self.scenario, &self.outcome, &self.summary)
                .map_err(|u| u.error)
        };
        py.detach(write).map_err(|e| sim_err(py, e))
    }
}

/// Runs a scenario to its end (a Python law given as `law`).
#[pyfunction]
#[pyo3(signature = (scenario, law=None))]
fn run(py: Python<'_>, scenario: &PyScenario, law: Option<Py<PyAny>>) -> PyResult<PyRun> {
    let (scenario, slot, laws) = runnable(py, scenario, law)?;
    let (mut lp, name) = make_loop(py, scenario, &laws, &slot)?;
    drive(py, &mut lp, &slot, None)?;
    Ok(PyRun::finish(lp, name))
}

// ---------------------------------------------------------------------------------------
// Stepping a loop from Python

/// The closed loop, stepped from Python.
#[pyclass(name = "_Loop", module = "avsim._avsim")]
pub struct PyLoop {
    inner: Mutex<Option<NamedLoop>>,
    slot: Arc<ErrorSlot>,
}

/// What reading or stepping a `Loop` raises while it is running: a law (or any callback)
/// that touches its own loop, or another thread while this one steps it. Waiting would
/// deadlock (the loop waits for the law, the law for the loop), so it is an exception.
const LOOP_BUSY: &str = "the Loop is running (step, run or run_until has not returned): a law \
     or callback cannot read or step its own Loop; read what it needs from its argument, or \
     read the Loop after the call returns";

/// A loop and its scenario's name.
type NamedLoop = (Loop<Recorder>, String);

impl PyLoop {
    /// The loop, if no call is using it; never waits.
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Option<NamedLoop>>> {
        match self.inner.try_lock() {
            Ok(g) => Ok(g),
            Err(std::sync::TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(LOOP_BUSY)),
            Err(std::sync::TryLockError::Poisoned(_)) => {
                Err(PyRuntimeError::new_err("the loop is poisoned"))
            }
        }
    }

    fn with<R>(&self, f: impl FnOnce(&mut Loop<Recorder>) -> PyResult<R>) -> PyResult<R> {
        let mut g = self.lock()?;
        match g.as_mut() {
            Some((lp, _)) => f(lp),
            None => Err(InputError::new_err("the loop was finished with result()")),
        }
    }
}

fn pose_tuple(p: &vision::camera::HeadPose) -> (f64, f64, f64) {
    (p.pan, p.tilt, p.zoom)
}

#[pymethods]
impl PyLoop {
    #[new]
    #[pyo3(signature = (scenario, law=None))]
    fn new(py: Python<'_>, scenario: &PyScenario, law: Option<Py<PyAny>>) -> PyResult<Self> {
        let (scenario, slot, laws) = runnable(py, scenario, law)?;
        let (lp, name) = make_loop(py, scenario, &laws, &slot)?;
        Ok(Self {
            inner: Mutex::new(Some((lp, name))),
            slot,
        })
    }

    /// One physics step; False once the run has ended.
    fn step(&self, py: Python<'_>) -> PyResult<bool> {
        let slot = self.slot.clone();
        self.with(|lp| {
            let more = lp
                .step()
                .map_err(|e| slot.take().unwrap_or_else(|| sim_err(py, e)))?;
            match slot.take() {
                Some(e) => Err(e),
                None => Ok(more),
            }
        })
    }

    /// Steps (without the GIL) until the step nearest `t_s`, or the end.
    fn run_until(&self, py: Python<'_>, t_s: f64) -> PyResult<()> {
        if !t_s.is_finite() {
            return Err(InputError::new_err(format!(
                "t_s must be finite, got {t_s}"
            )));
        }
        let slot = self.slot.clone();
        self.with(|lp| {
            let target = (t_s / lp.scenario().dt_s).round().max(0.0);
            let until = if target >= lp.total_steps() as f64 + 1.0 {
                None
            } else {
                Some(target as u64)
            };
            drive(py, lp, &slot, until)
        })
    }

    /// Runs to the end.
    fn run(&self, py: Python<'_>) -> PyResult<()> {
        let slot = self.slot.clone();
        self.with(|lp| drive(py, lp, &slot, None))
    }

    /// The run so far as a `_Run`; the loop cannot be stepped afterwards.
    fn result(&self) -> PyResult<PyRun> {
        let mut g = self.lock()?;
        match g.take() {
            Some((lp, name)) => Ok(PyRun::finish(lp, name)),
            None => Err(InputError::new_err("result() was already taken")),
        }
    }

    #[getter]
    fn time_s(&self) -> PyResult<f64> {
        self.with(|lp| Ok(lp.time_s()))
    }
    #[getter]
    fn step_index(&self) -> PyResult<u64> {
        self.with(|lp| Ok(lp.step_index()))
    }
    #[getter]
    fn total_steps(&self) -> PyResult<u64> {
        self.with(|lp| Ok(lp.total_steps()))
    }
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        self.with(|lp| Ok(lp.finished()))
    }
    /// (pan rad, tilt rad, zoom) now.
    #[getter]
    fn pose(&self) -> PyResult<(f64, f64, f64)> {
        self.with(|lp| Ok(pose_tuple(&lp.pose())))
    }
    /// Pose at an earlier time of the run (as far back as the camera's exposure needs).
    fn pose_at(&self, t_s: f64) -> PyResult<(f64, f64, f64)> {
        self.with(|lp| Ok(pose_tuple(&lp.pose_at(t_s))))
    }
    /// (pan rad, tilt rad, zoom) setpoints in force.
    #[getter]
    fn setpoints(&self) -> PyResult<(f64, f64, f64)> {
        self.with(|lp| {
            let s = lp.setpoints();
            Ok((s.pan, s.tilt, s.zoom))
        })
    }
    /// Per axis (pan, tilt, zoom): position, integral, motor_speed, current, saturated.
    fn axes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.with(|lp| {
            let mut out = Vec::new();
            for (name, a) in ["pan", "tilt", "zoom"].iter().zip(lp.axes()) {
                let d = PyDict::new(py);
                let s = a.state();
                d.set_item("axis", *name)?;
                d.set_item("position", s.position)?;
                d.set_item("integral", s.integral)?;
                d.set_item("motor_speed", s.motor_speed)?;
                d.set_item("current", s.current)?;
                d.set_item("saturated", a.saturated())?;
                out.push(d);
            }
            Ok(out)
        })
    }
    /// The measurement the outer loop last received (None before the first).
    fn measurement_in_use<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.with(|lp| {
            let Some(m) = lp.measurement_in_use() else {
                return Ok(None);
            };
            let d = PyDict::new(py);
            d.set_item("frame", m.frame)?;
            d.set_item("t_capture_s", m.t_capture_s)?;
            d.set_item("err_x_px", m.err_x_px)?;
            d.set_item("err_y_px", m.err_y_px)?;
            d.set_item("latency_s", m.latency_s)?;
            d.set_item("depth_m", m.depth_m)?;
            d.set_item("ok", m.ok)?;
            Ok(Some(d))
        })
    }
    /// Frames captured and not yet arrived: (frame, capture step, arrival step, latency s).
    fn in_flight(&self) -> PyResult<Vec<(u64, u64, u64, f64)>> {
        self.with(|lp| {
            Ok(lp
                .delay_line()
                .in_flight()
                .map(|f| (f.frame, f.capture_step, f.arrival_step, f.latency_s))
                .collect())
        })
    }
    /// Frame counters so far: frames, dropped, lost, stale.
    fn frame_stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.with(|lp| {
            let s = lp.frame_stats();
            let d = PyDict::new(py);
            d.set_item("frames", s.frames)?;
            d.set_item("dropped", s.dropped)?;
            d.set_item("lost", s.lost)?;
            d.set_item("stale", s.stale)?;
            d.set_item("first_arrival_s", s.first_arrival_s)?;
            Ok(d)
        })
    }
    /// The object's centre at `t_s`, m.
    fn object_at(&self, t_s: f64) -> PyResult<(f64, f64, f64)> {
        self.with(|lp| {
            let p = lp.object_at(t_s);
            Ok((p.x, p.y, p.z))
        })
    }
    /// Steps logged so far.
    #[getter]
    fn logged_steps(&self) -> PyResult<usize> {
        self.with(|lp| Ok(lp.observer().steps.len()))
    }
    /// The last rendered pair (left, right) as (H, W, 3) uint8 arrays; None for the ideal
    /// camera or before the first processed frame.
    fn last_images<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        self.with(|lp| match lp.source().last_view() {
            None => Ok(None),
            Some(v) => {
                let l = gray_or_rgb(py, &v.frame.left)?;
                let r = gray_or_rgb(py, &v.frame.right)?;
                Ok(Some(PyTuple::new(py, [l, r])?))
            }
        })
    }
}

// ---------------------------------------------------------------------------------------
// Render, analyze, sweep, batch

/// Runs the loop to `at` and renders the stereo pair there: (left, right) (H, W, 3) uint8.
#[pyfunction]
#[pyo3(signature = (scenario, at, law=None))]
fn render<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    at: f64,
    law: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let (scenario, slot, laws) = runnable(py, scenario, law)?;
    let built = built_laws(py, &scenario, &laws, &slot)?;
    let snap = py.detach(|| sim::snapshot::run_and_render_with_laws(&scenario, built, at));
    if let Some(e) = slot.take() {
        return Err(e);
    }
    let snap = snap.map_err(|e| sim_err(py, e))?;
    let l = gray_or_rgb(py, &snap.frame.left)?;
    let r = gray_or_rgb(py, &snap.frame.right)?;
    PyTuple::new(py, [l, r])
}

/// The frequency-domain analysis as the JSON `avsim analyze --json` prints; with `out`, the
/// files of `--out` too; `camera` as `--camera` (a two-camera head's left or right).
#[pyfunction]
#[pyo3(signature = (scenario, axis="pan", delays=None, pade_order=3, latency=None, out=None, camera=None))]
#[allow(clippy::too_many_arguments)]
fn analyze(
    py: Python<'_>,
    scenario: &PyScenario,
    axis: &str,
    delays: Option<Vec<f64>>,
    pade_order: i64,
    latency: Option<Vec<f64>>,
    out: Option<PathBuf>,
    camera: Option<&str>,
) -> PyResult<String> {
    use sim::analysis::random::LatencyDistribution;
    use sim::analyze::request::{AnalyzeRequest, RequestInput};
    let input = |e: &sim::analysis::AnalysisError, what: String| -> PyErr {
        if e.is_input_error() {
            InputError::new_err(format!("{what}{e}"))
        } else {
            SimulationError::new_err(format!("{what}{e}"))
        }
    };
    let pade_order = usize::try_from(pade_order).map_err(|_| {
        InputError::new_err(format!("pade_order must be in 1..=20, got {pade_order}"))
    })?;
    let file = scenario.source.path().display().to_string();
    let head_loop = sim::analyze::head_loop(&scenario.scenario, camera, axis).map_err(|e| {
        let what = match e.input {
            RequestInput::Camera => "camera: ",
            _ => "axis: ",
        };
        input(&e.error, what.to_string())
    })?;
    let sc = &head_loop.scenario;
    let latency = latency.map(|v| (LatencyDistribution::Samples(v), "latency=".to_string()));
    let req = AnalyzeRequest::new(
        sc,
        &head_loop.axis,
        delays.unwrap_or_default(),
        pade_order,
        latency,
    )
    .map(|req| head_loop.label(req))
    .map_err(|e| {
        let what = match e.input {
            RequestInput::Axis => "axis: ".into(),
            RequestInput::Camera => "camera: ".into(),
            RequestInput::PadeOrder => "pade_order: ".into(),
            RequestInput::Delay { index, value } => format!("delays[{index}] = {value}: "),
            RequestInput::Latency => "latency: ".into(),
            RequestInput::ScenarioLatency => format!("{file}: latency: "),
            RequestInput::ScenarioDelay { .. } => {
                format!("{file}: the scenario's latency ([latency]): give delays=[...]: ")
            }
            RequestInput::Scenario => format!("{file} (axis {axis}): "),
        };
        input(&e.error, what)
    })?;
    let report = py
        .detach(|| req.run())
        .map_err(|e| input(&e, format!("{file} (axis {}): ", req.axis().as_str())))?;
    if let Some(dir) = out {
        py.detach(|| {
            sim::result_dirs::write_analysis_dir(
                &dir,
                &report,
                sc,
                &sim::report::Invocation::default(),
            )
        })
        .map_err(|e| sim_err(py, e))?;
    }
    serde_json::to_string(&report).map_err(|e| SimulationError::new_err(e.to_string()))
}

fn sweep_err(py: Python<'_>, e: sim::sweep::SweepError) -> PyErr {
    match e {
        sim::sweep::SweepError::Scenario(s) => convert::scenario_err(py, &s),
        sim::sweep::SweepError::Sim(s) => sim_err(py, s),
        other if other.is_input_error() => InputError::new_err(chain(&other)),
        other => SimulationError::new_err(chain(&other)),
    }
}

/// A sweep as the JSON `avsim sweep --json` prints (`sweep.json`); with `out`, the sweep's
/// files too. `vary` is a list of `KEY=SPEC` texts as the CLI's `--vary`.
#[pyfunction]
#[pyo3(signature = (paths, vary, set=None, critical=false, tol=None, critical_max=2.0,
    growth_threshold=0.0, axis="pan", budget=None, threads=None, out=None))]
#[allow(clippy::too_many_arguments)]
fn sweep(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    vary: Vec<String>,
    set: Option<&Bound<'_, PyAny>>,
    critical: bool,
    tol: Option<f64>,
    critical_max: f64,
    growth_threshold: f64,
    axis: &str,
    budget: Option<PathBuf>,
    threads: Option<usize>,
    out: Option<PathBuf>,
) -> PyResult<String> {
    use sim::sweep::critical::CriticalSpec;
    use sim::sweep::{SweepSpec, Vary};
    let set = overrides_from(set)?;
    let vary = vary
        .iter()
        .map(|s| s.parse::<Vary>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| sweep_err(py, e))?;
    let axis: sim::scenario::AxisName = axis
        .parse()
        .map_err(|e: sim::model::UnknownAxis| InputError::new_err(format!("axis: {e}")))?;
    sim::workers::check_threads(threads).map_err(|e| InputError::new_err(e.to_string()))?;
    let sources = paths
        .iter()
        .map(|p| ScenarioSource::read(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| convert::scenario_err(py, &e))?;
    let spec = SweepSpec {
        sources,
        set,
        vary,
        critical: critical.then_some(CriticalSpec {
            tol_s: tol,
            max_s: critical_max,
            growth_threshold_per_s: growth_threshold,
        }),
        axis,
        threads,
        budget_from: budget,
    };
    let result = py
        .detach(|| sim::sweep::run(&spec))
        .map_err(|e| sweep_err(py, e))?;
    if let Some(dir) = out {
        py.detach(|| {
            sim::result_dirs::write_sweep_dir(
                &dir,
                &spec.sources,
                &spec.set,
                &result,
                &sim::report::Invocation::default(),
            )
        })
        .map_err(|e| sweep_err(py, e))?;
    }
    Ok(sim::sweep::report::json(&result).to_string())
}

fn batch_err(py: Python<'_>, e: sim::batch::BatchError) -> PyErr {
    match e {
        sim::batch::BatchError::Scenario(s) => convert::scenario_err(py, &s),
        sim::batch::BatchError::Sim(s) => sim_err(py, s),
        other if other.is_input_error() => InputError::new_err(chain(&other)),
        other => SimulationError::new_err(chain(&other)),
    }
}

/// Runs (or resumes) a Monte Carlo batch into `out` as `avsim batch` does; returns the
/// summary (`summary.json`) as JSON text. `runs.jsonl` is in `out`.
#[pyfunction]
#[pyo3(signature = (path, out, runs=None, threads=None, set=None, shard=None, plots=false))]
#[allow(clippy::too_many_arguments)]
fn batch(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    runs: Option<u64>,
    threads: Option<usize>,
    set: Option<&Bound<'_, PyAny>>,
    shard: Option<String>,
    plots: bool,
) -> PyResult<String> {
    use sim::batch::{BatchSpec, MAX_RUNS};
    let set = overrides_from(set)?;
    if let Some(n) = runs {
        if !(1..=MAX_RUNS).contains(&n) {
            return Err(InputError::new_err(format!(
                "runs must be at least 1 and at most {MAX_RUNS}, got {n}"
            )));
        }
    }
    sim::workers::check_threads(threads).map_err(|e| InputError::new_err(e.to_string()))?;
    let shard = match shard {
        None => sim::batch::shard::Shard::default(),
        Some(t) => sim::batch::shard::Shard::parse(&t, |k| std::env::var(k).ok())
            .map_err(|e| batch_err(py, e))?,
    };
    let source = ScenarioSource::read(&path).map_err(|e| convert::scenario_err(py, &e))?;
    let spec = BatchSpec {
        source: source.clone(),
        set: set.clone(),
        runs,
        shard,
        threads,
        out: out.clone(),
        plots,
    };
    let report = py
        .detach(|| sim::batch::run(spec, &()))
        .map_err(|e| batch_err(py, e))?;
    py.detach(|| {
        sim::result_dirs::write_batch_report(
            &out,
            &source,
            &set,
            &report,
            &sim::report::Invocation::default(),
        )
    })
    .map_err(|e| sim_err(py, e))?;
    Ok(report.summary.to_string())
}

/// The column names of `timeseries.csv` and `frames.csv`.
#[pyfunction]
fn columns() -> (Vec<&'static str>, Vec<&'static str>) {
    (
        sim::output::TIMESERIES_COLUMNS.split(',').collect(),
        sim::output::FRAMES_COLUMNS.split(',').collect(),
    )
}

#[pymodule]
fn _avsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("LAW_KIND", law::KIND)?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRun>()?;
    m.add_class::<PyLoop>()?;
    m.add_class::<law::PyArrival>()?;
    m.add_class::<law::PyPose>()?;
    m.add_class::<law::PyMeasurement>()?;
    m.add_class::<law::PyLawContext>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(laws, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    Ok(())
}
