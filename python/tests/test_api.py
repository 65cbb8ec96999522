"""Scenarios, render, sweep, help texts."""

import numpy as np
import pytest

import avsim
from conftest import SCENARIOS


def test_scenario_to_dict_and_with_set():
    sc = avsim.load(SCENARIOS / "paper_step.toml")
    d = sc.to_dict()
    assert d["name"] == "paper_step"
    assert d["latency"]["tau_s"] == 0.1
    s2 = sc.with_set({"latency.tau_s": 0.3, "axes.pan.kc": 0.8})
    assert s2.to_dict()["latency"]["tau_s"] == 0.3
    assert s2.to_dict()["axes"]["pan"]["kc"] == 0.8
    assert s2.hash != sc.hash
    assert sc.to_dict()["latency"]["tau_s"] == 0.1
    # a list of --set texts means the same
    s3 = sc.with_set(["latency.tau_s=0.3", "axes.pan.kc=0.8"])
    assert s3.hash == s2.hash
    assert "python" in avsim.laws() and "look_at" in avsim.laws()


def test_render_gives_uint8_pairs():
    left, right = avsim.render(SCENARIOS / "rendered_track.toml", at=0.2)
    d = avsim.load(SCENARIOS / "rendered_track.toml").to_dict()
    h, w = d["camera"]["height_px"], d["camera"]["width_px"]
    assert left.shape == right.shape == (h, w, 3)
    assert left.dtype == np.uint8
    assert left.std() > 1.0
    assert not np.array_equal(left, right)


def test_sweep_returns_sweep_json_with_arrays(tmp_path):
    res = avsim.sweep(
        SCENARIOS / "paper_step.toml",
        vary={"latency.tau_s": [0.1, 0.5, 1.5]},
        set={"duration_s": 30.0},
        threads=2,
        out=tmp_path / "sw",
    )
    assert len(res["points"]) == 3
    stable = [p["stable"] for p in res["points"]]
    assert stable[0] and not stable[-1]
    assert (tmp_path / "sw" / "sweep.json").is_file()


def test_help_texts():
    for f in [avsim.load, avsim.run, avsim.analyze, avsim.sweep, avsim.batch, avsim.render, avsim.Loop]:
        assert f.__doc__ and len(f.__doc__) > 40, f
    assert "Python outer law" in avsim.__doc__


def test_bad_threads_is_input_error():
    with pytest.raises(avsim.InputError, match="thread"):
        avsim.batch(SCENARIOS / "paper_step.toml", runs=1, threads=0)


def test_analyze_of_a_python_law_says_it_has_no_linear_form():
    with pytest.raises(avsim.InputError, match="law `python` has no linear model"):
        avsim.analyze(SCENARIOS / "paper_step.toml", set={"outer.law": "python"}, delays=[0.1])


def test_a_sweep_grid_past_its_point_limit_is_an_input_error_at_once(tmp_path):
    # issue 24: the product of the lists is checked before anything is built (was: a 60 GB
    # allocation); the message names the factors and the limit
    with pytest.raises(avsim.InputError, match=r"2\.5e9 points .* limit of 100000 points"):
        avsim.sweep(
            SCENARIOS / "paper_sweep.toml",
            vary=["outer.kp=1:50000:1", "latency.tau_s=0:49999:1"],
            out=tmp_path / "sw",
        )
    assert not (tmp_path / "sw").exists()


def test_array_values_can_be_swept(tmp_path):
    # issue 24: a list of arrays is split only at the commas between them, as the CLI's --vary
    for vary in (
        {"head.position_m": [[0, 0, 1], [0, 0, 2]]},
        ["head.position_m=[0,0,1],[0,0,2]"],
    ):
        res = avsim.sweep(
            SCENARIOS / "paper_step.toml",
            vary=vary,
            set={"duration_s": 0.5},
            threads=1,
        )
        assert len(res["points"]) == 2, vary
