#!/bin/bash
# Merge the shards of an avsim batch once the array tasks have ended (see docs/cluster.md).
# submit.sh starts it with --dependency=afterany on the array: it runs whether the tasks
# succeeded or not (an `afterok` merge would wait forever, DependencyNeverSatisfied, after a
# single failed task), checks that every shard is complete, and if one is not, exits with the
# command that resubmits the missing shards (which submits a new merge after them).
#SBATCH --job-name=avsim-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=avsim-merge-%j.out
set -euo pipefail

: "${OUT:?set OUT to the directory holding shard-*}"
: "${SHARDS:?set SHARDS to the shard count}"
AVSIM=${AVSIM:-avsim}

# A shard is complete once it has written its summary.json (after its last run).
missing=()
for ((i = 0; i < SHARDS; i++)); do
    [ -f "$OUT/shard-$i/summary.json" ] || missing+=("$i")
done
if [ ${#missing[@]} -gt 0 ]; then
    list=$(IFS=,; echo "${missing[*]}")
    echo "avsim-merge: ${#missing[@]} of $SHARDS shards are not complete: $list (no $OUT/shard-N/summary.json);" \
        "nothing merged. Resubmit them (they resume), which merges again afterwards:" >&2
    echo "  RUNS=${RUNS:-<runs>} SHARDS=$SHARDS SCENARIO=${SCENARIO:-<scenario>} OUT=$OUT deploy/slurm/submit.sh --array=$list" >&2
    exit 3
fi
# Refuses (exit 2, nothing written) shards of different scenarios, overlapping or missing runs.
shards=()
for ((i = 0; i < SHARDS; i++)); do shards+=("$OUT/shard-$i"); done
exec "$AVSIM" merge "${shards[@]}" --out "$OUT/all"
