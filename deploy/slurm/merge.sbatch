#!/bin/bash
# Merge the shards of an avsim batch once every array task succeeded (see docs/cluster.md).
#SBATCH --job-name=avsim-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=avsim-merge-%j.out
set -euo pipefail

: "${OUT:?set OUT to the directory holding shard-*}"
AVSIM=${AVSIM:-avsim}

# Refuses (exit 2, nothing written) shards of different scenarios, overlapping or missing runs.
exec "$AVSIM" merge "$OUT"/shard-* --out "$OUT/all"
