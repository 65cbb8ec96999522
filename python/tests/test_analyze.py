"""avsim.analyze against python-control: the margins of the paper's loop, computed here from
the scenario's parameters with a high-order Pade approximant of the dead-time."""

import control
import numpy as np
import pytest

import avsim
from conftest import SCENARIOS

# Pade order of the reference. The approximant's phase error at the crossovers (w tau ~ 1.3)
# falls like (w tau)^(2n+1) / (2n)!^2, far below 1e-9 at n = 8 (the test measures it at the
# crossovers it compares: below 1e-12 rad); higher orders only add ill-conditioned
# coefficients (tau^n).
PADE_ORDER = 8
# The tolerance, from the quantities' accuracy: avsim refines the crossover frequencies to
# 1e-13 relative (`MarginOptions::xtol_rel`, its documented accuracy) on the exact delay;
# python-control's crossovers are the polished roots of the rational loop's polynomials, exact
# to rounding, and the approximant's own phase error is measured below. Each margin is a
# smooth function of its crossover with slopes of order 1 to 100 here, so both sides agree to
# ~1e-11 (measured: 3e-14 at most); 1e-9 relative (absolute below 1) leaves a wide margin.
REL = 1e-9
PADE_PHASE_TOL_RAD = 1e-12


def close(a, b):
    return abs(a - b) <= REL * max(1.0, abs(b))


def pade_phase_error(tau, w):
    num, den = control.pade(tau, PADE_ORDER)
    z = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    return abs(np.angle(z * np.exp(1j * w * tau)))


def reference_margins(sc, tau):
    d = sc.to_dict()
    pan = d["axes"]["pan"]
    kc, tc, km, tm = pan["kc"], pan["tc_s"], pan["km"], pan["tm_s"]
    kp = d["outer"]["kp"]
    s = control.tf("s")
    r = kc * (1 + tc * s) / (tc * s)
    p = km / (1 + tm * s)
    gcl = control.feedback(r * p, 1)
    num, den = control.pade(tau, PADE_ORDER)
    loop = kp * gcl * control.tf(num, den)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(loop, returnall=False)
    return 20 * np.log10(gm), pm, wpc, wgc


@pytest.mark.parametrize("tau", [0.1, 0.6])
def test_margins_equal_python_control(tau):
    sc = avsim.load(SCENARIOS / "paper_step.toml")
    report = avsim.analyze(sc, delays=[tau])
    (point,) = report["points"]
    gm_db, pm_deg, wpc, wgc = reference_margins(sc, tau)
    assert point["delay_s"] == tau
    # the reference's modelling error where it matters is negligible against REL
    for w in (wgc, wpc):
        assert pade_phase_error(tau, w) < PADE_PHASE_TOL_RAD, w
    assert close(point["gain_margin_db"], gm_db), (point["gain_margin_db"], gm_db)
    assert close(point["phase_margin_deg"], pm_deg), (point["phase_margin_deg"], pm_deg)
    assert close(point["phase_crossover_rad_s"], wpc), (point["phase_crossover_rad_s"], wpc)
    assert close(point["gain_crossover_rad_s"], wgc), (point["gain_crossover_rad_s"], wgc)
    # the delay margin: PM / w_gc, both from the reference
    dm = np.radians(pm_deg) / wgc
    assert close(point["delay_margin_s"], dm), (point["delay_margin_s"], dm)


def test_analyze_json_shape_and_numpy_columns(tmp_path):
    report = avsim.analyze(SCENARIOS / "paper_step.toml", delays=[0.1, 0.6], out=tmp_path / "a")
    assert report["axis"] == "pan"
    assert isinstance(report["open_loop_den"], np.ndarray)
    assert report["open_loop_den"].dtype == np.float64
    assert abs(report["delay_margin_s"] - 0.9897) < 1e-4
    assert [p["delay_s"] for p in report["points"]] == [0.1, 0.6]
    assert (tmp_path / "a" / "report.html").is_file()


def test_analyze_bad_axis_is_input_error():
    with pytest.raises(avsim.InputError, match="axis"):
        avsim.analyze(SCENARIOS / "paper_step.toml", axis="roll")


def test_analyze_refuses_out_of_range_inputs_naming_them():
    # issue #25: refused up front as InputError (never a panic, never a hang)
    jitter = SCENARIOS / "paper_jitter.toml"
    with pytest.raises(avsim.InputError, match="no latency values"):
        avsim.analyze(jitter, latency=[])
    with pytest.raises(avsim.InputError, match=r"latency value 1 of 1 = 1e300"):
        avsim.analyze(jitter, latency=[1e300])
    with pytest.raises(avsim.InputError, match=r"latency value 2 of 2 = 10001"):
        avsim.analyze(jitter, latency=[0.3, 10001.0])
    with pytest.raises(avsim.InputError, match=r"outer\.kp = 1e300"):
        avsim.analyze(SCENARIOS / "paper_step.toml", set={"outer.kp": 1e300}, delays=[0.1])


def test_analyze_answers_a_negligible_delay_with_notes():
    report = avsim.analyze(SCENARIOS / "paper_step.toml", delays=[1e-300])
    point = report["points"][0]
    assert abs(point["delay_margin_s"] - 0.98966) < 1e-4
    assert point["pade"] is None
    assert any("pade = null" in n for n in report["notes"])
