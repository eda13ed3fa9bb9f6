#!/usr/bin/env bash
# Issue 16's probes of the runtime routes not taken, recorded in runs/bench/2026-12-24-epyc-bf16-matching/probes/:
# OpenVINO's per-shape cost and its runtime cache (shapes.py), int8 (int8.py: NNCF for DISK,
# ONNX Runtime's dynamic quantisation for a LightGlue layer) and ONNX Runtime's OpenVINO
# execution provider (ort_openvino_ep.py). Each probe runs in a venv of its own in the cache,
# from pinned wheels; nothing here is part of the product.
#   scripts/bench/runtime_probes.sh TRAIN_REID_DIR VAL_REID_DIR OUT_DIR
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
train=$1 val=$2 out=$3
mkdir -p "$out"
CACHE=${IEVE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ieve}
models=${IEVE_MODELS_DIR:-assets/models}
venv() {  # venv NAME PACKAGE...
  local dir="$CACHE/probe-$1"; shift
  [ -x "$dir/bin/python" ] || python3 -m venv "$dir"
  "$dir/bin/pip" install -q "$@"
  printf '%s\n' "$dir/bin/python"
}
py=$(venv nncf nncf==3.4.0 openvino==2026.4.1 onnxruntime==1.32.0 onnx==1.23.2 pillow==13.0.0 numpy==2.4.6)
"$py" scripts/bench/probes/shapes.py "$models/lightglue_layer0.onnx" > "$out/shapes.json"
"$py" scripts/bench/probes/int8.py "$models" "$train" "$val" > "$out/int8.json"
py=$(venv ortov onnxruntime-openvino==1.24.1 numpy==2.4.6)
"$py" scripts/bench/probes/ort_openvino_ep.py "$models" > "$out/ort-openvino-ep.json"
