#!/usr/bin/env python3
"""Reference values for the Smith predictor analysis (sim/src/analysis/smith.rs).

The paper's loop (Kc Km = 0.5, Tc = 0.2 s, Tm = 1 s) behind a Smith predictor with
C = kp = 1 and the model k Gcl e^{-s tau_m}. Independently of avsim's crossing argument, the
closed loop's stability is decided here from the poles of the loop with both delays replaced
by Pade approximants (python-control `pade`, order 10; order 14 must agree), and the ends of
the stable interval of plant delays around tau_m are found by bisection on that verdict.
Writes tests/fixtures/analysis/smith.json.

    python3 -m venv /work/venv && /work/venv/bin/pip install control scipy numpy
    /work/venv/bin/python tools/make_smith_fixtures.py
"""
import json
import os

import control as ct
import numpy as np

gcl = ct.feedback(ct.tf([0.5 * 0.2, 0.5], [0.2, 0]) * ct.tf([1.0], [1.0, 1.0]), 1)
C = ct.tf([1.0], [1.0])


def stable(k, tau_m, tau, order):
    def delay(t):
        if t == 0:
            return ct.tf([1.0], [1.0])
        n, d = ct.pade(t, order)
        return ct.tf(n, d)

    # u = C (e + k Gcl (e^{-s tau_m} - 1) u), e = r - Gcl e^{-s tau} u
    inner = ct.feedback(C, k * gcl * (1 - delay(tau_m)))
    loop = ct.feedback(inner * gcl * delay(tau), 1)
    poles = ct.poles(ct.minreal(loop, verbose=False))
    return bool(np.all(poles.real < -1e-9))


def verdict(k, tau_m, tau):
    a, b = stable(k, tau_m, tau, 10), stable(k, tau_m, tau, 14)
    if a != b:
        raise SystemExit(f"Pade orders disagree at k={k} tau_m={tau_m} tau={tau}")
    return a


def edge(k, tau_m, lo, hi):
    # verdict(lo) != verdict(hi)
    # near the edge the two orders may disagree within their own error: bisect on order 14
    s_lo = stable(k, tau_m, lo, 14)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stable(k, tau_m, mid, 14) == s_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


cases = []
for k, tau_m in [(1.0, 2.0), (1.0, 1.0), (0.8, 1.5), (1.25, 1.5), (1.0, 0.5)]:
    assert verdict(k, tau_m, tau_m)
    # scan for the nearest changes of verdict on either side
    grid = np.linspace(0.0, 3.0 * tau_m + 2.0, 301)
    hi = None
    prev = tau_m
    for t in grid[grid > tau_m]:
        if not verdict(k, tau_m, t):
            hi = edge(k, tau_m, prev, t)
            break
        prev = t
    lo = 0.0
    prev = tau_m
    for t in grid[grid < tau_m][::-1]:
        if not verdict(k, tau_m, t):
            lo = edge(k, tau_m, t, prev)
            break
        prev = t
    cases.append({"k": k, "tau_m": tau_m, "lo": lo, "hi": hi})
    print(cases[-1])

out = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "analysis", "smith.json")
with open(out, "w") as f:
    json.dump(
        {
            "generator": "tools/make_smith_fixtures.py (python-control %s)" % ct.__version__,
            "loop": "paper: Kc Km 0.5, Tc 0.2 s, Tm 1 s, C = kp = 1",
            "cases": cases,
        },
        f,
        indent=1,
    )
    f.write("\n")
