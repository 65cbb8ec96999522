#!/usr/bin/env python3
"""Example child for avsim's `external` vision stage (protocol version 1, see
docs/external_protocol.md). Standard library only.

It finds red pixels (r > 90, r > 2 g, r > 2 b) in each image, takes their centroid as the
target, and answers with the left and right positions. Rows and columns are sampled with a
stride (default 1) to trade accuracy for speed in pure Python.

Options (for trying out the simulator's failure handling):
  --stride N       sample every N-th row and column (default 1)
  --hang-at K      stop answering (sleep forever) at frame K
  --crash-at K     exit with status 3 at frame K
  --protocol V     announce protocol version V instead of 1
"""
import json
import sys
import time


def parse_args(argv):
    opts = {"stride": 1, "hang_at": None, "crash_at": None, "protocol": 1}
    i = 0
    while i < len(argv):
        key = argv[i].lstrip("-").replace("-", "_")
        if key not in opts or i + 1 >= len(argv):
            sys.stderr.write("usage: external_child.py [--stride N] [--hang-at K] [--crash-at K]\n")
            sys.exit(2)
        opts[key] = int(argv[i + 1])
        i += 2
    return opts


def centroid(buf, width, height, stride):
    """Centroid (pixel-centre convention) and pixel count of the red pixels."""
    sx = sy = n = 0
    row_bytes = width * 3
    for y in range(0, height, stride):
        row = buf[y * row_bytes:(y + 1) * row_bytes]
        for x in range(0, width, stride):
            r, g, b = row[3 * x], row[3 * x + 1], row[3 * x + 2]
            if r > 90 and r > 2 * g and r > 2 * b:
                sx += x
                sy += y
                n += 1
    if n == 0:
        return None
    return (sx / n + 0.5, sy / n + 0.5, n * stride * stride)


def read_exact(stream, n):
    chunks = []
    while n > 0:
        c = stream.read(n)
        if not c:
            return None
        chunks.append(c)
        n -= len(c)
    return b"".join(chunks)


def main():
    opts = parse_args(sys.argv[1:])
    stdin, stdout = sys.stdin.buffer, sys.stdout
    header = json.loads(stdin.readline())
    if header.get("avsim_protocol") != 1:
        sys.stderr.write("unsupported protocol %r\n" % header.get("avsim_protocol"))
        return 1
    width, height = header["width"], header["height"]
    stdout.write(json.dumps({"avsim_protocol": opts["protocol"]}) + "\n")
    stdout.flush()
    while True:
        line = stdin.readline()
        if not line:
            return 0  # avsim closed stdin: the run is over
        meta = json.loads(line)
        data = read_exact(stdin, meta["bytes"])
        if data is None:
            return 0
        k = meta["frame"]
        if opts["crash_at"] is not None and k >= opts["crash_at"]:
            sys.stderr.write("crashing on purpose at frame %d\n" % k)
            return 3
        if opts["hang_at"] is not None and k >= opts["hang_at"]:
            time.sleep(3600)
        half = width * height * 3
        left = centroid(data[:half], width, height, opts["stride"])
        right = centroid(data[half:], width, height, opts["stride"])
        if left is None:
            answer = {"found": False}
        else:
            answer = {
                "found": True,
                "left_px": [left[0], left[1]],
                "radius_px": (left[2] / 3.141592653589793) ** 0.5,
                "confidence": 1.0,
            }
            if right is not None and right[0] < left[0]:
                answer["right_px"] = [right[0], right[1]]
        stdout.write(json.dumps(answer) + "\n")
        stdout.flush()


if __name__ == "__main__":
    sys.exit(main())
