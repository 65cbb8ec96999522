#!/usr/bin/env python3
"""Times the OpenCV equivalent of avsim's segmentation chain on the frames written by
`cargo run --release -p vision --example bench_frames -- bench/frames`.

    pip install opencv-python-headless numpy
    python3 bench/opencv_chain.py bench/frames > bench/out/opencv.json

Per image (left images only; the chain is per image): BGR->HSV + inRange (red wraps through
hue 0, so two ranges OR-ed, as avsim's hsv range 340..20 deg), morphologyEx open and close with
a 3x3 rectangle (avsim radius 1, square), connectedComponentsWithStats (8-connected). Single
thread (cv2.setNumThreads(1)), median over repetitions, seconds. The JSON goes to stdout and is
read by the Rust bench (`OPENCV_JSON=bench/out/opencv.json cargo bench -p vision`), which
prints both sides and the ratios in one table.
"""
import glob
import json
import sys
import time

import cv2
import numpy as np


def median_time(fn, images, reps):
    times = []
    for _ in range(reps):
        for img in images:
            t = time.perf_counter()
            fn(img)
            times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else "bench/frames"
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    cv2.setNumThreads(1)
    paths = sorted(glob.glob(folder + "/frame_*_left.png"))
    if not paths:
        sys.stderr.write("no frames in %s; run the bench_frames example first\n" % folder)
        return 2
    bgr = [cv2.imread(p, cv2.IMREAD_COLOR) for p in paths]
    h, w = bgr[0].shape[:2]
    # avsim: h in [340, 20] deg, s >= 0.45, v >= 0.12. OpenCV 8-bit HSV: H = deg / 2, S, V in 0..255.
    s_min, v_min = int(np.ceil(0.45 * 255)), int(np.ceil(0.12 * 255))
    lo1, hi1 = np.array([0, s_min, v_min]), np.array([10, 255, 255])
    lo2, hi2 = np.array([170, s_min, v_min]), np.array([179, 255, 255])
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))

    def segment(img):
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        return cv2.bitwise_or(cv2.inRange(hsv, lo1, hi1), cv2.inRange(hsv, lo2, hi2))

    masks = [segment(i) for i in bgr]
    opened = [cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel) for m in masks]
    closed = [cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel) for m in opened]

    def chain(img):
        m = segment(img)
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel)
        return cv2.connectedComponentsWithStats(m, connectivity=8)

    result = {
        "opencv_version": cv2.__version__,
        "threads": 1,
        "width": w,
        "height": h,
        "frames": len(paths),
        "reps": reps,
        "segment_s": median_time(segment, bgr, reps),
        "open_s": median_time(lambda m: cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel), masks, reps),
        "close_s": median_time(lambda m: cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel), opened, reps),
        "components_s": median_time(
            lambda m: cv2.connectedComponentsWithStats(m, connectivity=8), closed, reps
        ),
        "chain_s": median_time(chain, bgr, reps),
        "target_pixels": int(np.count_nonzero(closed[0])),
    }
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
