//! The `python` law kind: a `sim::control::Law` around a Python object, registered in the
//! scenario's `LawRegistry` next to `paper`, `look_at`, `pi` and `smith`, so a scenario with
//! `[outer] law = "python"` runs the same loop (frames, measured latency, drops, clamps, zoom
//! law) as one with a built-in law; only the pan/tilt update is Python.
//!
//! The object is a callable `f(arrival) -> (pan, tilt) | None`, an object with
//! `update(arrival)` (and optionally `tick(t_s, pose)`, called every physics step), or a class
//! of such objects, instantiated once per run with a `LawContext`.
//!
//! `Law::update` has no error channel: an exception raised by the Python code is kept in an
//! [`ErrorSlot`], the setpoints stay as they were for that step, and the driver stops the run
//! right after the step and raises it.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyType;
use sim::control::{Arrival, Law, LawContext, LawError, LawKind, LawOutput, LawRegistry, LawSpec};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use vision::camera::HeadPose;

/// The `[outer] law` name of a Python law.
pub const KIND: &str = "python";

/// The first exception a Python law raised, until the driver takes it.
#[derive(Default)]
pub struct ErrorSlot {
    failed: AtomicBool,
    err: Mutex<Option<PyErr>>,
}

impl ErrorSlot {
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }
    /// Keeps `e` unless an earlier exception is waiting.
    pub fn set(&self, e: PyErr) {
        if let Ok(mut g) = self.err.lock() {
            if g.is_none() {
                *g = Some(e);
            }
        }
        self.failed.store(true, Ordering::Relaxed);
    }
    pub fn take(&self) -> Option<PyErr> {
        let e = self.err.lock().ok().and_then(|mut g| g.take());
        self.failed.store(false, Ordering::Relaxed);
        e
    }
}

/// The law registry of a Python scenario: the built-in kinds plus `python`, bound to an
/// object (for a run) or not (for validation, where the law is built once and dropped).
pub fn python_registry(law: Option<(Arc<Py<PyAny>>, Arc<ErrorSlot>)>) -> Arc<LawRegistry> {
    let mut r = LawRegistry::builtin();
    // `python` is no built-in's name, so the registration cannot be refused
    let _ = r.register(PythonKind { law });
    Arc::new(r)
}

struct PythonKind {
    law: Option<(Arc<Py<PyAny>>, Arc<ErrorSlot>)>,
}

impl LawKind for PythonKind {
    fn name(&self) -> &'static str {
        KIND
    }
    fn summary(&self) -> &'static str {
        "a Python object given as law= to avsim.run / avsim.Loop (update(arrival) -> (pan, tilt))"
    }
    fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        let Some((obj, slot)) = &self.law else {
            // validation: any [outer.params] and ki_per_s are the Python law's business
            return Ok(Box::new(Unbound));
        };
        match Python::attach(|py| PyLaw::new(py, obj.bind(py), spec, ctx, slot.clone())) {
            Ok(law) => Ok(Box::new(law)),
            Err(e) => {
                let message = e.to_string();
                slot.set(e);
                Err(LawError::new(
                    "law",
                    format!("the Python law could not be built: {message}"),
                ))
            }
        }
    }
}

/// The law of a scenario validated without its Python object (never run: the driver refuses
/// a `python` scenario without `law=`).
struct Unbound;

impl Law for Unbound {
    fn update(&mut self, _arrival: &Arrival) -> LawOutput {
        Ok(None)
    }
}

struct PyLaw {
    update: Py<PyAny>,
    tick: Option<Py<PyAny>>,
    slot: Arc<ErrorSlot>,
}

impl PyLaw {
    fn new(
        py: Python<'_>,
        obj: &Bound<'_, PyAny>,
        spec: &LawSpec,
        ctx: &LawContext,
        slot: Arc<ErrorSlot>,
    ) -> PyResult<Self> {
        let instance = if obj.is_instance_of::<PyType>() {
            let params = serde_json::to_string(&spec.params)
                .map_err(|e| PyTypeError::new_err(e.to_string()))?;
            obj.call1((PyLawContext {
                kp: spec.kp,
                ki_per_s: spec.ki_per_s,
                params_json: params,
                limits: (ctx.limits[0], ctx.limits[1]),
                initial: (ctx.initial[0], ctx.initial[1]),
                frame_period_s: ctx.frame_period_s,
            },))?
        } else {
            obj.clone()
        };
        let update = if instance.hasattr("update")? {
            instance.getattr("update")?
        } else if instance.is_callable() {
            instance.clone()
        } else {
            return Err(PyTypeError::new_err(format!(
                "a Python law is a callable f(arrival), an object with update(arrival), or a \
                 class of such objects; got {}",
                instance.repr()?
            )));
        };
        let tick = if instance.hasattr("tick")? {
            Some(instance.getattr("tick")?.unbind())
        } else {
            None
        };
        let _ = py;
        Ok(Self {
            update: update.unbind(),
            tick,
            slot,
        })
    }

    fn call(
        &self,
        f: &Py<PyAny>,
        args: impl FnOnce(Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyTuple>>,
    ) -> LawOutput {
        if self.slot.failed() {
            return Err(raised());
        }
        Python::attach(|py| {
            let r = args(py)
                .and_then(|a| f.bind(py).call1(a))
                .and_then(|v| setpoints(&v));
            r.map_err(|e| {
                // the exception itself is raised by the driver; the run stops on the error
                self.slot.set(e);
                raised()
            })
        })
    }
}

/// The law's error when the Python callable raised (the exception is in the slot).
fn raised() -> LawError {
    LawError::new("law", "the Python law raised an exception")
}

/// A law's answer: None (keep the setpoints) or two numbers (pan, tilt), rad.
fn setpoints(v: &Bound<'_, PyAny>) -> PyResult<Option<[f64; 2]>> {
    if v.is_none() {
        return Ok(None);
    }
    let bad = || {
        PyTypeError::new_err(format!(
            "a Python law returns None or (pan, tilt) in radians; got {}",
            v.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    };
    let xs: Vec<f64> = v.extract().map_err(|_| bad())?;
    match xs.as_slice() {
        [pan, tilt] => Ok(Some([*pan, *tilt])),
        _ => Err(bad()),
    }
}

impl Law for PyLaw {
    fn update(&mut self, a: &Arrival) -> LawOutput {
        let arrival = PyArrival::from(a);
        self.call(&self.update, |py| {
            pyo3::types::PyTuple::new(py, [Bound::new(py, arrival)?])
        })
    }

    fn tick(&mut self, t_s: f64, pose: &HeadPose) -> LawOutput {
        let Some(tick) = self.tick.as_ref() else {
            return Ok(None);
        };
        let pose = PyPose::from(pose);
        self.call(tick, |py| {
            pyo3::types::PyTuple::new(
                py,
                [
                    t_s.into_pyobject(py)?.into_any(),
                    Bound::new(py, pose)?.into_any(),
                ],
            )
        })
    }
}

/// A head pose: pan and tilt in radians, zoom factor.
#[pyclass(name = "Pose", module = "avsim", frozen, get_all)]
#[derive(Clone, Copy)]
pub struct PyPose {
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
}

impl From<&HeadPose> for PyPose {
    fn from(p: &HeadPose) -> Self {
        Self {
            pan: p.pan,
            tilt: p.tilt,
            zoom: p.zoom,
        }
    }
}

#[pymethods]
impl PyPose {
    fn __repr__(&self) -> String {
        format!(
            "Pose(pan={}, tilt={}, zoom={})",
            self.pan, self.tilt, self.zoom
        )
    }
}

/// What the vision pipeline measured in one frame (pixels, metres).
#[pyclass(name = "Measurement", module = "avsim", frozen, get_all)]
#[derive(Clone)]
pub struct PyMeasurement {
    /// Horizontal pixel error of the cyclopean image from the principal point (right +).
    pub err_x_px: f64,
    /// Vertical pixel error (down +).
    pub err_y_px: f64,
    pub left_px: (f64, f64),
    pub right_px: Option<(f64, f64)>,
    pub disparity_px: Option<f64>,
    /// Target position in left-camera coordinates, m, when matched.
    pub position_m: Option<(f64, f64, f64)>,
    /// Stereo depth, m, when matched.
    pub depth_m: Option<f64>,
    pub radius_px: f64,
    pub confidence: f64,
}

#[pymethods]
impl PyMeasurement {
    fn __repr__(&self) -> String {
        format!(
            "Measurement(err_x_px={}, err_y_px={}, depth_m={})",
            self.err_x_px,
            self.err_y_px,
            self.depth_m.map_or("None".to_string(), |d| d.to_string())
        )
    }
}

/// One delayed measurement as it reaches the outer law.
#[pyclass(name = "Arrival", module = "avsim", frozen, get_all)]
#[derive(Clone)]
pub struct PyArrival {
    /// Now (arrival), s.
    pub t_s: f64,
    /// Capture time of the frame, s.
    pub t_capture_s: f64,
    /// The frame's dead-time, s.
    pub latency_s: f64,
    /// Head pose when the frame was captured.
    pub pose_at_capture: PyPose,
    /// Head pose now.
    pub pose_now: PyPose,
    /// None when the frame lost the target.
    pub measurement: Option<PyMeasurement>,
    /// Angular error of the target at capture (pan, tilt), rad (pan right +, tilt up +),
    /// through the scenario's pixel-to-angle conversion; None when lost.
    pub error_rad: Option<(f64, f64)>,
}

impl From<&Arrival<'_>> for PyArrival {
    fn from(a: &Arrival<'_>) -> Self {
        Self {
            t_s: a.t_s,
            t_capture_s: a.t_capture_s,
            latency_s: a.latency_s,
            pose_at_capture: PyPose::from(&a.pose_at_capture),
            pose_now: PyPose::from(&a.pose_now),
            measurement: a.measurement.map(|m| PyMeasurement {
                err_x_px: m.err_x_px,
                err_y_px: m.err_y_px,
                left_px: (m.left_px.x, m.left_px.y),
                right_px: m.right_px.map(|p| (p.x, p.y)),
                disparity_px: m.disparity_px,
                position_m: m.position_m.map(|p| (p.x, p.y, p.z)),
                depth_m: m.depth_m(),
                radius_px: m.radius_px,
                confidence: m.confidence,
            }),
            error_rad: a.error_rad.map(|e| (e[0], e[1])),
        }
    }
}

#[pymethods]
impl PyArrival {
    fn __repr__(&self) -> String {
        format!(
            "Arrival(t_s={}, t_capture_s={}, latency_s={}, error_rad={})",
            self.t_s,
            self.t_capture_s,
            self.latency_s,
            self.error_rad
                .map_or("None".to_string(), |(x, y)| format!("({x}, {y})"))
        )
    }
}

/// What a law class is built with, once per run.
#[pyclass(name = "LawContext", module = "avsim", frozen)]
pub struct PyLawContext {
    kp: f64,
    ki_per_s: f64,
    params_json: String,
    limits: ((f64, f64), (f64, f64)),
    initial: (f64, f64),
    frame_period_s: f64,
}

#[pymethods]
impl PyLawContext {
    /// `outer.kp`.
    #[getter]
    fn kp(&self) -> f64 {
        self.kp
    }
    /// `outer.ki_per_s`.
    #[getter]
    fn ki_per_s(&self) -> f64 {
        self.ki_per_s
    }
    /// `[outer.params]` as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .call_method1("loads", (self.params_json.as_str(),))
    }
    /// Position ranges ((pan_min, pan_max), (tilt_min, tilt_max)), rad.
    #[getter]
    fn limits(&self) -> ((f64, f64), (f64, f64)) {
        self.limits
    }
    /// Initial (pan, tilt), rad: the setpoints before the first measurement.
    #[getter]
    fn initial(&self) -> (f64, f64) {
        self.initial
    }
    /// Camera frame period, s.
    #[getter]
    fn frame_period_s(&self) -> f64 {
        self.frame_period_s
    }
    fn __repr__(&self) -> String {
        format!(
            "LawContext(kp={}, ki_per_s={}, params={}, frame_period_s={})",
            self.kp, self.ki_per_s, self.params_json, self.frame_period_s
        )
    }
}
