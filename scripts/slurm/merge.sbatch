#!/bin/bash
# Merge the shards of a Monte Carlo batch once they are all done. Submit it
# with a dependency on the array job (see docs/cluster.md):
#
#   sbatch --dependency=afterok:$ARRAY_JOB_ID --kill-on-invalid-dep=yes \
#       --output="$RUN/logs/merge.out" scripts/slurm/merge.sbatch
#
# Environment: RUN and SHARDS as for montecarlo.sbatch; XTASK (default
# SLURM_SUBMIT_DIR/target/release/xtask). Writes RUN/merged/, byte-identical
# to what the unsharded batch writes.
#SBATCH --job-name=airship-mc-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=00:30:00
set -euo pipefail

: "${RUN:?set RUN to the batch folder}" "${SHARDS:?set SHARDS}"
xtask=${XTASK:-${SLURM_SUBMIT_DIR:-$PWD}/target/release/xtask}

shards=()
missing=()
for ((i = 0; i < SHARDS; i++)); do
    shards+=("$RUN/shard-$i")
    [[ -f $RUN/shard-$i/summary.json ]] || missing+=("$i")
done
if ((${#missing[@]})); then
    (
        IFS=,
        echo "shards not complete: ${missing[*]}; rerun them with sbatch --array=${missing[*]} scripts/slurm/montecarlo.sbatch" >&2
    )
    exit 1
fi
exec "$xtask" merge "${shards[@]}" --out "$RUN/merged"
