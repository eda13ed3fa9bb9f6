#!/usr/bin/env bash
# One benchmark suite over the val split as a Slurm job array, one shard per task, then a
# merge job that writes the report (identical to a single-machine run's, apart from its
# wall-clock "Cost" section). Submit from the repository root, after `./scripts/main.sh` has
# built target/release/ieve and `ieve scenes generate --split val` + `ieve episodes generate
# --split val` have written the val split (on a shared file system):
#
#   SUITE=table1 SHARDS=16 scripts/slurm/bench.sbatch      # submits the array and the merge
#
# Each task runs `ieve bench run --shard $SLURM_ARRAY_TASK_ID/$SHARDS` into
# runs/$SUITE-shards/$SLURM_ARRAY_TASK_ID (resumable: resubmitting a failed task continues it);
# the merge job runs `ieve bench merge --out runs/$SUITE runs/$SUITE-shards/*` once all tasks
# succeeded.
#SBATCH --job-name=ieve-bench
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=08:00:00
#SBATCH --output=runs/slurm-%x-%A_%a.out
set -euo pipefail
SUITE=${SUITE:-table1}
SHARDS=${SHARDS:-16}
EPISODES=${EPISODES:-scenes/val/episodes/val}
BIN=${BIN:-target/release/ieve}
if [[ -z "${SLURM_JOB_ID:-}" ]]; then
  # Not inside Slurm: submit the array, then the merge depending on it.
  mkdir -p runs
  array=$(sbatch --parsable --array=0-$((SHARDS - 1)) \
    --export=ALL,SUITE="$SUITE",SHARDS="$SHARDS",EPISODES="$EPISODES",BIN="$BIN" "$0")
  sbatch --dependency=afterok:"$array" --job-name=ieve-merge --cpus-per-task=1 --time=00:30:00 \
    --output="runs/slurm-merge-$SUITE-%j.out" \
    --wrap="$BIN bench merge --out runs/$SUITE runs/$SUITE-shards/*"
  echo "submitted array $array ($SHARDS shards of $SUITE) and its merge"
  exit 0
fi
"$BIN" bench run --suite "$SUITE" --episodes "$EPISODES" \
  --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --out "runs/$SUITE-shards/$SLURM_ARRAY_TASK_ID"
