"""A controller written in Python, closed around the simulated head.

`python examples/python_controller.py` runs scenarios/evi_d70_circle.toml (a circling ball,
one vision worker with a lognormal latency that drops frames) three ways:
* the built-in `look_at` law;
* the same law written in Python (it gives the same run, bit for bit);
* a Python law that predicts: it estimates the target's angular velocity from successive
  measurements (an alpha-beta filter on the target bearing at capture) and aims where the
  target will be one latency later, from `tick` between frames too.
With `--rendered` the same laws drive scenarios/rendered_track.toml: rendered frames through the
real vision pipeline, whose measured time is the dead-time.
"""

import pathlib
import sys

import numpy as np

import avsim

REPO = pathlib.Path(__file__).resolve().parents[2]


class LookAt:
    """setpoint = head angle at capture + kp * delayed error (the built-in look_at)."""

    def __init__(self, ctx: avsim.LawContext):
        self.kp = ctx.kp

    def update(self, a: avsim.Arrival):
        if a.error_rad is None:
            return None
        return (a.pose_at_capture.pan + self.kp * a.error_rad[0],
                a.pose_at_capture.tilt + self.kp * a.error_rad[1])


class Predictive:
    """Aims at the target bearing extrapolated over the latency (alpha-beta filter)."""

    def __init__(self, ctx: avsim.LawContext, alpha: float = 0.5, beta: float = 0.1):
        self.alpha, self.beta = alpha, beta
        self.angle = None          # target bearing estimate (pan, tilt) at the last capture
        self.rate = np.zeros(2)    # its rate, rad/s
        self.t = None              # time of that capture
        self.lead_s = 0.0          # latency of the last frame

    def update(self, a: avsim.Arrival):
        if a.error_rad is None:
            return None
        z = np.array([a.pose_at_capture.pan, a.pose_at_capture.tilt]) + np.array(a.error_rad)
        if self.angle is None:
            self.angle, self.t = z, a.t_capture_s
        else:
            dt = max(a.t_capture_s - self.t, 1e-6)
            pred = self.angle + self.rate * dt
            r = z - pred
            self.angle = pred + self.alpha * r
            self.rate = self.rate + self.beta * r / dt
            self.t = a.t_capture_s
        self.lead_s = a.latency_s
        return self.aim(a.t_s)

    def aim(self, t_now):
        ahead = self.angle + self.rate * (t_now - self.t)
        return float(ahead[0]), float(ahead[1])

    def tick(self, t_s, pose):
        # between frames: keep aiming where the target is now
        return None if self.angle is None else self.aim(t_s)


def main():
    rendered = "--rendered" in sys.argv
    path = REPO / "scenarios" / ("rendered_track.toml" if rendered else "evi_d70_circle.toml")
    set = {"outer.law": "look_at"}
    runs = {
        "built-in look_at": avsim.run(path, set=set),
        "Python look_at": avsim.run(path, set=set, law=LookAt),
        "Python predictive": avsim.run(path, set=set, law=Predictive),
    }
    print(f"{path.name}:")
    for name, r in runs.items():
        s = r.summary
        print(f"  {name:<18} rms error {s['rms_error_deg']:7.3f} deg  max {s['max_error_deg']:7.3f} deg"
              f"  frames {s['frames']} ({s['frames_dropped']} dropped)  stable {s['stable']}")
    a, b = runs["built-in look_at"], runs["Python look_at"]
    if not rendered:
        same = all(np.array_equal(a.timeseries[c], b.timeseries[c], equal_nan=a.timeseries[c].dtype == float)
                   for c in avsim.TIMESERIES_COLUMNS)
        print(f"  Python look_at reproduces the built-in run bit for bit: {same}")


if __name__ == "__main__":
    main()
