#!/bin/sh
# Reruns the comparison of "Tolerating more latency" (README): one sweep or batch, and so one
# plot, per question. Needs a release build (cargo build --release); writes under out/compare/.
# Timing-independent: fixed latencies and seeded runs only.
set -eu
AVSIM=${AVSIM:-./target/release/avsim}
OUT=${OUT:-out/compare}
mkdir -p "$OUT"

# 1. Tolerated latency per law: the paper loop (pipelined, 25 fps) without and with a Smith
#    predictor, the simulated stability boundary by bisection (--critical).
"$AVSIM" sweep scenarios/paper_step.toml scenarios/paper_smith.toml \
    --vary latency.tau_s=0:6:0.25 --critical --out "$OUT/critical"

# 2. RMS tracking error against latency, circling target, ideal camera, head starting on the
#    target (pan 18.43 deg, tilt -1.81 deg) so that the RMS measures tracking, not acquisition:
#    look_at without prediction, with alpha-beta and Kalman prediction, and the Smith predictor.
ON="--set latency.kind=fixed --set axes.pan.initial=18.434948822922 --set axes.tilt.initial=-1.8111"
# shellcheck disable=SC2086
"$AVSIM" sweep scenarios/evi_d70_circle.toml scenarios/evi_d70_circle_predict.toml $ON \
    --vary latency.tau_s=0.04:0.4:0.04 --out "$OUT/rms_vs_latency"

# 3. Where each compensator breaks under model mismatch: Monte Carlo over the Smith model's
#    gain factor and delay at 2 s (the analysis' region is in `avsim analyze`, section smith).
"$AVSIM" batch tools/compare/paper_smith_mismatch.toml --runs 200 --out "$OUT/smith_mismatch"
"$AVSIM" analyze scenarios/paper_smith.toml --delay 2 --set outer.params.assumed_delay_s=2 \
    > "$OUT/smith_mismatch_analysis.txt"

# 4. Measured latency (rendered frames): prediction by each frame's own latency against a fixed
#    horizon on the same latencies (the first run's frames.csv replayed as a trace).
"$AVSIM" run scenarios/rendered_room_predict.toml --out "$OUT/rendered_latency"
TRACE="--set latency.kind=trace --set latency.path=$PWD/$OUT/rendered_latency/frames.csv"
# shellcheck disable=SC2086
"$AVSIM" run scenarios/rendered_room_predict.toml $TRACE --out "$OUT/rendered_latency_replay"
# shellcheck disable=SC2086
"$AVSIM" run scenarios/rendered_room_predict.toml $TRACE --set outer.predictor.horizon=0.1 \
    --out "$OUT/rendered_fixed_horizon"
