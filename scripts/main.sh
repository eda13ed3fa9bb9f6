#!/usr/bin/env bash
# The main job: set-up (see scripts/setup.sh), a release build, then render every embedded
# smoke scene from its default pose into runs/smoke-render/ and run the render benchmark.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked
bin=target/release/ieve
for scene in scenes/smoke/*.glb; do
  name=$(basename "$scene" .glb)
  "$bin" render --scene "$scene" --out "runs/smoke-render/$name"
done
"$bin" bench render --scene scenes/smoke/smoke-000.glb
