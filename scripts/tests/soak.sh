#!/usr/bin/env bash
# Issue 19: a batch killed at random moments and resumed must end equal, timing fields aside, to
# an uninterrupted run. Runs the shortest-path + random suite over EPISODES (default: the val
# split, LIMIT 200 episodes) once without interruption, then again killed with SIGKILL after a
# random 1..MAX_S seconds KILLS times (default 20, 8 s), resumed after each kill and run to the
# end; then compares every variant's records (without wall-clock fields) and results.json.
#
#   scripts/tests/soak.sh [KILLS] [LIMIT] [EPISODES] [MAX_S]    prints the kills and "equal"
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
kills=${1:-20}
limit=${2:-200}
episodes=${3:-scenes/val/episodes/val}
max_s=${4:-8}
bin=${BIN:-target/release/ieve}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
d=$(mktemp -d "${TMPDIR:-/tmp}/ieve-soak.XXXXXX")
trap 'rm -rf "$d"' EXIT
cat > "$d/suite.json" <<JSON
{"format": "ieve-bench-suite/1", "name": "soak",
 "description": "Reference agents for the interruption soak (scripts/tests/soak.sh).",
 "default_episodes": "$episodes",
 "variants": [{"name": "shortest-path", "label": "Shortest path", "agent": {"kind": "shortest-path"}},
              {"name": "random", "label": "Random", "agent": {"kind": "random"}}]}
JSON
run() { "$bin" bench run --suite "$d/suite.json" --limit "$limit" --threads 2 --out "$1" > "$1.log" 2>&1; }
start=$(date +%s)
run "$d/ref"
echo "uninterrupted: $(( $(date +%s) - start )) s"
RANDOM=19
done_kills=0
for i in $(seq "$kills"); do
  "$bin" bench run --suite "$d/suite.json" --limit "$limit" --threads 2 --out "$d/soak" \
    >> "$d/soak.log" 2>&1 &
  pid=$!
  sleep "$(( RANDOM % max_s + 1 )).$(( RANDOM % 10 ))"
  if kill -9 "$pid" 2>/dev/null; then
    done_kills=$((done_kills + 1))
  fi
  wait "$pid" 2>/dev/null || true
  n=$(cat "$d"/soak/*/episodes.jsonl 2>/dev/null | wc -l)
  echo "kill $i: $n records so far"
done
run "$d/soak"
echo "$done_kills kills landed before the run ended"
python3 - "$d/ref" "$d/soak" <<'PY'
import json, pathlib, sys
ref, soak = map(pathlib.Path, sys.argv[1:])
def records(root):
    out = {}
    for f in sorted(root.glob("*/episodes.jsonl")):
        for line in f.read_text().splitlines():
            r = json.loads(line)
            for k in ("wall_secs", "cost"):
                r.pop(k, None)
            out[(f.parent.name, r["scene_id"], r["episode_id"])] = r
    return out
a, b = records(ref), records(soak)
bad = [k for k in a if a[k] != b.get(k)] + [k for k in b if k not in a]
ra = json.loads((ref / "results.json").read_text())
rb = json.loads((soak / "results.json").read_text())
if bad or ra != rb:
    print(f"DIFFER: {len(bad)} records, results.json equal: {ra == rb}; first: {bad[:3]}")
    sys.exit(1)
print(f"equal: {len(a)} records and results.json")
PY
