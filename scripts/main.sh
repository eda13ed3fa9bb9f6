#!/usr/bin/env bash
# The main job: set-up (see scripts/setup.sh), a release build, then on the embedded smoke
# houses and episodes: a render of every house (runs/smoke-render/), the reference agents over
# the smoke episodes (runs/smoke-shortest-path/, runs/smoke-random/), and the render and
# environment benchmarks.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked
bin=target/release/ieve
for scene in scenes/smoke/*.glb; do
  name=$(basename "$scene" .glb)
  "$bin" render --scene "$scene" --out "runs/smoke-render/$name" > /dev/null
  echo "rendered $scene -> runs/smoke-render/$name"
done
for agent in shortest-path random; do
  echo "== $agent agent on the smoke episodes"
  "$bin" run --agent "$agent" --episodes scenes/smoke/episodes/smoke --out "runs/smoke-$agent"
done
"$bin" bench render --scene scenes/smoke/smoke-000.glb
"$bin" bench sim
