"""What a Python outer law costs: `python examples/bench_python_law.py [--quick]`.

1. Per-frame call overhead: the ideal-camera paper loop (30 s, 751 frames, every frame
   processed) with the built-in look_at law and with the same law in Python; the difference of
   the best-of-5 wall times divided by the frames is what one call of a Python law costs (the
   Arrival object built, the GIL taken, the call, the answer converted).
2. The issue's goal: a 60 s rendered run (scenarios/rendered_track.toml, rendered frames and
   the real pipeline) with the Python law within 1.2x of the same run with the Rust law. The
   latency is set to a fixed 40 ms so both runs process the same frames (with the measured
   latency the frames dropped would depend on the machine's load).

Timings depend on the machine; run it on a quiet one.
"""

import pathlib
import sys
import time

import avsim

REPO = pathlib.Path(__file__).resolve().parents[2]


def look_at_law(kp):
    def law(a):
        e = a.error_rad
        if e is None:
            return None
        return (a.pose_at_capture.pan + kp * e[0], a.pose_at_capture.tilt + kp * e[1])

    return law


def best(f, n):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        r = f()
        times.append(time.perf_counter() - t0)
    return min(times), r


def main():
    quick = "--quick" in sys.argv
    sc = avsim.load(REPO / "scenarios" / "paper_step.toml", set={"outer.law": "look_at"})
    kp = sc.to_dict()["outer"]["kp"]
    n = 2 if quick else 5
    t_rust, r = best(lambda: avsim.run(sc), n)
    t_py, _ = best(lambda: avsim.run(sc, law=look_at_law(kp)), n)
    frames = r.summary["frames"]
    print(f"ideal camera, {frames} frames: Rust law {t_rust * 1e3:.1f} ms, Python law {t_py * 1e3:.1f} ms;"
          f" {1e6 * (t_py - t_rust) / frames:.2f} us per frame for the Python call")

    duration = 6.0 if quick else 60.0
    rsc = avsim.load(
        REPO / "scenarios" / "rendered_track.toml",
        set={"duration_s": duration, "outer.law": "look_at", "latency.kind": "fixed", "latency.tau_s": 0.04},
    )
    kp = rsc.to_dict()["outer"]["kp"]
    t_rust, r = best(lambda: avsim.run(rsc), 1)
    t_py, _ = best(lambda: avsim.run(rsc, law=look_at_law(kp)), 1)
    print(f"rendered, {duration:g} s, {r.summary['frames']} frames: Rust law {t_rust:.2f} s,"
          f" Python law {t_py:.2f} s, ratio {t_py / t_rust:.3f} (goal <= 1.2)")


if __name__ == "__main__":
    main()
