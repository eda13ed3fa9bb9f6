#!/usr/bin/env bash
# Issue 19 (1): `ieve bench run` must never crash at exit after writing everything. Runs the
# smoke suite with `--limit 1` N times (default 200), each in a fresh folder, alternating one
# and two worker threads, and counts the runs that did not exit 0 (139 = SIGSEGV, 134 = abort).
# Not part of scripts/test.sh (about 6 s a run); the figures are in runs/bench/2026-12-18-xeon-amx-reliability/.
#
#   scripts/tests/exit-race.sh [N] [BIN]     prints "N runs, K failed (exit codes: ...)"
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
n=${1:-200}
bin=${2:-target/release/ieve}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
d=$(mktemp -d "${TMPDIR:-/tmp}/ieve-exit-race.XXXXXX")
trap 'rm -rf "$d"' EXIT
failed=0 codes=()
for i in $(seq "$n"); do
  rm -rf "$d/x"
  "$bin" bench run --suite smoke --limit 1 --threads $((1 + i % 2)) --out "$d/x" > "$d/log" 2>&1
  rc=$?
  if [[ $rc -ne 0 ]]; then
    failed=$((failed + 1))
    codes+=("run $i: $rc")
    tail -3 "$d/log" >&2
  fi
done
echo "$n runs, $failed failed${codes:+ (${codes[*]})}"
[[ $failed -eq 0 ]]
