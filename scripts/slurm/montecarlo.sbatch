#!/bin/bash
# One shard of a Monte Carlo batch, as one task of a Slurm job array.
# Submit from the repository root (see docs/cluster.md), e.g.
#
#   export RUN=/scratch/$USER/mc-s1 SHARDS=100 SAMPLES=10000 SEED=1
#   mkdir -p "$RUN/logs"
#   sbatch --parsable --array=0-$((SHARDS - 1)) --output="$RUN/logs/shard-%a.out" \
#       scripts/slurm/montecarlo.sbatch
#
# Task I runs `xtask montecarlo --shard I/SHARDS --out RUN/shard-I`. SHARDS is
# given, not taken from SLURM_ARRAY_TASK_COUNT, so that a task rerun alone
# (`sbatch --array=I ...`, where the count is 1) is the same shard. A rerun
# resumes from the shard's journal and computes only the missing samples.
#
# Environment (sbatch passes the submitter's by default):
#   RUN      the batch folder (absolute path on a shared file system)   required
#   SHARDS   K, the number of shards = array tasks                      required
#   SAMPLES  samples of the whole batch                                 required
#   SEED     master seed (default 1)
#   SCENARIO the scenario file (default: xtask's own, scenarios/paper.ron in
#            the workspace the binary was built in). summary.json records it
#            as given: compare runs made with the same string.
#   XTASK    the release binary (default SLURM_SUBMIT_DIR/target/release/xtask)
#SBATCH --job-name=airship-mc
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=02:00:00
set -euo pipefail

: "${RUN:?set RUN to the batch folder}" "${SHARDS:?set SHARDS}" "${SAMPLES:?set SAMPLES}"
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=0-$((SHARDS - 1))}"
submit_dir=${SLURM_SUBMIT_DIR:-$PWD}
xtask=${XTASK:-$submit_dir/target/release/xtask}
scenario_arg=()
[[ -z ${SCENARIO:-} ]] || scenario_arg=(--scenario "$SCENARIO")
i=$SLURM_ARRAY_TASK_ID
if ((i < 0 || i >= SHARDS)); then
    echo "task $i is outside shards 0..$((SHARDS - 1))" >&2
    exit 2
fi

echo "shard $i/$SHARDS of $SAMPLES samples, seed ${SEED:-1}, on $(hostname -s)" \
    "with ${SLURM_CPUS_PER_TASK:-1} CPUs (job ${SLURM_ARRAY_JOB_ID:-?}_$i)"
exec "$xtask" montecarlo ${scenario_arg[@]+"${scenario_arg[@]}"} --samples "$SAMPLES" --seed "${SEED:-1}" \
    --shard "$i/$SHARDS" --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$RUN/shard-$i"
