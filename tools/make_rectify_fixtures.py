#!/usr/bin/env python3
"""Reference rectifications for vision::rectify (issue 23), computed with numpy from the
equations of Fusiello, Trucco & Verri (2000), "A compact algorithm for rectification of stereo
pairs", independently of the Rust code. Writes tests/fixtures/rectify/pairs.json: per pose pair
the two real cameras (K, R, t with x_cam = R X + t, K in pixels), the rectified projections
P_left, P_right (3x4, world metres -> rectified pixels) and world points with their rectified
pixel coordinates.

    python3 tools/make_rectify_fixtures.py   # needs numpy only
"""
import json
import pathlib

import numpy as np


def rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def intrinsics(f, w, h):
    return np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]])


def camera(k, centre, r):
    """A camera at `centre` (world) whose rows of `r` are its axes in world coordinates."""
    r = np.asarray(r, float)
    return {"K": k, "R": r, "t": -r @ np.asarray(centre, float)}


def rectify(left, right):
    """Fusiello et al. 2000, Fig. 1 (rectify.m), in numpy, centred by one common shift."""
    c1 = -left["R"].T @ left["t"]
    c2 = -right["R"].T @ right["t"]
    v1 = c2 - c1
    v2 = np.cross(left["R"][2], v1)
    v3 = np.cross(v1, v2)
    r = np.vstack([v1 / np.linalg.norm(v1), v2 / np.linalg.norm(v2), v3 / np.linalg.norm(v3)])
    k = (left["K"] + right["K"]) / 2
    k[0, 1] = 0.0
    # Centring (as in Fusiello's rectify.m): the displacement that brings each real principal
    # point to its image centre; one shift for both images, their mean, keeps one K.
    def centring(cam):
        p = np.array([cam["K"][0, 2], cam["K"][1, 2], 1.0])
        q = k @ r @ np.linalg.inv(cam["K"] @ cam["R"]) @ p
        return p[:2] - q[:2] / q[2]
    d = (centring(left) + centring(right)) / 2
    k[0, 2] += d[0]
    k[1, 2] += d[1]
    pn1 = k @ np.hstack([r, (-r @ c1)[:, None]])
    pn2 = k @ np.hstack([r, (-r @ c2)[:, None]])
    return pn1, pn2


def project(p, x):
    y = p @ np.append(x, 1.0)
    return (y[:2] / y[2]).tolist()


def main():
    rng = np.random.default_rng(23)
    look = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # x right, y down, z forward (world y)
    cases = []
    for name, (b, yaw_l, yaw_r, tilt, f_l, f_r) in {
        "parallel": (0.3, 0.0, 0.0, 0.0, 500.0, 500.0),
        "converged": (0.3, -0.08, 0.08, 0.0, 500.0, 500.0),
        "diverged": (0.3, 0.06, -0.05, 0.0, 520.0, 480.0),
        "zooms_differ": (0.3, -0.03, 0.04, 0.0, 400.0, 900.0),
        "tilted": (0.25, -0.05, 0.05, 0.2, 600.0, 620.0),
    }.items():
        cl = np.array([-b / 2, 0.0, 1.2])
        cr = np.array([b / 2, 0.01 * rng.standard_normal(), 1.2 + 0.01 * rng.standard_normal()])
        # yaw about world z, then tilt about the camera's x
        rl = rot([1, 0, 0], tilt) @ look @ rot([0, 0, 1], yaw_l).T
        rr = rot([1, 0, 0], tilt * 0.9) @ look @ rot([0, 0, 1], yaw_r).T
        left = camera(intrinsics(f_l, 640, 480), cl, rl)
        right = camera(intrinsics(f_r, 640, 480), cr, rr)
        pn1, pn2 = rectify(left, right)
        points = []
        for _ in range(8):
            x = np.array([rng.uniform(-1, 1), rng.uniform(1.5, 6), rng.uniform(0.3, 2.2)])
            points.append({"X": x.tolist(), "left": project(pn1, x), "right": project(pn2, x)})
        cases.append({
            "name": name,
            "left": {k: np.asarray(v).tolist() for k, v in left.items()},
            "right": {k: np.asarray(v).tolist() for k, v in right.items()},
            "P_left": pn1.tolist(),
            "P_right": pn2.tolist(),
            "points": points,
        })
    out = pathlib.Path(__file__).resolve().parent.parent / "tests/fixtures/rectify/pairs.json"
    out.write_text(json.dumps({"source": "tools/make_rectify_fixtures.py (numpy, Fusiello et al. 2000)", "cases": cases}, indent=1) + "\n")
    print(f"wrote {out} ({len(cases)} pose pairs)")


if __name__ == "__main__":
    main()
