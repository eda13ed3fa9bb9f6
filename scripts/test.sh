#!/usr/bin/env bash
# The test command: set-up (see scripts/setup.sh), then the whole workspace's tests, release
# build (the renderer and the generators are CPU-heavy; debug builds test far slower).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo test --workspace --release --locked "$@"
