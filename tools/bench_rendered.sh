#!/usr/bin/env bash
# Rendered runs, before and after frames drawn on demand (issue 22, BENCHMARKS.md "Rendered
# runs"): each case runs the baseline binary and the binary under test in turn (A B A B ...), so
# a drift of the machine's speed hits both; prints per case the median wall time of each and the
# median of the pairwise ratios (GNU time).
#
#   tools/bench_rendered.sh BASELINE_AVSIM [AVSIM] [RUNS] [--batch]
#
# AVSIM defaults to target/release/avsim, RUNS to 3; --batch adds the 200-run batch of 10 s
# rendered_room runs (about 10 minutes for the baseline on 2 cores). Run it on a quiet machine,
# from the repository root.
set -euo pipefail
base=${1:?usage: tools/bench_rendered.sh BASELINE_AVSIM [AVSIM] [RUNS] [--batch]}
cand=${2:-target/release/avsim}
runs=${3:-3}
batch=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# one timed run: prints "wall_s"
timed() {
    rm -rf "$work/out"
    /usr/bin/time -f "%e" -o "$work/t" "$@" --out "$work/out" >/dev/null 2>"$work/err" || {
        cat "$work/err" >&2
        exit 1
    }
    cat "$work/t"
}

case_() {
    local name=$1 n=$2
    shift 2
    : >"$work/rows"
    for _ in $(seq "$n"); do
        ta=$(timed "$base" "$@")
        tb=$(timed "$cand" "$@")
        echo "$ta $tb" >>"$work/rows"
    done
    python3 - "$name" "$work/rows" <<'PY'
import statistics, sys
name, path = sys.argv[1], sys.argv[2]
rows = [list(map(float, l.split())) for l in open(path)]
med = lambda i: statistics.median(r[i] for r in rows)
ratio = statistics.median(r[1] / r[0] for r in rows)
print(f"{name}: baseline {med(0):.2f} s, candidate {med(1):.2f} s, "
      f"candidate/baseline {ratio:.3f} ({1 / ratio:.1f}x)")
PY
}

fixed=(--set latency.kind=fixed --set latency.tau_s=0.04)
# warm-up (page cache)
timed "$base" run scenarios/rendered_track.toml >/dev/null
timed "$cand" run scenarios/rendered_track.toml >/dev/null
case_ "rendered_room 60 s, fixed 40 ms" "$runs" run scenarios/rendered_room.toml \
    --set duration_s=60 "${fixed[@]}"
case_ "rendered_track 60 s, fixed 40 ms" "$runs" run scenarios/rendered_track.toml \
    --set duration_s=60 "${fixed[@]}"
for s in scenarios/rendered_*.toml; do
    case_ "$(basename "$s") as shipped" "$runs" run "$s"
done
if [ "$batch" = "--batch" ]; then
    case_ "batch of 200 rendered_room runs of 10 s" 1 batch scenarios/rendered_room.toml \
        --runs 200 --set duration_s=10
fi
