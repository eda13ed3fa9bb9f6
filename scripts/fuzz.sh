#!/usr/bin/env bash
# Coverage-guided fuzzing of every loader a user feeds (issue 19): builds the libFuzzer targets
# of fuzz/ on stable Rust (no sanitizer: fuzz/rustc-sancov.sh adds the coverage flags
# `cargo fuzz build -s none` would), seeds each corpus from the committed files
# (fuzz/seeds.py), runs each target for MINUTES (default 5) and prints executions and findings
# per target. Not part of CI; the fuzz crate is outside the main workspace.
#
#   scripts/fuzz.sh [MINUTES] [TARGET...]      e.g. scripts/fuzz.sh 10 episodes match_png
#
# Corpora grow in fuzz/corpus/<target>/ (kept between runs), findings land in
# fuzz/artifacts/<target>/ (crash-*, timeout-*, oom-*), logs in fuzz/logs/<target>.log; all
# three are git-ignored. Reproduce a finding with fuzz/target/x86_64-unknown-linux-gnu/release/
# <target> fuzz/artifacts/<target>/<file>. Limits: FUZZ_TIMEOUT_S (10) per input,
# FUZZ_RSS_MB (2048; 4096 for match_onnx, which holds 16 matchers' models), FUZZ_MAX_LEN
# (65536 bytes), FUZZ_MAX_ALLOC_MB (1024, one allocation); FUZZ_PARALLEL=1 runs the targets
# side by side. match_onnx loads the models of ./scripts/setup-models.sh.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
minutes=${1:-5}
shift || true
all=(scene_annotation scene_glb hm3d episodes agent_config thresholds suite match_png match_onnx
     reid_sequences seg_index run_config)
targets=("${@:-${all[@]}}")
triple=$(rustc -vV | sed -n 's/^host: //p')
# Outside the repository's target/: instrumented objects must not mix with CI's.
export CARGO_TARGET_DIR=$PWD/target
export RUSTC_WRAPPER=$PWD/rustc-sancov.sh
# No --target would instrument build scripts and proc macros too (they then fail to link).
nice -n 15 cargo build --release --locked --target "$triple" $(printf -- '--bin %s ' "${targets[@]}")
bin=$CARGO_TARGET_DIR/$triple/release
python3 seeds.py seeds
mkdir -p logs corpus artifacts
# The targets' scratch files (inputs written for loaders that take a path), on a tmpfs.
TMPDIR=$(mktemp -d "$( [[ -d /dev/shm ]] && echo /dev/shm || echo "${TMPDIR:-/tmp}")/ieve-fuzz.XXXXXX")
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT
run() {
  local t=$1
  # libFuzzer exits non-zero on a finding; the summary reports it.
  nice -n 15 "$bin/$t" "corpus/$t" "seeds/$t" \
    -max_total_time=$((minutes * 60)) -timeout="${FUZZ_TIMEOUT_S:-10}" \
    -rss_limit_mb="${FUZZ_RSS_MB:-$([[ $t == match_onnx ]] && echo 4096 || echo 2048)}" -max_len="${FUZZ_MAX_LEN:-65536}" \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"logs/$t.log" 2>&1 || true
}
declare -A before
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  before[$t]=$(ls "artifacts/$t" | wc -l)
  # FUZZ_PARALLEL=1: all targets at once (MINUTES each, in parallel).
  if [[ ${FUZZ_PARALLEL:-0} == 1 ]]; then run "$t" & else run "$t"; fi
done
wait
printf '%-18s %12s %9s %7s %9s  %s\n' target executions exec/s cov corpus findings
for t in "${targets[@]}"; do
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "logs/$t.log" | tail -1)
  # Without final stats (a finding), the last status line's count.
  runs=${runs:-$(grep -o '^#[0-9]*' "logs/$t.log" | tail -1 | tr -d '#')}
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "logs/$t.log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "logs/$t.log" | tail -1 | cut -d' ' -f2)
  corpus=$(ls "corpus/$t" | wc -l)
  found=$(($(ls "artifacts/$t" | wc -l) - before[$t]))
  printf '%-18s %12s %9s %7s %9s  %s\n' "$t" "${runs:-?}" "${rate:-?}" "${cov:-?}" "$corpus" \
    "$found$( ((found)) && printf ' (%s)' "$(ls -t "artifacts/$t" | head -"$found" | tr '\n' ' ')")"
done
