#!/usr/bin/env bash
# Trains the learned exploration policy (IEVE's RL_Policy network; imitation of the frontier
# explorer with DAgger, then PPO) in the map-level environment on the train houses, and exports
# it to ONNX: ./scripts/train-explore.sh [explore_ppo.py args]
# (default out: runs/train/explore-rl/). Set-up as the README's commands do it (scripts/setup.sh),
# then the training environment (scripts/setup-train.sh: torch from the export environment), the
# release build, the first $IEVE_TRAIN_HOUSES (default 12) train houses and their episodes when
# missing (about a minute each step), then python/train/explore_ppo.py. The agent runs the result
# with `--explore rl --explore-policy runs/train/explore-rl/explore-rl.onnx`; the committed
# policy (assets/policies/) came from this command (see assets/policies/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked --quiet
python=$(scripts/setup-train.sh)
houses=${IEVE_TRAIN_HOUSES:-12}
bin=target/release/ieve
last=$(printf 'scenes/train/train-%03d.glb' $((houses - 1)))
[[ -f $last ]] || "$bin" scenes generate --split train --limit "$houses"
[[ -f scenes/train/episodes/train/train.json.gz ]] ||
  "$bin" episodes generate --split train --limit "$houses"
exec "$python" python/train/explore_ppo.py --episodes scenes/train/episodes/train \
  --out runs/train/explore-rl "$@"
