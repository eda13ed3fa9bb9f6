#!/usr/bin/env bash
# Trains the instance segmenter of `--perception onnx` (LR-ASPP MobileNetV3, from scratch) on
# renders of the train houses, exports it to ONNX and measures it on renders of val houses:
# ./scripts/train-segmenter.sh [seg_train.py args] (out: $IEVE_SEG_OUT, default
# runs/train/segmenter/).
# Set-up as the README's commands do it (scripts/setup.sh), the training environment
# (scripts/setup-train.sh), the release build; the first $IEVE_TRAIN_HOUSES (default 12) train
# houses and $IEVE_VAL_HOUSES (default 12) val houses with their episodes when missing; the
# datasets (python/train/seg_data.py: 400 walks over train, 108 over val, into runs/seg/) when
# missing; python/train/seg_train.py; then `ieve seg evaluate` on val into <out>/eval-val/.
# The agent runs the result with `--config <out>/agent.json`.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --release --locked --quiet
python=$(scripts/setup-train.sh)
bin=target/release/ieve
out=${IEVE_SEG_OUT:-runs/train/segmenter}
for split in train val; do
  if [[ $split == train ]]; then houses=${IEVE_TRAIN_HOUSES:-12}; walks=400; seed=0
  else houses=${IEVE_VAL_HOUSES:-12}; walks=108; seed=1; fi
  last=$(printf 'scenes/%s/%s-%03d.glb' "$split" "$split" $((houses - 1)))
  [[ -f $last ]] || "$bin" scenes generate --split "$split" --limit "$houses"
  [[ -f scenes/$split/episodes/$split/$split.json.gz ]] ||
    "$bin" episodes generate --split "$split" --limit "$houses"
  [[ -f runs/seg/$split/index.jsonl ]] ||
    "$python" python/train/seg_data.py --episodes "scenes/$split/episodes/$split" \
      --scenes "scenes/$split" --episodes-limit "$walks" --seed "$seed" --out "runs/seg/$split"
done
"$python" python/train/seg_train.py --train runs/seg/train --val runs/seg/val --out "$out" "$@"
"$bin" seg evaluate --data runs/seg/val --config "$out/agent.json" --out "$out/eval-val"
