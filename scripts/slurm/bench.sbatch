#!/usr/bin/env bash
# One benchmark suite as a Slurm job array, one shard per task, then a merge job that writes
# the report (identical to a single-machine run's, apart from its wall-clock "Cost" section).
# Run it (do not sbatch it) from anywhere, after `./scripts/main.sh` has built
# target/release/ieve and, for table1/table2, `ieve scenes generate --split val` + `ieve
# episodes generate --split val` have written the val split (on a file system the nodes share):
#
#   SUITE=table1 SHARDS=16 scripts/slurm/bench.sbatch      # submits the array and the merge
#
# Each task runs `ieve bench run --shard $SLURM_ARRAY_TASK_ID/$SHARDS` into
# $OUT-shards/$SLURM_ARRAY_TASK_ID (resumable: resubmitting a failed task continues it); the
# merge job runs `ieve bench merge --out $OUT` over exactly those SHARDS folders once every
# task succeeded. Slurm's logs go to $OUT-shards/slurm-*.out. Jobs run in the repository root.
#
# Settings (environment), with their defaults:
#   SUITE=table1      smoke, table1, table2 or a suite FILE.json
#   SHARDS=16         tasks of the array
#   EPISODES=         episodes file or split folder (empty: the suite's default_episodes)
#   LIMIT=            that many episodes, evenly spread (`--limit`; empty: all)
#   VARIANTS=         only these variants, comma-separated (`--variants`; empty: all)
#   OUT=runs/$SUITE   the merged run folder (shards beside it, in $OUT-shards/)
#   BIN=target/release/ieve
#   CPUS=8            --cpus-per-task of each shard (its --threads); at most a node's CPUs
#   MEM=16G           --mem of each shard
#   TIME=08:00:00     --time of each shard
#   SBATCH_ARGS=      more sbatch options for both jobs (e.g. "--partition=cpu --account=x")
# The environment (IEVE_MODELS_DIR, ORT_DYLIB_PATH, RUST_LOG, ...) goes with the jobs. A task
# that fails (and so cancels the merge) is finished by running this script again: the shards
# resume, and what they recorded is not run again.
# Checked on a one-node cluster by scripts/slurm/test-cluster.sh.
#SBATCH --job-name=ieve-bench
set -euo pipefail
SUITE=${SUITE:-table1}
SHARDS=${SHARDS:-16}
EPISODES=${EPISODES:-}
LIMIT=${LIMIT:-}
VARIANTS=${VARIANTS:-}
OUT=${OUT:-runs/$SUITE}
BIN=${BIN:-target/release/ieve}
if [[ -z "${SLURM_JOB_ID:-}" ]]; then
  # Not inside Slurm: submit the array, then the merge depending on it.
  self=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")
  cd "$(dirname "$self")/../.."
  shards="$OUT-shards"
  mkdir -p "$shards"
  biggest=$(sinfo -h -o %c 2>/dev/null | tr -d + | sort -n | tail -n 1 || true)
  if [[ -n "$biggest" && "$biggest" -lt "${CPUS:-8}" ]]; then
    echo "warning: CPUS=${CPUS:-8} but the largest node has $biggest: the shards would pend" \
      "for ever (Reason=PartitionConfig); set CPUS=$biggest or less" >&2
  fi
  # VARIANTS holds commas, which --export=NAME=VALUE would split: these go through ALL.
  export LIMIT VARIANTS
  # shellcheck disable=SC2206  # SBATCH_ARGS: options split on spaces
  extra=(${SBATCH_ARGS:-})
  array=$(sbatch --parsable --chdir="$PWD" --array=0-$((SHARDS - 1)) \
    --cpus-per-task="${CPUS:-8}" --mem="${MEM:-16G}" --time="${TIME:-08:00:00}" \
    --output="$shards/slurm-%A_%a.out" "${extra[@]}" \
    --export=ALL,SUITE="$SUITE",SHARDS="$SHARDS",EPISODES="$EPISODES",OUT="$OUT",BIN="$BIN" \
    "$self")
  array=${array%%;*}
  dirs=$(for ((i = 0; i < SHARDS; i++)); do printf ' %q' "$shards/$i"; done)
  merge=$(sbatch --parsable --chdir="$PWD" --dependency=afterok:"$array" \
    --job-name=ieve-merge --cpus-per-task=1 --time=00:30:00 \
    --output="$shards/slurm-merge-%j.out" "${extra[@]}" \
    --wrap="exec $(printf '%q' "$BIN") bench merge --out $(printf '%q' "$OUT")$dirs")
  merge=${merge%%;*}
  echo "submitted array $array ($SHARDS shards of $SUITE) and its merge $merge: $OUT"
  exit 0
fi
episodes=()
[[ -z "$EPISODES" ]] || episodes=(--episodes "$EPISODES")
[[ -z "$LIMIT" ]] || episodes+=(--limit "$LIMIT")
[[ -z "$VARIANTS" ]] || episodes+=(--variants "$VARIANTS")
exec "$BIN" bench run --suite "$SUITE" "${episodes[@]}" \
  --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --out "$OUT-shards/$SLURM_ARRAY_TASK_ID"
