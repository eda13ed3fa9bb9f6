#!/usr/bin/env bash
# The main job: set-up (see scripts/setup.sh), a release build, then the benchmark.
#
#   ./scripts/main.sh          the smoke suite on the 12 embedded smoke episodes (minutes):
#                              runs/smoke/report.md, plus a render of every smoke house
#                              (runs/smoke-render/) and the render and environment benchmarks
#   ./scripts/main.sh --full   Tables 1 and 2 on the 1,000-episode val split (generates the val
#                              houses and episodes first when they are missing):
#                              runs/table1/report.md, runs/table2/report.md
#
# Extra arguments after the mode go to `ieve bench run` (e.g. --limit 100, --threads 8,
# --shard 0/4); see scripts/slurm/bench.sbatch for a cluster.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=smoke
if [[ "${1:-}" == "--full" ]]; then
  mode=full
  shift
fi
source scripts/setup.sh
cargo build --release --locked
bin=target/release/ieve
if [[ "$mode" == smoke ]]; then
  for scene in scenes/smoke/*.glb; do
    name=$(basename "$scene" .glb)
    "$bin" render --scene "$scene" --out "runs/smoke-render/$name" > /dev/null
    echo "rendered $scene -> runs/smoke-render/$name"
  done
  echo "== smoke suite on the smoke episodes"
  "$bin" bench run --suite smoke --out runs/smoke "$@"
  "$bin" perf render --scene scenes/smoke/smoke-000.glb
  "$bin" perf sim
else
  if [[ ! -f scenes/val/val-035.glb ]]; then
    "$bin" scenes generate --split val
  fi
  if [[ ! -f scenes/val/episodes/val/val.json.gz ]]; then
    "$bin" episodes generate --split val
  fi
  for suite in table1 table2; do
    echo "== $suite on the val split"
    "$bin" bench run --suite "$suite" --episodes scenes/val/episodes/val --out "runs/$suite" "$@"
  done
fi
