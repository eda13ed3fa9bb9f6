#!/usr/bin/env bash
# Issue 39: two writers, one folder. ROUNDS times (default 20): two `ieve bench run` processes
# with different plans (the references over EPISODES, LIMIT episodes; one plan with
# env.max_steps 5) start together on one fresh run folder; after a random 0..MAX_S seconds both
# are killed (SIGKILL) if still running; then the folder is resumed with the plan its plan.json
# holds and run to the end. Each round checks: never both ran to exit 0 while the other also
# wrote (one is refused, by the folder's lock or by its plan), every record carries the
# fingerprint of the plan that stayed (nothing mixed), and every planned episode of every
# variant has exactly one finished record (nothing lost, nothing twice).
#
#   scripts/tests/race-soak.sh [ROUNDS] [LIMIT] [EPISODES] [MAX_S]    prints one line a round
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
rounds=${1:-20}
limit=${2:-6}
episodes=${3:-scenes/smoke/episodes/smoke}
max_s=${4:-3}
bin=${BIN:-target/release/ieve}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
d=$(mktemp -d "${TMPDIR:-/tmp}/ieve-race-soak.XXXXXX")
trap 'rm -rf "$d"' EXIT
suite() { # NAME MAX_STEPS
  cat > "$d/$1.json" <<JSON
{"format": "ieve-bench-suite/1", "name": "race", "env": {"max_steps": $2},
 "description": "Reference agents for the two-writer soak (scripts/tests/race-soak.sh).",
 "default_episodes": "$episodes",
 "variants": [{"name": "shortest-path", "label": "Shortest path", "agent": {"kind": "shortest-path"}},
              {"name": "random", "label": "Random", "agent": {"kind": "random"}}]}
JSON
}
suite long 200
suite short 5
run() { # SUITE OUT LOG
  "$bin" bench run --suite "$d/$1.json" --limit "$limit" --threads 1 --out "$2" >> "$3" 2>&1
}
# The same in the background, as the process itself (so that `kill` reaches it): its pid in $!.
start() { # SUITE OUT LOG
  ( exec "$bin" bench run --suite "$d/$1.json" --limit "$limit" --threads 1 --out "$2" \
      >> "$3" 2>&1 ) &
}
RANDOM=39
for i in $(seq "$rounds"); do
  out="$d/round-$i"
  log="$d/round-$i.log"
  start long "$out" "$log"; a=$!
  start short "$out" "$log"; b=$!
  sleep "$(( RANDOM % (max_s + 1) )).$(( RANDOM % 10 ))"
  kill -9 "$a" "$b" 2>/dev/null || true
  ra=0; wait "$a" || ra=$?
  rb=0; wait "$b" || rb=$?
  if [[ $ra -eq 0 && $rb -eq 0 ]]; then
    echo "round $i: both runs exited 0"; cat "$log"; exit 1
  fi
  refused=$(grep -c "one process at a time writes this folder\|holds another run" "$log" || true)
  # Resume with the plan the folder holds (the long one when neither wrote a plan).
  which=long
  if [[ -f "$out/plan.json" ]] && grep -q '"max_steps": 5' "$out/plan.json"; then
    which=short
  fi
  run "$which" "$out" "$log" || { echo "round $i: the resume failed"; cat "$log"; exit 1; }
  python3 - "$out" "$limit" "$i" "$ra" "$rb" "$refused" <<'PY'
import json, pathlib, sys
out, limit, i, ra, rb, refused = pathlib.Path(sys.argv[1]), *map(int, sys.argv[2:])
plan = json.loads((out / "plan.json").read_text())
max_steps = plan["suite"]["env"]["max_steps"]
keys = {tuple(k) for k in plan["episode_keys"]}
for v in plan["suite"]["variants"]:
    f = out / v["name"] / "episodes.jsonl"
    recs = [json.loads(l) for l in f.read_text().splitlines() if l.strip()]
    prints = {r.get("fingerprint") for r in recs}
    finished = [(r["scene_id"], r["episode_id"]) for r in recs if not r.get("error")]
    bad = []
    if len(prints) != 1 or None in prints:
        bad.append(f"fingerprints {prints}")
    if any(r["steps"] > max_steps for r in recs):
        bad.append(f"a record longer than the plan's {max_steps} steps")
    if set(finished) != keys or len(finished) != len(keys):
        bad.append(f"{len(finished)} finished records of {len(keys)} episodes")
    if any(r["variant"] != v["name"] for r in recs):
        bad.append("a record of another variant")
    if bad:
        print(f"round {i}: {v['name']}: " + "; ".join(bad))
        sys.exit(1)
print(f"round {i}: exits {ra} / {rb}, {refused} refused, resumed to {len(keys)} episodes "
      f"x {len(plan['suite']['variants'])} variants of the max_steps {max_steps} plan: "
      f"nothing mixed, nothing lost")
PY
done
echo "all $rounds rounds: one plan per folder, every episode once"
