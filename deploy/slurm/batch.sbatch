#!/bin/bash
# One shard of an avsim Monte Carlo batch per array task (see docs/cluster.md).
# Edit the #SBATCH lines for your cluster; submit with deploy/slurm/submit.sh, or:
#   sbatch --array=0-15 --export=ALL,RUNS=10000,SCENARIO=scenarios/monte_carlo_motors.toml,OUT=$SCRATCH/mc \
#     deploy/slurm/batch.sbatch
#SBATCH --job-name=avsim-batch
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=512M
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=avsim-batch-%A_%a.out
set -euo pipefail

: "${SCENARIO:?set SCENARIO to the scenario file}"
: "${RUNS:?set RUNS to the run count of the whole batch}"
: "${OUT:?set OUT to a directory on shared storage}"
AVSIM=${AVSIM:-avsim}   # path to the avsim binary

# --shard auto: index = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, count = SLURM_ARRAY_TASK_COUNT.
# A requeued or resubmitted task resumes its shard from runs.jsonl.
exec "$AVSIM" batch "$SCENARIO" \
    --runs "$RUNS" \
    --shard auto \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --no-plots \
    --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
