#!/bin/bash
# Submit an avsim batch as a Slurm job array (one task per shard) plus a merge job that runs
# when the array has ended (see docs/cluster.md):
#
#   RUNS=10000 SHARDS=16 SCENARIO=scenarios/monte_carlo_motors.toml OUT=$SCRATCH/mc \
#     deploy/slurm/submit.sh [--array=LIST] [--merge-only] [--dry-run] [SBATCH_OPTION...]
#
# Environment:
#   SCENARIO, RUNS, OUT  the batch (OUT: a directory on shared storage; shards go to OUT/shard-I,
#                        the merge to OUT/all)
#   SHARDS               shard count [16]; array task I runs shard I/SHARDS (0-based)
#   CPUS                 CPUs (and avsim threads) per task [4, or the CPUs of the largest node
#                        if it has fewer (sinfo); --dry-run: 4]
#   AVSIM                the avsim binary as the tasks should call it [avsim, from PATH]
#   CHECK_S              seconds to watch the array for a reason it can never start [20]
# Options:
#   --array=LIST         submit only these tasks (`5,9`, `0-3`): a failed or cancelled task
#                        resubmitted this way resumes its own shard; a new merge follows them
#   --merge-only         submit only the merge (it checks that every shard is complete)
#   --dry-run            print the sbatch commands instead of running them
#   --cpus-per-task=N, -c N   the same as CPUS=N
#   anything else        passed to both sbatch calls (--partition, --account, --qos, --time, ...)
#
# Exit codes: 0 submitted; 2 bad input (nothing submitted); 1 sbatch refused, or the array can
# never start (e.g. Reason=PartitionConfig: more CPUs, memory or time than the partition
# allows): then both jobs are cancelled and the reason is printed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

die() { # code message...
    local code=$1
    shift
    echo "submit.sh: $*" >&2
    exit "$code"
}

array=""
merge_only=false
dry_run=false
extra=()
while [ $# -gt 0 ]; do
    case "$1" in
        --array=*) array=${1#--array=} ;;
        --array | -a) [ $# -ge 2 ] || die 2 "$1 needs a value"; array=$2; shift ;;
        -a*) array=${1#-a} ;;
        --cpus-per-task=*) CPUS=${1#--cpus-per-task=} ;;
        --cpus-per-task | -c) [ $# -ge 2 ] || die 2 "$1 needs a value"; CPUS=$2; shift ;;
        --merge-only) merge_only=true ;;
        --dry-run) dry_run=true ;;
        -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) extra+=("$1") ;;
    esac
    shift
done

whole() { # name value: a whole number >= 1
    case "$2" in '' | *[!0-9]* | 0*) die 2 "$1 must be a whole number >= 1, got '$2'" ;; esac
}

SHARDS=${SHARDS:-16}
whole SHARDS "$SHARDS"
: "${OUT:?set OUT to the batch directory (shared storage)}"
if ! $merge_only; then
    : "${SCENARIO:?set SCENARIO to the scenario file}" "${RUNS:?set RUNS to the run count of the whole batch}"
    whole RUNS "$RUNS"
    [ -f "$SCENARIO" ] || die 2 "SCENARIO $SCENARIO is not a file"
    SCENARIO=$(cd "$(dirname "$SCENARIO")" && pwd)/$(basename "$SCENARIO")
fi
$dry_run || mkdir -p "$OUT"
OUT=$(cd "$OUT" 2>/dev/null && pwd || echo "$OUT")

# The largest CPU count of a node (sinfo prints e.g. `2` or `4+` per partition).
max_node_cpus() {
    command -v sinfo >/dev/null || return 0
    sinfo -h -o '%c' 2>/dev/null | tr -d '+' | sort -n | tail -n1
}
if [ -z "${CPUS:-}" ]; then
    CPUS=4
    most=""
    $dry_run || most=$(max_node_cpus)
    if [ -n "$most" ] && [ "$most" -lt "$CPUS" ]; then
        CPUS=$most
    fi
fi
whole CPUS "$CPUS"

# The array: every shard, or the tasks asked for, each an index 0..SHARDS-1.
if [ -z "$array" ]; then
    array="0-$((SHARDS - 1))"
fi
for part in $(echo "${array%%\%*}" | tr ',' ' '); do
    range=${part%%:*}
    for n in ${range%%-*} ${range##*-}; do
        case "$n" in '' | *[!0-9]*) die 2 "--array=$array: '$part' is not an index or a range like 5 or 0-3" ;; esac
        [ "$((10#$n))" -lt "$SHARDS" ] ||
            die 2 "--array=$array: task $n is not a shard of $SHARDS (array task IDs are the shard indices, 0..$((SHARDS - 1)))"
    done
done

run() { # prints the job id sbatch --parsable gives
    if $dry_run; then
        printf '%q ' sbatch "$@" >&2
        echo >&2
        echo "DRYRUN"
        return
    fi
    local out
    if ! out=$(sbatch --parsable "$@"); then
        die 1 "sbatch refused the job (see its message above)"
    fi
    echo "${out%%;*}"
}

env_batch="ALL,SCENARIO=${SCENARIO:-},RUNS=${RUNS:-},SHARDS=$SHARDS,OUT=$OUT"
dependency=()
if ! $merge_only; then
    jid=$(run --array="$array" --cpus-per-task="$CPUS" --export="$env_batch" \
        ${extra[@]+"${extra[@]}"} "$here/batch.sbatch")
    echo "batch array job $jid: tasks $array of $SHARDS shards, $CPUS CPUs each, into $OUT/shard-*"
    dependency=(--dependency=afterany:"$jid" --kill-on-invalid-dep=yes)
fi
mid=$(run ${dependency[@]+"${dependency[@]}"} --export="$env_batch" ${extra[@]+"${extra[@]}"} "$here/merge.sbatch")
if $merge_only; then
    echo "merge job $mid: $SHARDS shards of $OUT into $OUT/all"
else
    echo "merge job $mid (after $jid ends; it checks that every shard is complete): into $OUT/all"
fi
$dry_run && exit 0

# A job that can never start stays PENDING without an error from sbatch: watch the first
# scheduling passes for a reason that does not go away by waiting.
fatal_reason() {
    case "$1" in
        PartitionConfig | PartitionNodeLimit | PartitionTimeLimit | BadConstraints | InvalidAccount | \
            InvalidQOS | DependencyNeverSatisfied | *PerJob*) return 0 ;;
    esac
    return 1
}
watch_id=${jid:-$mid}
deadline=$((SECONDS + ${CHECK_S:-20}))
while [ $SECONDS -lt $deadline ]; do
    unevaluated=false
    while read -r state reason; do
        [ -n "$state" ] || continue
        if [ "$state" = PENDING ] && fatal_reason "$reason"; then
            scancel ${jid:+"$jid"} "$mid" 2>/dev/null || true
            most=$(max_node_cpus)
            die 1 "job $watch_id can never start: Reason=$reason (it asks for more than the partition" \
                "allows: $CPUS CPUs per task, the largest node has ${most:-?}; see" \
                "\`sinfo -o '%P %c %m %l'\` and \`scontrol show job $watch_id\`). Cancelled" \
                "${jid:+$jid and }$mid; submit again with fewer CPUS=, or another --partition/--time/--mem."
        fi
        if [ "$state" = PENDING ] && [ "$reason" = None ]; then
            unevaluated=true
        fi
    done < <(squeue -h -j "$watch_id" -o '%T %r' 2>/dev/null || true)
    $unevaluated || exit 0
    sleep 1
done
exit 0
