#!/usr/bin/env python3
"""Independent reference data for the timing-aware analysis (sim::analysis::{jitter, timing}).

Made with: Python 3.11, control 0.10.2, scipy 1.17.1, numpy 2.4.6.
Run from the repository root:  python3 tools/make_timing_fixtures.py
Writes tests/fixtures/analysis/timing.json.

Independence: nothing here calls the Rust code or copies its search.
  * jitter margin (Kao & Lincoln 2004): J = 1 / sup_w w |T(jw)|, T = L / (1 + L),
    L = G0 e^{-jw tau0}; the supremum over a dense grid (numpy, 4000 points per decade and
    120 points per ripple period 2 pi / tau0 wherever |G0| > 1e-5, in chunks), the 40 best grid maxima
    refined with scipy.optimize.minimize_scalar (bounded, xatol 1e-14), and the w -> inf
    limit |b_m / a_n| for relative degree one. Only nominally stable loops (tau0 below the
    python-control delay margin) are kept.
  * single-worker sampled-data limit, ideal timing (captures at k T, delay exact): the loop
    is sampled every N = max(1, ceil(tau / T)) frames, h = N T; the transition of
    [x, u_prev] over h from scipy.linalg.expm of the augmented [[A, B], [0, 0]] over h - tau
    and tau; the smallest tau with spectral radius (numpy.linalg.eigvals) >= 1 by a scan of
    T / 50 and scipy brentq on rho - 1 (xtol 1e-12).
"""
import json
import math
import os

import control as ct
import numpy as np
import scipy
from scipy.linalg import expm
from scipy.optimize import brentq, minimize_scalar

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
OUT = os.path.join(ROOT, "tests", "fixtures", "analysis")


def sig(x, n=15):
    if x is None:
        return None
    x = float(x)
    return float(f"{x:.{n}g}") if math.isfinite(x) else None


def gcl_pt1(kc, tc, km, tm):
    r = ct.tf([kc * tc, kc], [tc, 0.0])
    p = ct.tf([km], [tm, 1.0])
    return ct.feedback(r * p, 1)


def numden(g):
    num = np.atleast_1d(np.squeeze(g.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(g.den[0][0])).astype(float)
    return num, den


def delay_margin0(num, den):
    """Continuous critical delay (python-control margins at tau = 0)."""
    g = ct.tf(num, den)
    _, pm, _, _, wgc, _ = ct.stability_margins(g, returnall=True)
    pm = np.atleast_1d(pm)
    wgc = np.atleast_1d(wgc)
    best = math.inf
    for p, w in zip(pm, wgc):
        if w > 1e-9 and np.isfinite(p):
            best = min(best, math.radians(p % 360.0) / w)
    return best


def jitter(num, den, tau):
    def f(w):
        s = 1j * w
        l = np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * tau)
        return w * np.abs(l / (1 + l))

    mag = lambda w: np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
    wl = np.logspace(-6, 8, 14 * 4000)
    m = mag(wl)
    keep = wl[m > 1e-5]
    w_hi = keep[-1] if keep.size else wl[0]
    cands = []  # (value, lo, hi) brackets of grid maxima

    def scan(grid):
        v = f(grid)
        i = np.nonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1
        for j in i[np.argsort(-v[i])][:30]:
            cands.append((v[j], grid[j - 1], grid[j + 1]))
        return float(np.max(v))

    best = scan(wl[wl <= w_hi * 1e3])
    if tau > 0:
        dw = 2 * math.pi / tau / 120
        n = int(w_hi / dw) + 2
        for k0 in range(0, n, 2_000_000):
            k = np.arange(max(k0 - 1, 1), min(k0 + 2_000_001, n + 1))
            best = max(best, scan(k * dw))
    cands.sort(key=lambda c: -c[0])
    for v, a, b in cands[:40]:
        r = minimize_scalar(lambda w: -f(w), bounds=(a, b),
                            method="bounded", options={"xatol": 1e-14 * b})
        best = max(best, -r.fun, v)
    # relative degree one: w |T| -> |b/a| as w -> inf
    num_t = np.trim_zeros(num, "f")
    if len(den) - len(num_t) == 1:
        best = max(best, abs(num_t[0] / den[0]))
    return 1.0 / best


def ss_of(g):
    s = ct.ss(g)
    return np.asarray(s.A), np.asarray(s.B), np.asarray(s.C)


def zoh(a, b, h):
    n = a.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = a * h
    big[:n, n:] = b * h
    e = expm(big)
    return e[:n, :n], e[:n, n:]


def sw_rho(a, b, c, g, t, tau):
    """Single worker, ideal timing; u = -g y at capture, state [x, u_prev]."""
    n = a.shape[0]
    nf = max(1, math.ceil(tau / t - 1e-12))
    h = nf * t
    phi, _ = zoh(a, b, h)
    phir, g0 = zoh(a, b, h - tau)
    _, gd = zoh(a, b, tau)
    g1 = phir @ gd
    f = np.zeros((n + 1, n + 1))
    f[:n, :n] = phi - g * g0 @ c
    f[:n, n:] = g1
    f[n, :n] = -g * c
    return max(abs(np.linalg.eigvals(f)))


def sw_limit(gcl, kp, t, cap):
    a, b, c = ss_of(gcl)
    r = lambda tau: sw_rho(a, b, c, kp, t, tau) - 1.0
    step = t / 50.0
    tau = 0.0
    if r(0.0) >= 0:
        return 0.0
    while tau < cap:
        nxt = tau + step
        if r(nxt) >= 0:
            # a jump of N at a frame boundary can make rho discontinuous: bisect then
            try:
                return brentq(r, tau, nxt, xtol=1e-12)
            except ValueError:
                lo, hi = tau, nxt
                while hi - lo > 1e-12:
                    mid = 0.5 * (lo + hi)
                    if r(mid) >= 0:
                        hi = mid
                    else:
                        lo = mid
                return hi
        tau = nxt
    return None


def main():
    rng = np.random.default_rng(20250301)
    jit = []
    paper = gcl_pt1(0.5, 0.2, 1.0, 1.0)
    num, den = numden(paper)
    for tau in (0.0, 0.1, 0.3, 0.6, 0.9):
        jit.append({"name": f"paper_tau{tau}", "num": [sig(v, 17) for v in num],
                    "den": [sig(v, 17) for v in den], "tau0": tau,
                    "jitter_margin_s": sig(jitter(num, den, tau))})
    i = 0
    while len(jit) < 5 + 12:
        kc = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
        km = float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
        tc = float(np.exp(rng.uniform(np.log(0.05), np.log(2.0))))
        tm = float(np.exp(rng.uniform(np.log(0.1), np.log(3.0))))
        kp = float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
        g = kp * gcl_pt1(kc, tc, km, tm)
        num, den = numden(g)
        crit = delay_margin0(num, den)
        if not math.isfinite(crit) or crit <= 0:
            continue
        tau = float(rng.uniform(0.0, 0.8)) * crit
        jit.append({"name": f"random{i:02d}", "num": [sig(v, 17) for v in num],
                    "den": [sig(v, 17) for v in den], "tau0": sig(tau, 17),
                    "jitter_margin_s": sig(jitter(num, den, tau))})
        i += 1
    sw = []
    for name, kp, fps in (("paper_25fps", 1.0, 25.0), ("paper_kp1.5_30fps", 1.5, 30.0),
                          ("paper_kp0.8_20fps", 0.8, 20.0), ("paper_kp2_50fps", 2.0, 50.0)):
        gcl = gcl_pt1(0.5, 0.2, 1.0, 1.0)
        lim = sw_limit(gcl, kp, 1.0 / fps, 5.0)
        sw.append({"name": name, "inner": {"kc": 0.5, "tc_s": 0.2, "km": 1.0, "tm_s": 1.0},
                   "kp": kp, "frame_rate_hz": fps, "single_worker_ideal_limit_s": sig(lim)})
    doc = {"versions": {"control": ct.__version__, "scipy": scipy.__version__,
                        "numpy": np.__version__},
           "jitter_margin": jit, "single_worker": sw}
    with open(os.path.join(OUT, "timing.json"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
