"""A Python outer law runs the same loop as the built-in ones."""

import numpy as np
import pytest

import avsim
from conftest import SCENARIOS


def same_run(a, b):
    """Every column equal, but the pipeline's wall-clock time per frame (`processing_s`)."""
    for name in avsim.TIMESERIES_COLUMNS:
        x, y = a.timeseries[name], b.timeseries[name]
        assert np.array_equal(x, y, equal_nan=x.dtype == np.float64), name
    for name in avsim.FRAMES_COLUMNS:
        if name == "processing_s":
            continue
        x, y = a.frames[name], b.frames[name]
        assert np.array_equal(x, y, equal_nan=x.dtype == np.float64), name


class LookAt:
    """look_at in Python: setpoint = head angle at capture + kp * delayed error."""

    def __init__(self, ctx):
        self.kp = ctx.kp
        self.calls = 0

    def update(self, a):
        self.calls += 1
        if a.error_rad is None:
            return None
        e = a.error_rad
        return (a.pose_at_capture.pan + self.kp * e[0], a.pose_at_capture.tilt + self.kp * e[1])


def test_python_look_at_equals_builtin_ideal_camera():
    set = {"duration_s": 6.0}
    builtin = avsim.run(SCENARIOS / "evi_d70_circle.toml", set=set)
    assert builtin.scenario.law == "look_at"
    python = avsim.run(SCENARIOS / "evi_d70_circle.toml", set=set, law=LookAt)
    assert python.scenario.law == "python"
    same_run(builtin, python)
    # frame drops (one vision worker, lognormal latency) happened in both
    assert python.summary["frames_dropped"] == builtin.summary["frames_dropped"] > 0


def test_python_look_at_equals_builtin_rendered_camera():
    # rendered frames through the real pipeline; a fixed latency keeps both runs deterministic
    set = {"duration_s": 1.2, "outer.law": "look_at", "latency.kind": "fixed", "latency.tau_s": 0.06}
    builtin = avsim.run(SCENARIOS / "rendered_track.toml", set=set)
    assert builtin.source != "ideal"
    kp = builtin.scenario.to_dict()["outer"]["kp"]

    def look_at(a):
        if a.error_rad is None:
            return None
        return (a.pose_at_capture.pan + kp * a.error_rad[0], a.pose_at_capture.tilt + kp * a.error_rad[1])

    python = avsim.run(SCENARIOS / "rendered_track.toml", set=set, law=look_at)
    same_run(builtin, python)
    assert builtin.frames["found"].any()


def test_law_sees_delayed_measurement_and_params():
    seen = []

    class Probe:
        def __init__(self, ctx):
            self.gain = ctx.params["gain"]
            assert ctx.frame_period_s == pytest.approx(0.04)

        def update(self, a):
            seen.append((a.t_s, a.t_capture_s, a.latency_s))
            return None if a.error_rad is None else (self.gain * a.error_rad[0], 0.0)

    sc = avsim.load(SCENARIOS / "paper_step.toml", set={"outer.law": "python", "outer.params.gain": 0.5, "duration_s": 1.0})
    r = avsim.run(sc, law=Probe)
    assert len(seen) > 10
    for t, tc, lat in seen:
        assert lat == 0.1
        assert t - tc == pytest.approx(0.1, abs=1e-9)
    assert np.nanmax(r.timeseries["pan_setpoint_rad"]) > 0


def test_law_exception_is_raised_with_its_traceback():
    def broken(a):
        raise ZeroDivisionError("inside the law")

    with pytest.raises(ZeroDivisionError, match="inside the law"):
        avsim.run(SCENARIOS / "paper_step.toml", law=broken)


def test_law_bad_return_is_type_error():
    with pytest.raises(TypeError, match=r"\(pan, tilt\)"):
        avsim.run(SCENARIOS / "paper_step.toml", law=lambda a: 3.0)


def test_python_scenario_without_law_is_refused():
    sc = avsim.load(SCENARIOS / "paper_step.toml", set={"outer.law": "python"})
    with pytest.raises(avsim.InputError, match="law="):
        avsim.run(sc)


def test_loop_steps_with_state_and_tick():
    ticks = []

    class WithTick:
        def update(self, a):
            return None

        def tick(self, t, pose):
            ticks.append(t)
            return (0.01, 0.0) if t >= 0.5 else None

    lp = avsim.Loop(SCENARIOS / "paper_step.toml", set={"duration_s": 2.0}, law=WithTick())
    assert lp.time_s == 0.0 and lp.total_steps == 2000
    assert lp.step()
    assert lp.step_index == 1
    lp.run_until(1.0)
    assert lp.time_s == pytest.approx(1.0)
    assert lp.setpoints[0] == 0.01
    assert lp.pose[0] > 0.0
    assert lp.frame_stats()["frames"] == 25
    assert len(lp.axes()) == 3
    assert lp.measurement_in_use()["ok"]
    r = lp.run()
    assert len(ticks) == 2001
    assert len(r.timeseries["t_s"]) == 2001
    with pytest.raises(avsim.InputError):
        lp.step()


def test_loop_matches_run():
    r = avsim.run(SCENARIOS / "paper_step.toml", set={"duration_s": 3.0})
    lp = avsim.Loop(SCENARIOS / "paper_step.toml", set={"duration_s": 3.0})
    while lp.step():
        pass
    same_run(r, lp.result())
