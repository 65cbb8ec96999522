#!/usr/bin/env python3
"""Independent reference data for the Rust loop analysis (sim::analysis).

Made with: Python 3.11.7, control 0.10.2, scipy 1.17.1, numpy 2.4.6
(`pip install control==0.10.2 scipy==1.17.1 numpy==2.4.6`).

Run from the repository root:  python3 tools/make_analysis_fixtures.py
Writes tests/fixtures/analysis/{margins,pade,step}.json and tests/fixtures/paper_step.json.

Independence: nothing here calls the Rust code or copies its algorithms.
  * exact-delay crossovers: scipy brentq on Im L(jw) (phase) on a dense log+linear grid
    and python-control's polynomial method for |L| = 1 (the delay does not change |L|);
  * delay-free and Pade loops: python-control stability_margins (poly method);
  * closed-loop stability with delay: roots of the order-12 Pade closed loop (numpy);
  * Pade critical delay: scan + scipy brentq on the largest real part of numpy roots;
  * exact-delay step: method of steps with scipy solve_ivp (DOP853, rtol 1e-12);
  * Pade-10 step and step_info: python-control.
"""
import json
import math
import os

import control as ct
import numpy as np
import scipy
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
OUT = os.path.join(ROOT, "tests", "fixtures", "analysis")
TWO_PI = 2.0 * math.pi


def sig(x, n=15):
    """Round for compact JSON while keeping far more digits than any test tolerance."""
    if x is None:
        return None
    x = float(x)
    if not math.isfinite(x):
        return None
    return float(f"{x:.{n}g}")


# ---------------------------------------------------------------- loop construction
def gcl_pt1(kc, tc, km, tm):
    r = ct.tf([kc * tc, kc], [tc, 0.0])
    p = ct.tf([km], [tm, 1.0])
    return ct.feedback(r * p, 1)


def gcl_dc(kc, tc, r_ohm, l_h, ke, kt, j, b, n, kv):
    s = ct.tf("s")
    pv = kt / (n * s * ((l_h * s + r_ohm) * (j * s + b) + kt * ke))
    peff = ct.feedback(pv, kv * s)
    r = ct.tf([kc * tc, kc], [tc, 0.0])
    return ct.feedback(r * peff, 1)


def outer_tf(outer, scale):
    law = outer["law"]
    if law == "paper":
        return ct.tf([outer["kp"] * scale], [1.0])
    if law == "look_at":
        return ct.tf([outer["kp"] * scale - 1.0], [1.0])
    if law == "pi":
        return ct.tf([outer["kp"] * scale, outer["ki_per_s"] * scale], [1.0, 0.0])
    raise ValueError(law)


def model_g0(model):
    inner = model["inner"]
    if inner["drive"] == "pt1":
        g = gcl_pt1(inner["kc"], inner["tc_s"], inner["km"], inner["tm_s"])
    else:
        d = inner
        g = gcl_dc(d["kc"], d["tc_s"], d["r_ohm"], d["l_h"], d["ke"], d["kt"], d["j"],
                   d["b"], d["n"], d["kv"])
    return outer_tf(model["outer"], model.get("error_scale", 1.0)) * g


def numden(g):
    num = np.atleast_1d(np.squeeze(g.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(g.den[0][0])).astype(float)
    return num, den


# ---------------------------------------------------------------- exact-delay reference
def L_exact(num, den, tau, w):
    s = 1j * np.asarray(w)
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * tau)


def corners(num, den, tau):
    r = np.concatenate([np.roots(num) if len(num) > 1 else [], np.roots(den)])
    c = [abs(z) for z in r if abs(z) > 1e-12]
    if tau > 0:
        c.append(1.0 / tau)
    return c or [1.0]


def gain_crossovers(num, den):
    """|L| = 1 from python-control's polynomial method on the delay-free part."""
    g = ct.tf(num, den)
    if not np.any(num):
        return []
    _, _, _, _, wc, _ = ct.stability_margins(g, returnall=True)
    wc = sorted(float(w) for w in np.atleast_1d(wc) if w > 1e-9)
    return wc


def phase_crossovers(num, den, tau):
    """Frequencies with Im L = 0 and Re L < 0 (exact delay), up to where |L| stays below
    -60 dB relative to min(1, peak)."""
    c = corners(num, den, tau)
    lo, hi = 1e-4 * min(c), 1e4 * max(c)
    wl = np.logspace(math.log10(lo), math.log10(hi), 400000)
    mag = np.abs(L_exact(num, den, 0.0, wl))
    floor = min(1.0, mag.max()) * 1e-3
    above = np.nonzero(mag >= floor)[0]
    top = wl[min(above[-1] + 1, len(wl) - 1)] if above.size else wl[0]
    grid = wl[wl <= top]
    if tau > 0:
        grid = np.union1d(grid, np.linspace(lo, top, int(top * tau / 0.02) + 2))
    im = np.imag(L_exact(num, den, tau, grid))
    out = []
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        f = lambda w: float(np.imag(L_exact(num, den, tau, w)))
        if im[i] == 0.0:
            w = grid[i]
        else:
            w = brentq(f, grid[i], grid[i + 1], xtol=1e-300, rtol=1e-15, maxiter=500)
        if np.real(L_exact(num, den, tau, w)) < 0:
            if not out or abs(out[-1] - w) > 1e-12 * w:
                out.append(float(w))
    return out, float(lo), float(top)


def pade_char(num, den, tau, r):
    if tau == 0:
        return np.polyadd(den, num)
    pn, pd = ct.pade(tau, r)
    return np.polyadd(np.polymul(den, pd), np.polymul(num, pn))


def max_re(p):
    p = np.trim_zeros(np.asarray(p, float), "f")
    return max(np.roots(p).real) if len(p) > 1 else -np.inf


def exact_margins(num, den, tau):
    wc = gain_crossovers(num, den)
    wpc, lo, top = phase_crossovers(num, den, tau)
    gm_list = [1.0 / abs(L_exact(num, den, tau, w)) for w in wpc]
    pm_list, dm_list, cross = [], [], []
    for w in wc:
        ang = float(np.angle(L_exact(num, den, tau, w)))
        pm_list.append(float(np.remainder(math.degrees(ang), 360.0) - 180.0))
        lag = float(np.remainder(ang + math.pi, TWO_PI)) or TWO_PI
        dm_list.append(lag / w)
        # delays (total) at which a root crosses the axis at this w
        lag0 = float(np.remainder(np.angle(L_exact(num, den, 0.0, w)) + math.pi, TWO_PI)) or TWO_PI
        cross.append(lag0 / w)
    # stability with delay: Pade order 12 closed loop; unreliable near a crossing delay
    stable = bool(max_re(pade_char(num, den, tau, 12)) < 0)
    reliable = True
    for w, t0 in zip(wc, cross):
        k = round((tau - t0) / (TWO_PI / w))
        for kk in (k - 1, k, k + 1):
            tk = t0 + kk * TWO_PI / w
            if tk > 0 and abs(tau - tk) < 0.02 * tk:
                reliable = False
    if gm_list:
        i = int(np.argmin(np.abs(np.log(gm_list))))
        gm, wgm = gm_list[i], wpc[i]
    else:
        gm, wgm = None, None
    if pm_list:
        i = int(np.argmin(np.abs(pm_list)))
        pm, wpm = pm_list[i], wc[i]
    else:
        pm, wpm = None, None
    if not stable:
        dm = 0.0
    elif dm_list:
        dm = min(dm_list)
    else:
        dm = None  # infinite
    return {
        "gain_crossovers": [sig(w) for w in wc],
        # with a delay there are many: keep the first 25 and the count within the range
        "phase_crossovers": [sig(w) for w in wpc[:25]],
        "phase_crossover_count": len(wpc),
        "phase_crossover_range": [sig(lo), sig(top)],
        "gain_margin": sig(gm), "phase_crossover_w": sig(wgm),
        "phase_margin_deg": sig(pm), "gain_crossover_w": sig(wpm),
        "delay_margin_s": sig(dm),
        "stable": stable, "stable_reliable": reliable,
    }


def critical_delay(num, den):
    """Total delay at which the loop first loses stability (exact): min PM_i/w_i at tau=0."""
    if max_re(np.polyadd(den, num)) >= 0:
        return 0.0
    wc = gain_crossovers(num, den)
    if not wc:
        return None
    lags = []
    for w in wc:
        lag = float(np.remainder(np.angle(L_exact(num, den, 0.0, w)) + math.pi, TWO_PI)) or TWO_PI
        lags.append(lag / w)
    return min(lags)


def pade_critical(num, den, r, exact):
    """Scan tau, then brentq on the largest closed-loop real part (numpy roots)."""
    f = lambda t: max_re(pade_char(num, den, t, r))
    if f(0.0) >= 0:
        return 0.0
    t_prev, t = 0.0, 0.0
    while t < 100 * exact:
        t = t + max(exact / 200, 0.005 * t)
        if f(t) >= 0:
            return brentq(f, t_prev, t, xtol=1e-14, rtol=1e-14)
        t_prev = t
    return None


# ---------------------------------------------------------------- cases
def structured(name, inner, outer, tau, scale=1.0):
    return {"name": name, "model": {"inner": inner, "outer": outer, "error_scale": scale},
            "tau": tau}


def pt1(kc, tc, km, tm):
    return {"drive": "pt1", "kc": kc, "tc_s": tc, "km": km, "tm_s": tm}


def make_cases():
    rng = np.random.default_rng(20240611)
    cases = []
    paper = pt1(0.5, 0.2, 1.0, 1.0)
    for tau in (0.0, 0.1, 0.3, 0.6):
        cases.append(structured(f"paper_tau{tau}", paper, {"law": "paper", "kp": 1.0}, tau))
    for i in range(24):
        kc = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
        km = float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
        tc = float(np.exp(rng.uniform(np.log(0.05), np.log(2.0))))
        tm = float(np.exp(rng.uniform(np.log(0.1), np.log(3.0))))
        kp = float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
        tau = float(rng.uniform(0.0, 1.0)) if i % 6 else 0.0
        cases.append(structured(f"random{i:02d}", pt1(kc, tc, km, tm),
                                {"law": "paper", "kp": kp}, tau))
    # resonant inner loop: |L| crosses 1 twice
    cases.append(structured("resonant_two_crossovers", pt1(1.0, 0.01, 1.0, 1.0),
                            {"law": "paper", "kp": 0.5}, 0.05))
    # pure integrator in the loop: outer PI
    cases.append(structured("pi_integrator", paper,
                            {"law": "pi", "kp": 0.5, "ki_per_s": 0.3}, 0.2))
    # look_at: characteristic 1 + (kp - 1) Gcl e^{-s tau}
    cases.append(structured("look_at_kp0.5_negative_gain", paper, {"law": "look_at", "kp": 0.5}, 0.3))
    cases.append(structured("look_at_kp2.5", paper, {"law": "look_at", "kp": 2.5}, 0.2))
    # zoom-scaled error (calibrated pixel-to-angle at zoom 1, now at zoom 2)
    cases.append(structured("paper_zoom2", paper, {"law": "paper", "kp": 1.0}, 0.1, 2.0))
    dc = {"drive": "dc_motor", "kc": 8.0, "tc_s": 0.3, "r_ohm": 2.0, "l_h": 2e-3, "ke": 0.05,
          "kt": 0.05, "j": 2e-5, "b": 1e-5, "n": 50.0, "kv": 0.5}
    cases.append(structured("dc_motor", dc, {"law": "paper", "kp": 1.0}, 0.15))
    cases.append(structured("dc_motor_pi", dc, {"law": "pi", "kp": 0.8, "ki_per_s": 0.2}, 0.1))
    # generic loops given only by num/den (descending)
    generic = [
        ("no_crossover_at_all", [0.5], [1.0, 1.0], 0.0),
        ("no_gain_crossover_with_delay", [0.5], [1.0, 1.0], 2.0),
        ("integrator_second_order", [2.0], [1.0, 1.0, 0.0], 0.1),
        ("unstable_open_loop_stable", [2.0], [1.0, -1.0], 0.3),
        ("unstable_open_loop_unstable", [2.0], [1.0, -1.0], 0.7),
        ("closed_loop_unstable_at_zero", [0.5], [1.0, -1.0], 0.2),
        ("third_order_tau0", [4.0], [1.0, 3.0, 3.0, 1.0], 0.0),
        ("third_order_tau0.2", [4.0], [1.0, 3.0, 3.0, 1.0], 0.2),
    ]
    for name, num, den, tau in generic:
        cases.append({"name": name, "num": num, "den": den, "tau": tau})
    return cases


def margins_fixture():
    out = []
    for c in make_cases():
        if "model" in c:
            num, den = numden(model_g0(c["model"]))
        else:
            num, den = np.array(c["num"], float), np.array(c["den"], float)
        tau = c["tau"]
        entry = dict(c)
        entry["num"] = [sig(v, 17) for v in num]
        entry["den"] = [sig(v, 17) for v in den]
        entry["exact"] = exact_margins(num, den, tau)
        crit = critical_delay(num, den)
        entry["critical_delay_s"] = sig(crit)
        # G0 response at a few frequencies (checks the Rust model construction)
        ws = [0.1, 1.0, 7.0]
        g = L_exact(num, den, 0.0, ws)
        entry["g0_response"] = [[w, sig(z.real), sig(z.imag)] for w, z in zip(ws, g)]
        # Pade loops: python-control margins of G0 * pade(tau, r) (tau > 0 only)
        entry["pade"] = []
        if tau > 0 and c["name"].startswith(("paper", "random0", "random1", "resonant", "dc")):
            for r in (2, 5):
                pn, pd = ct.pade(tau, r)
                lp = ct.tf(num, den) * ct.tf(pn, pd)
                gm, pm, _, wpc, wgc, _ = ct.stability_margins(lp)
                entry["pade"].append({
                    "order": r,
                    "gain_margin": sig(gm) if np.isfinite(gm) else None,
                    "phase_crossover_w": sig(wpc) if np.isfinite(wpc) else None,
                    "phase_margin_deg": sig(pm) if np.isfinite(pm) else None,
                    "gain_crossover_w": sig(wgc) if np.isfinite(wgc) else None,
                })
        entry["pade_critical"] = []
        if crit is not None and crit > 0 and (c["name"].startswith(("paper_tau0.1", "random0",
                                                                    "resonant", "dc_motor"))):
            for r in (1, 3, 6):
                entry["pade_critical"].append({"order": r,
                                               "critical_delay_s": sig(pade_critical(num, den, r, crit))})
        out.append(entry)
    return out


def pade_fixture():
    tau = 0.7
    rows = []
    for n in range(1, 11):
        num, den = ct.pade(tau, n)
        num = np.asarray(num, float)
        den = np.asarray(den, float)
        # normalise to a unit constant term (python-control makes the s^n term of den 1)
        k = den[-1]
        rows.append({"order": n, "num_desc": [sig(v, 17) for v in num / k],
                     "den_desc": [sig(v, 17) for v in den / k]})
    return {"tau": tau, "normalisation": "constant term of the denominator = 1", "orders": rows}


# ---------------------------------------------------------------- step responses
KC_KM, TC, TM, KP = 0.5, 0.2, 1.0, 1.0


def exact_step(tau, t_out):
    """Method of steps for u(t) = kp (1 - y(t - tau)), y = Gcl u, with scipy DOP853."""
    g = ct.ss(gcl_pt1(KC_KM, TC, 1.0, TM))
    A, B, C = np.asarray(g.A), np.asarray(g.B).ravel(), np.asarray(g.C).ravel()
    segs = []  # (t0, t1, dense sol)
    x = np.zeros(A.shape[0])
    t_end = t_out[-1]
    k = 0
    while k * tau < t_end:
        t0, t1 = k * tau, (k + 1) * tau
        if k == 0:
            f = lambda t, x: A @ x  # u = 0 before the delayed step arrives
        else:
            prev = segs[k - 1][2]
            f = (lambda prev: lambda t, x: A @ x + B * KP * (1.0 - C @ prev(t - tau)))(prev)
        sol = solve_ivp(f, (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-14,
                        dense_output=True)
        segs.append((t0, t1, sol.sol))
        x = sol.y[:, -1]
        k += 1
    y = []
    for t in t_out:
        i = min(int(t / tau), len(segs) - 1)
        y.append(float(C @ segs[i][2](t)))
    return np.array(y)


def info_dict(s):
    return {k: sig(v) for k, v in s.items()}


def step_fixture():
    gcl = gcl_pt1(KC_KM, TC, 1.0, TM)
    t_fine = np.round(np.arange(0, 40000 + 1) * 1e-3, 12)
    t_coarse = t_fine[::50]
    cases, paper_cases = [], []
    for tau in (0.1, 0.3, 0.6):
        pn, pd = ct.pade(tau, 10)
        cl = ct.feedback(KP * gcl * ct.tf(pn, pd), 1)
        _, y = ct.step_response(cl, t_fine)
        y = np.asarray(y).ravel()
        fine_info = ct.step_info(y, t_fine, final_output=0.5)
        yc = y[::50]
        ye = exact_step(tau, t_coarse)
        ye_fine_info = ct.step_info(exact_step(tau, t_fine), t_fine, final_output=0.5)
        # The simulator samples the camera every physics step (1 ms) and holds the setpoint
        # until the next arrival: between 0 and one step of extra delay. Its metrics must lie
        # between the exact-delay references at tau and tau + 1 ms.
        late_info = ct.step_info(exact_step(tau + 1e-3, t_fine), t_fine, final_output=0.5)
        cases.append({
            "tau_s": tau,
            "t": [sig(v, 12) for v in t_coarse],
            "y_pade10": [sig(v, 12) for v in yc],
            "y_exact": [sig(v, 12) for v in ye],
            "pade10_vs_exact_max_abs": sig(np.max(np.abs(yc - ye)), 4),
            "info_pade10_fine_final0.5": info_dict(fine_info),
            "info_exact_fine_final0.5": info_dict(ye_fine_info),
            "info_pade10_coarse_last": info_dict(ct.step_info(yc, t_coarse)),
            "info_pade10_coarse_final0.5_5pct_20_80": info_dict(
                ct.step_info(yc, t_coarse, final_output=0.5, SettlingTimeThreshold=0.05,
                             RiseTimeLimits=(0.2, 0.8))),
        })
        paper_cases.append({
            "tau_s": tau,
            "overshoot_pct": sig(fine_info["Overshoot"], 6),
            "settling_time_s": sig(fine_info["SettlingTime"], 6),
            "final_value": sig(fine_info["SteadyStateValue"], 6),
            "rise_time_s": sig(fine_info["RiseTime"], 6),
            "peak": sig(fine_info["Peak"], 6),
            "peak_time_s": sig(fine_info["PeakTime"], 6),
            "exact_delay": {
                "overshoot_pct": sig(ye_fine_info["Overshoot"], 6),
                "settling_time_s": sig(ye_fine_info["SettlingTime"], 6),
                "rise_time_s": sig(ye_fine_info["RiseTime"], 6),
                "peak": sig(ye_fine_info["Peak"], 6),
                "peak_time_s": sig(ye_fine_info["PeakTime"], 6),
            },
            "exact_delay_plus_1ms": {
                "overshoot_pct": sig(late_info["Overshoot"], 6),
                "settling_time_s": sig(late_info["SettlingTime"], 6),
            },
        })
    paper = {
        "source": "tools/make_analysis_fixtures.py: python-control step_info of the closed loop "
                  "with an order-10 Pade delay on a 1 ms grid, 2 % settling band, 10-90 % rise, "
                  "final value = DC gain 0.5; exact_delay: same metrics of the exact-delay "
                  "response (scipy method of steps); exact_delay_plus_1ms: the exact-delay "
                  "response with tau + 1 ms (one physics step of extra delay)",
        "kc_km": KC_KM, "tc_s": TC, "tm_s": TM, "kp": KP, "step": 1.0,
        "cases": paper_cases,
    }
    return {"kc_km": KC_KM, "tc_s": TC, "tm_s": TM, "kp": KP, "cases": cases}, paper


def main():
    os.makedirs(OUT, exist_ok=True)
    versions = {"control": ct.__version__, "scipy": scipy.__version__, "numpy": np.__version__}
    m = margins_fixture()
    with open(os.path.join(OUT, "margins.json"), "w") as f:
        json.dump({"versions": versions, "cases": m}, f, indent=1)
    with open(os.path.join(OUT, "pade.json"), "w") as f:
        json.dump({"versions": versions, **pade_fixture()}, f, indent=1)
    s, paper = step_fixture()
    with open(os.path.join(OUT, "step.json"), "w") as f:
        json.dump({"versions": versions, **s}, f)
    with open(os.path.join(ROOT, "tests", "fixtures", "paper_step.json"), "w") as f:
        json.dump({**paper, "versions": versions}, f, indent=1)
    print(f"{len(m)} margin cases written")


if __name__ == "__main__":
    main()
