#!/usr/bin/env bash
# RUSTC_WRAPPER for the fuzz build: adds libFuzzer's coverage instrumentation (the flags
# `cargo fuzz build --sanitizer none` passes, all stable `-C` options) to the crates whose code
# parses user files, and builds the rest (wgpu, rapier, ...) plainly, which keeps a build on a
# busy machine shorter and the executions faster. The first argument is the real rustc.
set -euo pipefail
rustc=$1
shift
name=""
prev=""
for a in "$@"; do
    if [[ $prev == --crate-name ]]; then name=$a; fi
    prev=$a
done
case "$name" in
    ieve_* | fuzz_targets | scene_* | episodes | agent_config | thresholds | suite_env | match_png | \
        reid_sequences | seg_index | run_config | \
        serde_json | gltf | gltf_json | flate2 | miniz_oxide | image | png | fdeflate | zune_jpeg | \
        zune_core | base64)
        exec "$rustc" "$@" --cfg fuzzing -Cpasses=sancov-module \
            -Cllvm-args=-sanitizer-coverage-level=4 \
            -Cllvm-args=-sanitizer-coverage-inline-8bit-counters \
            -Cllvm-args=-sanitizer-coverage-pc-table \
            -Cllvm-args=-sanitizer-coverage-trace-compares
        ;;
    *) exec "$rustc" "$@" ;;
esac
