#!/bin/bash
# One shard of an avsim Monte Carlo batch per array task (see docs/cluster.md). Submit with
# deploy/slurm/submit.sh, which sets the variables and the CPUs per task, or by hand:
#   sbatch --array=0-15 --cpus-per-task=4 \
#     --export=ALL,RUNS=10000,SHARDS=16,SCENARIO=scenarios/monte_carlo_motors.toml,OUT=$SCRATCH/mc \
#     deploy/slurm/batch.sbatch
# The array task ID *is* the shard index (0-based, 0..SHARDS-1), so a task resubmitted alone
# (`--array=5,9`) runs shards 5/16 and 9/16 in shard-5 and shard-9 and resumes what is there.
# CPUs per task are not set here (submit.sh passes --cpus-per-task=$CPUS; plain sbatch gives
# Slurm's default of 1): a fixed count larger than the nodes have would never schedule.
#SBATCH --job-name=avsim-batch
#SBATCH --mem-per-cpu=512M
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=avsim-batch-%A_%a.out
set -euo pipefail

: "${SCENARIO:?set SCENARIO to the scenario file}"
: "${RUNS:?set RUNS to the run count of the whole batch}"
: "${SHARDS:?set SHARDS to the shard count (the array is 0..SHARDS-1)}"
: "${OUT:?set OUT to a directory on shared storage}"
: "${SLURM_ARRAY_TASK_ID:?run as a Slurm array task (sbatch --array=0-$((SHARDS - 1)))}"
AVSIM=${AVSIM:-avsim}   # path to the avsim binary

# The shard is explicit (not `--shard auto`): SLURM_ARRAY_TASK_MIN and _COUNT describe the
# array submitted, which for a resubmitted `--array=5,9` is not the whole batch.
# A requeued or resubmitted task resumes its shard from runs.jsonl.
exec "$AVSIM" batch "$SCENARIO" \
    --runs "$RUNS" \
    --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --no-plots \
    --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
