#!/bin/bash
# The Slurm recipe on a real Slurm (docs/cluster.md): submits small batches through
# deploy/slurm/submit.sh and checks what the docs promise.
#
#   deploy/slurm/local-cluster.sh start      # as root: a single-node Slurm on this machine
#   deploy/slurm/test-recipe.sh              # ~1-2 minutes
#
# 1. array + merge: the merged runs.jsonl is byte-identical to a one-machine batch, and extra
#    sbatch options reach both jobs;
# 2. a job that can never start (more CPUs per task than any node has) makes submit.sh fail
#    with the reason (PartitionConfig) and cancel both jobs, instead of reporting success;
# 3. one array task fails part-way: the merge (afterany) still runs, refuses with the command
#    that resubmits the shard, and does not sit at DependencyNeverSatisfied; the task
#    resubmitted as the docs say (`submit.sh --array=2`) resumes its own shard (2/4, the runs
#    it had kept), the new merge follows and matches the one-machine batch; a `--merge-only`
#    re-merge gives the same again; a shard whose directory was lost, resubmitted alone, runs
#    its own shard (1/4), not the whole batch.
#
# Environment: AVSIM (default: target/release/avsim, built if missing), WORK (scratch
# directory, default /tmp/avsim-slurm-test; must be visible to the node), TIMEOUT_S per job
# [300]. Exit code 0 when every check passed.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
cd "$repo"
submit=deploy/slurm/submit.sh
WORK=${WORK:-/tmp/avsim-slurm-test}
TIMEOUT_S=${TIMEOUT_S:-300}
SCENARIO=tests/fixtures/batch_small.toml
RUNS=24
SHARDS=4

fail() {
    echo "test-recipe: FAIL: $*" >&2
    exit 1
}
step() { echo "test-recipe: $*"; }

command -v sbatch >/dev/null || fail "no sbatch: start a Slurm first (deploy/slurm/local-cluster.sh start)"
sinfo -h >/dev/null || fail "sinfo cannot reach slurmctld"
if [ -z "${AVSIM:-}" ]; then
    AVSIM=$repo/target/release/avsim
    [ -x "$AVSIM" ] || cargo build --release --bin avsim
fi
export AVSIM
rm -rf "$WORK"
mkdir -p "$WORK"
cd "$WORK" # the jobs' avsim-*.out logs land here
scenario=$repo/$SCENARIO

# Blocks until job $1 (all its array tasks) has left the queue.
wait_job() {
    local deadline=$((SECONDS + TIMEOUT_S))
    while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
        [ $SECONDS -lt $deadline ] || fail "job $1 still queued after $TIMEOUT_S s: $(squeue -j "$1")"
        sleep 1
    done
}
# The JobState of each task of job $1, one per line (finished jobs stay MinJobAge seconds).
states() { scontrol -o show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'; }
job_field() { scontrol -o show job "$1" | head -n1 | sed -n "s/.* $2=\([^ ]*\).*/\1/p"; }
ids() { # the batch and merge job ids from submit.sh's output
    jid=$(sed -n 's/^batch array job \([0-9]*\).*/\1/p' <<<"$1")
    mid=$(sed -n 's/^merge job \([0-9]*\).*/\1/p' <<<"$1")
    [ -n "$mid" ] || fail "no merge job id in: $1"
}

step "reference: the whole batch on one machine"
"$AVSIM" batch "$scenario" --runs $RUNS --out "$WORK/one" --no-plots >/dev/null
reference=$WORK/one/runs.jsonl

step "1. array of $SHARDS shards + merge, with --time and --comment passed through"
out=$(RUNS=$RUNS SHARDS=$SHARDS SCENARIO=$scenario OUT=$WORK/mc \
    "$repo/$submit" --time=00:20:00 --comment=avsim-recipe-test)
echo "$out"
ids "$out"
for j in "$jid" "$mid"; do
    [ "$(job_field "$j" TimeLimit)" = 00:20:00 ] || fail "job $j: TimeLimit $(job_field "$j" TimeLimit), not the --time given"
    [ "$(job_field "$j" Comment)" = avsim-recipe-test ] || fail "job $j: the --comment did not reach it"
done
wait_job "$jid"
wait_job "$mid"
[ "$(states "$jid" | sort -u)" = COMPLETED ] || fail "array tasks: $(states "$jid" | tr '\n' ' ')"
[ "$(states "$mid")" = COMPLETED ] || fail "merge: $(states "$mid"); $(cat avsim-merge-"$mid".out)"
cmp "$reference" "$WORK/mc/all/runs.jsonl" || fail "merged runs.jsonl differs from the one-machine batch"
[ -f "$WORK/mc/all/histograms.png" ] || fail "the merge wrote no histograms.png"
step "   ok: merged runs.jsonl is byte-identical to one machine ($(wc -l <"$reference") runs)"

step "2. more CPUs per task than any node has: submit.sh must say it can never start"
most=$(sinfo -h -o %c | tr -d + | sort -n | tail -n1)
set +e
bad=$(CPUS=$((most + 1)) RUNS=$RUNS SHARDS=$SHARDS SCENARIO=$scenario OUT=$WORK/bad \
    CHECK_S=60 "$repo/$submit" 2>&1)
code=$?
set -e
echo "$bad"
[ $code = 1 ] || fail "submit.sh exited $code for an unschedulable job, not 1"
grep -q "can never start: Reason=PartitionConfig" <<<"$bad" || fail "no Reason=PartitionConfig in the message"
ids "$bad"
wait_job "$jid"
wait_job "$mid"
[ "$(states "$jid" | sort -u)" = CANCELLED ] || fail "the unschedulable array was not cancelled: $(states "$jid")"
[ "$(states "$mid")" = CANCELLED ] || fail "its merge was not cancelled: $(states "$mid")"
step "   ok: exit 1, Reason=PartitionConfig, both jobs cancelled"

step "3. one array task fails part-way; its merge must end, the resubmitted task resume its shard"
# A wrapper that lets shard 2 fail the first time: it runs the shard, then leaves it as a
# task killed after 2 runs leaves it (2 complete lines and a torn third, no summary.json) and
# exits 1. Every other call is plain avsim.
cat >"$WORK/flaky-avsim" <<EOF
#!/bin/bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 2 ] && [ ! -e "$WORK/failed-once" ]; then
    touch "$WORK/failed-once"
    "$AVSIM" "\$@" || exit
    dir=\${@: -1}
    head -n 2 "\$dir/runs.jsonl" >"\$dir/part" && printf '{"run":8,"se' >>"\$dir/part"
    mv "\$dir/part" "\$dir/runs.jsonl" && rm "\$dir/summary.json"
    echo "flaky-avsim: shard 2 killed after 2 runs" >&2
    exit 1
fi
exec "$AVSIM" "\$@"
EOF
chmod +x "$WORK/flaky-avsim"
out=$(AVSIM=$WORK/flaky-avsim RUNS=$RUNS SHARDS=$SHARDS SCENARIO=$scenario OUT=$WORK/flaky "$repo/$submit")
echo "$out"
ids "$out"
wait_job "$jid"
wait_job "$mid" # an afterok merge would stay PENDING (DependencyNeverSatisfied) here forever
[ "$(states "$jid" | grep -c FAILED)" = 1 ] || fail "expected one failed task: $(states "$jid" | tr '\n' ' ')"
[ "$(states "$mid")" = FAILED ] || fail "the merge after a failed task: $(states "$mid"), expected FAILED"
msg=$(cat "avsim-merge-$mid.out")
echo "$msg"
grep -q "1 of 4 shards are not complete: 2" <<<"$msg" || fail "the merge does not name the missing shard"
resubmit=$(grep -o 'deploy/slurm/submit.sh --array=[0-9,]*' <<<"$msg") || fail "the merge gives no resubmit command"
[ "$resubmit" = "deploy/slurm/submit.sh --array=2" ] || fail "resubmit command: $resubmit"
[ ! -e "$WORK/flaky/all" ] || fail "the refused merge wrote $WORK/flaky/all"

step "   resubmit as the docs say: $resubmit"
out=$(AVSIM=$WORK/flaky-avsim RUNS=$RUNS SHARDS=$SHARDS SCENARIO=$scenario OUT=$WORK/flaky "$repo/$submit" --array=2)
echo "$out"
ids "$out"
wait_job "$jid"
wait_job "$mid"
[ "$(states "$jid")" = COMPLETED ] || fail "resubmitted task: $(states "$jid")"
[ "$(states "$mid")" = COMPLETED ] || fail "merge after the resubmit: $(states "$mid"); $(cat avsim-merge-"$mid".out)"
log=$(cat "avsim-batch-${jid}_2.out")
echo "$log" | head -n 2
grep -q "runs            12..18 of 24 (shard 2/4): 2 found finished, 4 run now; a torn last line was cut" <<<"$log" ||
    fail "the resubmitted task did not resume its own shard 2/4"
cmp "$reference" "$WORK/flaky/all/runs.jsonl" || fail "merged runs.jsonl after the resubmit differs from one machine"
step "   ok: shard 2/4 resumed (2 kept, 4 run), merged runs.jsonl byte-identical"

step "   re-merge with --merge-only into the existing $WORK/flaky/all"
out=$(SHARDS=$SHARDS OUT=$WORK/flaky "$repo/$submit" --merge-only)
echo "$out"
ids "$out"
wait_job "$mid"
[ "$(states "$mid")" = COMPLETED ] || fail "--merge-only: $(states "$mid"); $(cat avsim-merge-"$mid".out)"
cmp "$reference" "$WORK/flaky/all/runs.jsonl" || fail "re-merged runs.jsonl differs"
step "   ok"

step "   a shard whose directory is gone, resubmitted alone, runs its own shard again"
rm -rf "$WORK/flaky/shard-1"
out=$(RUNS=$RUNS SHARDS=$SHARDS SCENARIO=$scenario OUT=$WORK/flaky "$repo/$submit" --array=1)
echo "$out"
ids "$out"
wait_job "$jid"
wait_job "$mid"
[ "$(states "$mid")" = COMPLETED ] || fail "merge after re-running shard 1: $(states "$mid"); $(cat avsim-merge-"$mid".out)"
grep -q "(shard 1/4): 0 found finished, 6 run now" "avsim-batch-${jid}_1.out" || fail "task 1 did not run shard 1/4"
cmp "$reference" "$WORK/flaky/all/runs.jsonl" || fail "merged runs.jsonl after re-running shard 1 differs"
step "   ok"
step "PASS: every check of the Slurm recipe passed"
