"""The paper's table and step responses, avsim next to python-control.

Notebook-style: run it as a script (`python examples/paper_table.py [OUT_DIR]`) or paste the
cells into Jupyter. It needs `pip install ./python control` (matplotlib optional, for the
figure).

For the paper's loop (scenarios/paper_step.toml: PI `Kc (1 + Tc s) / (Tc s)` around the PT1
`Km / (1 + Tm s)`, outer gain kp, dead-time tau) it prints, per delay,
* the gain and phase margins avsim computes with the exact delay, and python-control's
  `stability_margins` on the loop with a Pade approximant of the delay;
* the step response: avsim's simulated run (a 10 degree bearing step, frames at 25 fps) and
  python-control's `step_response` of the continuous closed loop with the same Pade delay.
The two step responses differ by the camera's sampling (a zero-order hold at 25 fps), which
avsim simulates and the continuous model does not; the margins agree to ~1e-6.
"""

# %%
import pathlib
import sys

import control
import numpy as np

import avsim

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = REPO / "scenarios" / "paper_step.toml"
DELAYS = [0.1, 0.3, 0.6]
PADE = 8

sc = avsim.load(SCENARIO)
pan = sc.to_dict()["axes"]["pan"]
kp = sc.to_dict()["outer"]["kp"]
s = control.tf("s")
gcl = control.feedback(pan["kc"] * (1 + pan["tc_s"] * s) / (pan["tc_s"] * s) * pan["km"] / (1 + pan["tm_s"] * s), 1)

# %% The table: margins with the exact delay (avsim) and with Pade (python-control)
report = avsim.analyze(sc, delays=DELAYS)
print(f"delay margin (exact delay): {report['delay_margin_s']:.4f} s;"
      f" sampled at 25 fps: {report['sampled_delay_margin_s']:.4f} s")
print(f"{'tau s':>6} | {'GM dB avsim':>11} {'GM dB ctrl':>11} | {'PM deg avsim':>12} {'PM deg ctrl':>11}")
for p in report["points"]:
    tau = p["delay_s"]
    loop = kp * gcl * control.tf(*control.pade(tau, PADE))
    gm, pm, _, wpc, wgc, _ = control.stability_margins(loop)
    print(f"{tau:6.2f} | {p['gain_margin_db']:11.4f} {20 * np.log10(gm):11.4f} | "
          f"{p['phase_margin_deg']:12.4f} {pm:11.4f}")

# %% Step responses: avsim's sampled loop against the continuous model
step_deg = sc.to_dict()["object"]["trajectory"]["pan_deg"]
curves = {}
for tau in DELAYS:
    r = avsim.run(sc.with_set({"latency.tau_s": tau}))
    t = r.timeseries["t_s"]
    y_sim = np.degrees(r.timeseries["pan_rad"])
    loop = kp * gcl * control.tf(*control.pade(tau, PADE))
    resp = control.step_response(control.feedback(loop, 1), T=t)
    y_ref = step_deg * np.asarray(resp.outputs).ravel()
    curves[tau] = (t, y_sim, y_ref)
    print(f"tau {tau:.2f} s: final pan {y_sim[-1]:.4f} deg (model {y_ref[-1]:.4f}),"
          f" peak {y_sim.max():.3f} / {y_ref.max():.3f} deg,"
          f" max |difference| {np.abs(y_sim - y_ref).max():.3f} deg (25 fps sampling)")

# %% A figure, when matplotlib is there
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover
    plt = None
if plt is not None:
    out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/python_examples")
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 4))
    for tau, (t, y_sim, y_ref) in curves.items():
        line, = ax.plot(t, y_sim, label=f"avsim, tau {tau} s")
        ax.plot(t, y_ref, "--", color=line.get_color(), label=f"python-control, tau {tau} s")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pan [deg]")
    ax.set_xlim(0, 15)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "paper_steps.png", dpi=120)
    print(f"wrote {out / 'paper_steps.png'}")
