"""avsim from Python: the active stereo vision head simulator as a library.

The numbers come from the same Rust code the ``avsim`` command runs (the extension module
``avsim._avsim``); this module gives it a typed, documented face with numpy results:

* :func:`load` reads and validates a scenario (``ScenarioError``, a ``ValueError``, names the
  file, line and dotted key of a bad value);
* :func:`run` runs one closed loop: :class:`Run` has ``timeseries`` and ``frames`` as dicts of
  numpy arrays (the columns of ``timeseries.csv`` / ``frames.csv``), ``summary`` (the
  ``summary.json`` dict) and ``save(dir)`` (the files of ``avsim run --out DIR``);
* :class:`Loop` steps the loop from Python, with its state between steps;
* a **Python outer law**: ``law=`` takes a callable ``f(arrival) -> (pan, tilt) | None``, an
  object with ``update(arrival)`` (and optionally ``tick(t_s, pose)``), or a class of such
  objects built once per run with a :class:`LawContext`; it is registered as law kind
  ``"python"`` next to the built-in ``paper``, ``look_at`` and ``pi``, so the run is the same
  loop (rendered frames, measured latency, frame drops, clamps, zoom law);
* :func:`render` gives the stereo pair the head sees at a time as ``(H, W, 3)`` uint8 arrays;
* :func:`analyze`, :func:`sweep` and :func:`batch` return what ``avsim analyze --json``,
  ``avsim sweep --json`` and ``avsim batch`` (``summary.json``, ``runs.jsonl``) hold, with
  numpy arrays for numeric lists and columns; they run without the GIL, batches and sweeps
  on ``threads`` worker threads.

Scenario overrides (``set=``) are a dict of dotted keys to values, typed by the schema like the
CLI's ``--set`` (``{"axes.pan.kc": 0.8, "outer.law": "look_at"}``), or a list of
``"key=value"`` texts parsed exactly as ``--set``.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _avsim
from ._avsim import (
    Arrival,
    InputError,
    LawContext,
    Measurement,
    Pose,
    ScenarioError,
    SimulationError,
)

__all__ = [
    "Arrival",
    "BatchResult",
    "InputError",
    "LAW_KIND",
    "LawContext",
    "Loop",
    "Measurement",
    "Pose",
    "Run",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "TIMESERIES_COLUMNS",
    "FRAMES_COLUMNS",
    "analyze",
    "batch",
    "columns",
    "laws",
    "load",
    "render",
    "run",
    "sweep",
]

__version__ = "0.1.0"

#: The ``[outer] law`` name of a Python law.
LAW_KIND: str = _avsim.LAW_KIND

#: Columns of ``timeseries.csv`` (and of :attr:`Run.timeseries`), in file order.
TIMESERIES_COLUMNS: Tuple[str, ...] = tuple(_avsim.columns()[0])
#: Columns of ``frames.csv`` (and of :attr:`Run.frames`), in file order.
FRAMES_COLUMNS: Tuple[str, ...] = tuple(_avsim.columns()[1])

PathLike = Union[str, "os.PathLike[str]"]
Overrides = Union[Mapping[str, Any], Sequence[str], None]
#: A Python outer law: a callable of an :class:`Arrival`, an object with ``update``, or a class.
LawLike = Any


class Scenario:
    """A validated scenario (SI units inside; ``to_dict`` shows it in the file's units).

    Made by :func:`load` or :meth:`with_set`; immutable.
    """

    __slots__ = ("_inner",)

    def __init__(self, inner: "_avsim.Scenario") -> None:
        self._inner = inner

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._inner.name

    @property
    def hash(self) -> str:
        """Stable hash of the resolved scenario (file plus overrides), hex."""
        return self._inner.hash

    @property
    def path(self) -> str:
        """The file it was read from."""
        return os.fspath(self._inner.path)

    @property
    def overrides(self) -> List[str]:
        """The overrides in force, as ``key=value`` texts."""
        return list(self._inner.overrides)

    @property
    def duration_s(self) -> float:
        """Simulated time span, s."""
        return self._inner.duration_s

    @property
    def dt_s(self) -> float:
        """Physics step, s."""
        return self._inner.dt_s

    @property
    def law(self) -> str:
        """The outer law's kind (``paper``, ``look_at``, ``pi``, ``python``, ...)."""
        return self._inner.law

    @property
    def camera_model(self) -> str:
        """``ideal`` or ``rendered``."""
        return self._inner.camera_model

    def to_dict(self) -> Dict[str, Any]:
        """The resolved scenario as a dict: the file's units and keys, every default filled in
        (what ``summary.json`` records under ``scenario``)."""
        return json.loads(self._inner.resolved_json())

    def to_toml(self) -> str:
        """The resolved scenario as TOML text."""
        return self._inner.resolved_toml()

    def with_set(self, set: Overrides) -> "Scenario":
        """A new scenario with these overrides applied after the ones in force."""
        return Scenario(self._inner.with_set(set))

    def __repr__(self) -> str:
        extra = f", overrides={self.overrides!r}" if self.overrides else ""
        return f"Scenario({self.name!r}, path={self.path!r}{extra})"


def load(path: PathLike, set: Overrides = None) -> Scenario:
    """Reads and validates a scenario file with overrides.

    Raises :class:`ScenarioError` (a ``ValueError``) with the CLI's message and the
    attributes ``file``, ``line``, ``column``, ``key`` and ``override``.
    """
    return Scenario(_avsim.load(os.fspath(path), set))


def _scenario(
    scenario: Union[Scenario, PathLike], set: Overrides, law: Optional[LawLike] = None
) -> Scenario:
    if isinstance(scenario, Scenario):
        sc = scenario.with_set(set) if set else scenario
    else:
        sc = load(scenario, set)
    if law is not None and sc.law != LAW_KIND:
        # a Python law given: the scenario runs with outer.law = "python"
        sc = sc.with_set({"outer.law": LAW_KIND})
    return sc


def laws() -> Dict[str, str]:
    """The outer law kinds a scenario may name, with a line on each."""
    return dict(_avsim.laws())


class Run:
    """One finished closed-loop run.

    ``timeseries`` and ``frames`` are dicts of numpy arrays keyed by the CSV column names
    (floats ``float64`` with NaN for an empty cell, flags ``bool``, frame numbers ``uint64``);
    the values are the same ``float64`` bits as the CSV files hold.
    """

    def __init__(self, inner: "_avsim._Run", scenario: Scenario) -> None:
        self._inner = inner
        self.scenario = scenario

    @cached_property
    def timeseries(self) -> Dict[str, np.ndarray]:
        """``timeseries.csv`` (one row per logged physics step) as columns."""
        return dict(self._inner.timeseries())

    @cached_property
    def frames(self) -> Dict[str, np.ndarray]:
        """``frames.csv`` (one row per camera frame) as columns."""
        return dict(self._inner.frames())

    @cached_property
    def stages(self) -> Dict[str, Any]:
        """``stages.csv`` (per-stage pipeline times of a rendered camera) as columns."""
        return dict(self._inner.stages())

    @cached_property
    def summary(self) -> Dict[str, Any]:
        """``summary.json`` as a dict (metrics, stability verdict, the resolved scenario)."""
        return json.loads(self._inner.summary_json())

    @property
    def source(self) -> str:
        """The measurement source (``ideal``, ``rendered+pipeline``, ...)."""
        return self._inner.source

    def save(self, dir: PathLike) -> None:
        """Writes the files of ``avsim run --out DIR`` into ``dir`` (``timeseries.csv``,
        ``frames.csv``, ``stages.csv``, ``summary.json``, plots, ``report.html``; not
        ``animation.gif``), replacing ``dir`` only when complete."""
        self._inner.save(os.fspath(dir))

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"Run({self.scenario.name!r}, stable={s['stable']}, "
            f"rms_error_deg={s['rms_error_deg']:.4g}, frames={s['frames']})"
        )


def run(
    scenario: Union[Scenario, PathLike],
    set: Overrides = None,
    law: Optional[LawLike] = None,
    out: Optional[PathLike] = None,
) -> Run:
    """Runs a scenario (a :class:`Scenario` or a path) to its end.

    ``law``: a Python outer law (see the module help); the scenario then runs with
    ``outer.law = "python"``, its ``kp``, ``ki_per_s`` and ``[outer.params]`` handed to a law
    class in its :class:`LawContext`. An exception raised by the law stops the run after that
    step and is raised here. ``out``: also write the run's files there (:meth:`Run.save`).
    """
    sc = _scenario(scenario, set, law)
    r = Run(_avsim.run(sc._inner, law), sc)
    if out is not None:
        r.save(out)
    return r


class Loop:
    """The closed loop of one scenario, stepped from Python.

    ``step()`` runs one physics step, ``run_until(t)`` runs (without the GIL) to the step
    nearest ``t``; between them the state is readable: ``time_s``, ``pose``, ``setpoints``,
    ``axes()``, ``measurement_in_use()``, ``in_flight()``, ``frame_stats()``,
    ``last_images()``. ``result()`` ends it and gives the :class:`Run` so far.

    While ``step``, ``run_until`` or ``run`` is running, the loop cannot be read or stepped:
    a law or callback that touches its own loop (or another thread meanwhile) gets a
    ``RuntimeError``, never a hang. Ctrl-C interrupts a long ``run_until`` or ``run``
    (``KeyboardInterrupt``), leaving the loop where it stopped.
    """

    def __init__(
        self,
        scenario: Union[Scenario, PathLike],
        set: Overrides = None,
        law: Optional[LawLike] = None,
    ) -> None:
        self.scenario = _scenario(scenario, set, law)
        self._inner = _avsim._Loop(self.scenario._inner, law)

    def step(self) -> bool:
        """One physics step; False once the run has ended (its last step, or a divergence)."""
        return self._inner.step()

    def run_until(self, t_s: float) -> None:
        """Runs the steps before the one nearest ``t_s`` (or to the end)."""
        self._inner.run_until(float(t_s))

    def run(self) -> Run:
        """Runs to the end and returns the :class:`Run`."""
        self._inner.run()
        return self.result()

    def result(self) -> Run:
        """The run so far; the loop cannot be stepped afterwards."""
        return Run(self._inner.result(), self.scenario)

    @property
    def time_s(self) -> float:
        """Simulated time of the state, s (the time of the next step)."""
        return self._inner.time_s

    @property
    def step_index(self) -> int:
        """Index of the next physics step."""
        return self._inner.step_index

    @property
    def total_steps(self) -> int:
        """Physics steps of the whole run."""
        return self._inner.total_steps

    @property
    def finished(self) -> bool:
        return self._inner.finished

    @property
    def pose(self) -> Tuple[float, float, float]:
        """Head pose now: (pan rad, tilt rad, zoom)."""
        return self._inner.pose

    def pose_at(self, t_s: float) -> Tuple[float, float, float]:
        """Head pose at an earlier time of the run (as far back as the exposure needs)."""
        return self._inner.pose_at(float(t_s))

    @property
    def setpoints(self) -> Tuple[float, float, float]:
        """Setpoints in force: (pan rad, tilt rad, zoom)."""
        return self._inner.setpoints

    def axes(self) -> List[Dict[str, Any]]:
        """Per axis: position, integral, motor_speed, current, saturated."""
        return self._inner.axes()

    def measurement_in_use(self) -> Optional[Dict[str, Any]]:
        """The measurement the outer loop last received, or None."""
        return self._inner.measurement_in_use()

    def in_flight(self) -> List[Tuple[int, int, int, float]]:
        """Frames captured, not arrived: (frame, capture step, arrival step, latency s)."""
        return self._inner.in_flight()

    def frame_stats(self) -> Dict[str, Any]:
        """Frame counters so far: frames, dropped, lost, stale, first_arrival_s."""
        return self._inner.frame_stats()

    def object_at(self, t_s: float) -> Tuple[float, float, float]:
        """The object's centre at ``t_s``, m."""
        return self._inner.object_at(float(t_s))

    def last_images(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """The last rendered stereo pair (``(H, W, 3)`` uint8), None for the ideal camera."""
        return self._inner.last_images()

    def __repr__(self) -> str:
        return f"Loop({self.scenario.name!r}, t={self.time_s:.6g} s)"


def render(
    scenario: Union[Scenario, PathLike],
    at: float,
    set: Overrides = None,
    law: Optional[LawLike] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """Runs the closed loop to ``at`` seconds and renders the stereo pair the head sees there
    (as ``avsim render --at T --no-marks``): ``(left, right)``, each ``(H, W, 3)`` uint8."""
    sc = _scenario(scenario, set, law)
    left, right = _avsim.render(sc._inner, float(at), law)
    return left, right


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric(v: Any) -> Any:
    """JSON as returned by the commands, with numeric lists as numpy arrays (``null`` in a
    float list becomes NaN: an infinite margin; see the report's ``notes``)."""
    if isinstance(v, dict):
        return {k: _numeric(x) for k, x in v.items()}
    if isinstance(v, list):
        if v and all(_is_number(x) or x is None for x in v) and any(_is_number(x) for x in v):
            if all(isinstance(x, int) and not isinstance(x, bool) for x in v):
                return np.array(v, dtype=np.int64)
            return np.array([np.nan if x is None else x for x in v], dtype=np.float64)
        if v and all(isinstance(x, list) for x in v):
            arr = [_numeric(x) for x in v]
            if all(isinstance(a, np.ndarray) and a.dtype == np.float64 for a in arr) and (
                len({a.shape for a in arr}) == 1
            ):
                return np.vstack(arr)
            return arr
        return [_numeric(x) for x in v]
    return v


def columns(records: Iterable[Mapping[str, Any]]) -> Dict[str, Any]:
    """A list of JSON records as columns: nested dicts flattened with dots (``metrics.
    rms_error_deg``); numbers as numpy arrays (``float64`` with NaN for a missing or ``null``
    value, ``int64``/``uint64`` for whole numbers), flags as ``bool`` arrays, anything else as
    a list."""
    records = list(records)
    flat: List[Dict[str, Any]] = []
    keys: Dict[str, None] = {}

    def walk(prefix: str, v: Any, out: Dict[str, Any]) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                walk(f"{prefix}{k}.", x, out)
        else:
            out[prefix[:-1]] = v

    for r in records:
        row: Dict[str, Any] = {}
        walk("", r, row)
        flat.append(row)
        for k in row:
            keys.setdefault(k, None)
    out: Dict[str, Any] = {}
    for k in keys:
        vals = [row.get(k) for row in flat]
        present = [x for x in vals if x is not None]
        if present and all(isinstance(x, bool) for x in present) and len(present) == len(vals):
            out[k] = np.array(vals, dtype=bool)
        elif present and all(_is_number(x) for x in present):
            if all(isinstance(x, int) for x in present) and len(present) == len(vals):
                big = max(present) >= 2**63
                out[k] = np.array(vals, dtype=np.uint64 if big else np.int64)
            else:
                out[k] = np.array([np.nan if x is None else x for x in vals], dtype=np.float64)
        else:
            out[k] = vals
    return out


def analyze(
    scenario: Union[Scenario, PathLike],
    axis: str = "pan",
    delays: Optional[Sequence[float]] = None,
    pade_order: int = 3,
    latency: Optional[Sequence[float]] = None,
    set: Overrides = None,
    out: Optional[PathLike] = None,
    camera: Optional[str] = None,
) -> Dict[str, Any]:
    """The frequency-domain analysis of one axis loop: what ``avsim analyze --json`` prints
    (margins with the exact delay, delay margin, Pade critical delay, sampled-data limits,
    jitter margins, random-latency verdict, ``points`` per delay), numeric lists as numpy
    arrays. ``delays``: dead times to analyse, s (default: the scenario's latency);
    ``latency``: latency samples, s, for the random-latency section (``--latency FILE``);
    ``out``: also write the files of ``--out DIR``; ``camera``: ``"left"`` or ``"right"`` of a
    two-camera head (``--camera``); ``axis="vergence"``: a vergence head's vergence loop."""
    sc = _scenario(scenario, set)
    text = _avsim.analyze(
        sc._inner,
        axis,
        None if delays is None else [float(d) for d in delays],
        int(pade_order),
        None if latency is None else [float(x) for x in np.asarray(latency).ravel()],
        None if out is None else os.fspath(out),
        camera,
    )
    return _numeric(json.loads(text))


def _vary_texts(vary: Union[Mapping[str, Any], Sequence[str]]) -> List[str]:
    if isinstance(vary, str):
        return [vary]
    if isinstance(vary, Mapping):
        texts = []
        for key, spec in vary.items():
            if isinstance(spec, str):
                texts.append(f"{key}={spec}")
            else:
                items = np.asarray(spec).tolist() if isinstance(spec, np.ndarray) else list(spec)
                texts.append(f"{key}=" + ",".join(json.dumps(x) for x in items))
        return texts
    return [str(v) for v in vary]


def sweep(
    scenarios: Union[Scenario, PathLike, Sequence[Union[Scenario, PathLike]]],
    vary: Union[Mapping[str, Any], Sequence[str]] = (),
    set: Overrides = None,
    critical: bool = False,
    tol: Optional[float] = None,
    critical_max: float = 2.0,
    growth_threshold: float = 0.0,
    axis: str = "pan",
    budget: Optional[PathLike] = None,
    threads: Optional[int] = None,
    out: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """A parameter sweep: what ``avsim sweep --json`` prints (``sweep.json``), numeric lists
    as numpy arrays. ``vary``: ``{key: "start:stop:step" or [v1, v2, ...]}`` or ``--vary``
    texts; several keys make a grid, the first outermost. ``critical``: search the stability
    boundary in ``latency.tau_s`` by bisection. Runs on ``threads`` worker threads (default:
    one per core) without the GIL. ``out``: also write the sweep's files there."""
    if isinstance(scenarios, (str, os.PathLike, Scenario)):
        scenarios = [scenarios]
    paths, sets = [], []
    for s in scenarios:
        if isinstance(s, Scenario):
            paths.append(s.path)
            sets.append(tuple(s.overrides))
        else:
            paths.append(os.fspath(s))
            sets.append(())
    if len({x for x in sets}) > 1:
        raise InputError("sweep: the scenarios carry different overrides; give them as set=")
    base = list(sets[0]) if sets else []
    extra = _avsim_set_texts(set)
    text = _avsim.sweep(
        paths,
        _vary_texts(vary),
        base + extra if (base or extra) else None,
        bool(critical),
        tol,
        float(critical_max),
        float(growth_threshold),
        axis,
        None if budget is None else os.fspath(budget),
        threads,
        None if out is None else os.fspath(out),
    )
    return _numeric(json.loads(text))


def _avsim_set_texts(set: Overrides) -> List[str]:
    """Overrides as ``key=value`` texts (a dict's values in TOML form)."""
    if set is None:
        return []
    if isinstance(set, Mapping):
        return [f"{k}={_toml_value(v)}" for k, v in set.items()]
    return [str(s) for s in set]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if not isinstance(v, float) or np.isfinite(v) else ("nan" if np.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, os.PathLike):
        return json.dumps(os.fspath(v))
    if isinstance(v, np.ndarray) or isinstance(v, np.generic):
        return _toml_value(v.tolist())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise InputError(f"cannot use {v!r} as a scenario value")


@dataclass
class BatchResult:
    """A finished Monte Carlo batch.

    ``summary``: ``summary.json`` (what ``avsim batch --json`` prints); ``records``: the lines
    of ``runs.jsonl`` as dicts, in run order; ``runs``: the same as columns
    (:func:`columns`: ``run``, ``seed``, ``stable``, ``verdict``, ``values.<key>``,
    ``metrics.<name>``, ...); ``out``: the batch directory, or None when it was temporary.
    """

    summary: Dict[str, Any]
    records: List[Dict[str, Any]]
    runs: Dict[str, Any]
    out: Optional[str]


def batch(
    scenario: Union[Scenario, PathLike],
    runs: Optional[int] = None,
    threads: Optional[int] = None,
    set: Overrides = None,
    shard: Optional[str] = None,
    out: Optional[PathLike] = None,
    plots: bool = False,
) -> BatchResult:
    """A Monte Carlo batch over the scenario's ``[monte_carlo]`` distributions, as
    ``avsim batch``: ``runs`` (default ``monte_carlo.runs``) on ``threads`` worker threads
    (default: one per core; results do not depend on it), without the GIL. ``out``: the
    batch directory (created, or resumed); without it the batch runs in a temporary one.
    ``shard``: ``"I/N"`` as ``--shard``. ``plots``: draw ``histograms.png``."""
    if isinstance(scenario, Scenario):
        path, base = scenario.path, scenario.overrides
    else:
        path, base = os.fspath(scenario), []
    texts = base + _avsim_set_texts(set)

    def go(dir: str) -> BatchResult:
        summary = json.loads(
            _avsim.batch(path, dir, runs, threads, texts or None, shard, bool(plots))
        )
        with open(os.path.join(dir, "runs.jsonl"), encoding="utf-8") as f:
            records = [json.loads(line) for line in f if line.strip()]
        return BatchResult(_numeric(summary), records, columns(records), None)

    if out is not None:
        r = go(os.fspath(out))
        r.out = os.fspath(out)
        return r
    with tempfile.TemporaryDirectory(prefix="avsim-batch-") as tmp:
        return go(os.path.join(tmp, "batch"))
