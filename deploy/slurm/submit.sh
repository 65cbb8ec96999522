#!/bin/bash
# Submit an avsim batch as a Slurm job array plus a merge job that runs after it succeeded.
#   RUNS=10000 SHARDS=16 SCENARIO=scenarios/monte_carlo_motors.toml OUT=$SCRATCH/mc deploy/slurm/submit.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
: "${SCENARIO:?}" "${RUNS:?}" "${OUT:?}"
SHARDS=${SHARDS:-16}
mkdir -p "$OUT"
jid=$(sbatch --parsable --array=0-$((SHARDS - 1)) \
    --export=ALL,SCENARIO="$SCENARIO",RUNS="$RUNS",OUT="$OUT" "$here/batch.sbatch")
echo "batch array job $jid ($SHARDS shards)"
mid=$(sbatch --parsable --dependency=afterok:"$jid" --export=ALL,OUT="$OUT" "$here/merge.sbatch")
echo "merge job $mid (after $jid)"
