"""Heads whose two cameras move apart (independent PTZ cameras, a vergence head) from Python:
a Python law runs one instance per law the head runs (each camera, or version and vergence),
the per-camera columns match the CLI's CSV, and ``analyze`` takes ``camera=``."""

import csv

import numpy as np
import pytest

import avsim
from conftest import SCENARIOS

IDEAL = {"camera.model": "ideal", "vision.stages": [], "duration_s": 2.0}


class LookAt:
    """look_at in Python; one instance per law (its own state)."""

    instances = 0

    def __init__(self, ctx):
        LookAt.instances += 1
        self.kp = ctx.kp

    def update(self, a):
        if a.error_rad is None:
            return None
        e = a.error_rad
        return (a.pose_at_capture.pan + self.kp * e[0], a.pose_at_capture.tilt + self.kp * e[1])


def without_predictor(name, tmp_path):
    """The shipped scenario without its `[outer.predictor]` table (a Python law takes none)."""
    text = (SCENARIOS / name).read_text()
    start = text.find("[outer.predictor]")
    if start >= 0:
        end = text.find("\n[", start + 1)
        text = text[:start] + text[end + 1 :]
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", ["evi_d70_pair.toml", "vergence_head.toml"])
def test_a_python_law_runs_each_law_of_a_two_camera_head_as_the_builtin(name, tmp_path):
    path = without_predictor(name, tmp_path)
    builtin = avsim.run(path, set=IDEAL)
    LookAt.instances = 0
    python = avsim.run(path, set=IDEAL, law=LookAt)
    assert LookAt.instances == 2
    for side in ("left", "right"):
        for col in ("pan_rad", "tilt_rad", "gaze_error_rad"):
            key = f"{side}_{col}"
            assert np.array_equal(python.timeseries[key], builtin.timeseries[key]), key
    assert python.summary["cameras"]["right"]["stable"]


def test_per_camera_columns_are_the_csvs(tmp_path):
    r = avsim.run(SCENARIOS / "vergence_head.toml", set=IDEAL)
    r.save(tmp_path)
    with open(tmp_path / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    for key in ("right_pan_rad", "left_saturated", "vergence_depth_m"):
        assert key in r.timeseries, key
        written = [row[key] for row in rows]
        ours = r.timeseries[key]
        assert len(written) == len(ours)
        if ours.dtype == np.float64:
            last = float(written[-1])
            assert last == ours[-1], key
    assert "vergence_depth_m" in r.frames and "left_true_err_x_px" in r.frames
    # the eyes converge on the ball 2.5 m ahead
    assert 2.0 < r.timeseries["vergence_depth_m"][-1] < 3.2


def test_analyze_takes_a_camera():
    right = avsim.analyze(
        SCENARIOS / "evi_d70_pair.toml", camera="right", set={"cameras.right.axes.pan.tm_s": 0.4}
    )
    assert right["camera"] == "right"
    left = avsim.analyze(SCENARIOS / "evi_d70_pair.toml", camera="left")
    assert not np.array_equal(right["open_loop_den"], left["open_loop_den"])
    vergence = avsim.analyze(SCENARIOS / "vergence_head.toml", axis="vergence")
    assert vergence["axis"] == "vergence"
    with pytest.raises(avsim.InputError, match="camera: unknown camera"):
        avsim.analyze(SCENARIOS / "evi_d70_pair.toml", camera="middle")


def test_render_runs_a_python_law_per_law_of_the_head(tmp_path):
    path = without_predictor("vergence_head.toml", tmp_path)
    builtin = avsim.render(path, 0.5)
    LookAt.instances = 0
    left, right = avsim.render(path, 0.5, law=LookAt)
    assert LookAt.instances == 2
    assert left.shape == (480, 640, 3) and right.shape == left.shape
    # the same loop, so the same pose, so the same pixels
    assert np.array_equal(left, builtin[0]) and np.array_equal(right, builtin[1])
    assert not np.array_equal(left, right)
