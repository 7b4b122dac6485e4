#!/usr/bin/env bash
# Self-test of the one-node Slurm cluster: install, start, run a 4-task job
# array and a job that depends on it, rerun one task alone, stop, and check that
# no daemon is left.
#
#   scripts/slurm/selftest.sh [STATE_DIR]     (default target/slurm-selftest/)
#
# Exit codes: 0 passed; 1 failed; 3 Slurm cannot be installed or started here
# (not root, no package registry): the caller decides whether that is a SKIP.
# The cluster is stopped on every exit (trap). Ends with "selftest: N passed,
# M failed" and the time of each phase.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo_root=$(cd "$here/../.." && pwd)
state=${1:-$repo_root/target/slurm-selftest}
mkdir -p "$state"
state=$(cd "$state" && pwd)
jobs=$state/jobs
wait_s=${SLURM_SELFTEST_TIMEOUT:-120}

passed=0
failed=0
ok() { passed=$((passed + 1)); printf 'ok   %s\n' "$*"; }
bad() { failed=$((failed + 1)); printf 'FAIL %s\n' "$*"; }

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

show_logs() {
    local f
    for f in "$state"/log/*.log "$jobs"/*.out; do
        [[ -s $f ]] || continue
        printf '\n----- tail of %s -----\n' "$f"
        tail -n 20 "$f"
    done
}

t_begin=$(now)

# --- install -----------------------------------------------------------------
rc=0
"$here/install.sh" || rc=$?
if ((rc == 3)); then
    echo "selftest: SKIP: Slurm packages cannot be installed here (install.sh exit 3)" >&2
    exit 3
elif ((rc != 0)); then
    echo "selftest: install.sh failed with exit code $rc" >&2
    exit 1
fi
t_installed=$(now)

# --- start -------------------------------------------------------------------
stopped=0
stop_cluster() {
    ((stopped)) && return 0
    stopped=1
    "$here/cluster.sh" stop "$state" || true
}
trap stop_cluster EXIT
trap 'exit 130' INT TERM

rc=0
"$here/cluster.sh" start "$state" || rc=$?
if ((rc == 3)); then
    echo "selftest: SKIP: the cluster cannot be started here (cluster.sh exit 3)" >&2
    exit 3
elif ((rc != 0)); then
    echo "selftest: FAIL: cluster.sh start exited $rc" >&2
    exit 1
fi
t_started=$(now)
eval "$("$here/cluster.sh" env "$state")"
export SLURM_CONF
ok "cluster up ($SLURM_CONF)"

# --- jobs --------------------------------------------------------------------
rm -rf "$jobs"
mkdir -p "$jobs"
cd "$jobs"

cat >"$jobs/array.sh" <<'EOF'
#!/bin/bash
#SBATCH --job-name=selftest-array
#SBATCH --time=00:05:00
#SBATCH --cpus-per-task=1
#SBATCH --mem=100M
set -euo pipefail
echo "task $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT"
EOF

# The array, then the job that depends on it, submitted before waiting (a
# finished job's record is kept only ~2 s: MinJobAge).
array_id=$(sbatch --parsable --array=0-3 --chdir="$jobs" \
    --output="$jobs/task-%a.out" "$jobs/array.sh")
array_id=${array_id%%;*}
echo "submitted array job $array_id (tasks 0-3)"

rc=0
# shellcheck disable=SC2016 # $i is expanded by the job, not here
timeout "$wait_s" sbatch --wait --parsable --job-name=selftest-merge \
    --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
    --chdir="$jobs" --output="$jobs/merge.out" --time=00:05:00 \
    --wrap 'for i in 0 1 2 3; do cat "task-$i.out"; done' >"$jobs/merge.id" || rc=$?
if ((rc == 0)); then
    ok "dependent job $(cat "$jobs/merge.id") (afterok:$array_id) finished"
else
    bad "dependent job: sbatch --wait exited $rc (124: timed out after ${wait_s} s)"
fi

expected=""
for i in 0 1 2 3; do
    line="task $i of 4"
    expected+="$line"$'\n'
    if [[ -f $jobs/task-$i.out && $(cat "$jobs/task-$i.out") == "$line" ]]; then
        ok "task-$i.out says '$line'"
    else
        bad "task-$i.out: expected '$line', got '$(cat "$jobs/task-$i.out" 2>/dev/null || echo '<missing>')'"
    fi
done
if [[ -f $jobs/merge.out && "$(cat "$jobs/merge.out")"$'\n' == "$expected" ]]; then
    ok "merge.out holds the 4 outputs in order"
else
    bad "merge.out: expected the 4 task lines, got: $(cat "$jobs/merge.out" 2>/dev/null || echo '<missing>')"
fi

# Rerun one task alone, as after a failure: same script, --array=<i>.
rm -f "$jobs/task-2.out"
rc=0
timeout "$wait_s" sbatch --wait --parsable --array=2 --chdir="$jobs" \
    --output="$jobs/task-%a.out" "$jobs/array.sh" >/dev/null || rc=$?
if ((rc == 0)) && [[ $(cat "$jobs/task-2.out" 2>/dev/null) == "task 2 of 1" ]] &&
    [[ ! -e $jobs/task-0.out || $(cat "$jobs/task-0.out") == "task 0 of 4" ]]; then
    ok "task 2 rerun alone (--array=2)"
else
    bad "rerun of task 2: exit $rc, task-2.out: $(cat "$jobs/task-2.out" 2>/dev/null || echo '<missing>')"
fi
t_jobs=$(now)

((failed == 0)) || show_logs

# --- stop --------------------------------------------------------------------
stop_cluster
t_stopped=$(now)

# What is left that is not a zombie waiting for init to reap it.
left=""
for d in /proc/[0-9]*; do
    st=$(cat "$d/stat" 2>/dev/null) || continue
    comm=${st#*(}
    comm=${comm%)*}
    st=${st##*) }
    case $comm in
    slurmctld | slurmd | slurmstepd | munged) [[ ${st%% *} == Z ]] || left+="${d#/proc/} $comm; " ;;
    esac
done
if [[ -z $left ]]; then
    ok "no slurmctld, slurmd, slurmstepd or munged left running"
else
    bad "daemons left running: $left"
fi

echo "times: install $(elapsed "$t_begin" "$t_installed") s, start $(elapsed "$t_installed" "$t_started") s," \
    "jobs $(elapsed "$t_started" "$t_jobs") s, stop $(elapsed "$t_jobs" "$t_stopped") s," \
    "total $(elapsed "$t_begin" "$t_stopped") s"
echo "selftest: $passed passed, $failed failed"
((failed == 0))
