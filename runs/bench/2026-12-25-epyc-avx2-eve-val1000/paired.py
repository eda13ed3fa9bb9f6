"""Paired before/after of the reachability fix: this run's records against the same episodes
of ../eve-val1000 (the same suite, before the fix). Prints, per variant, the episodes in both,
Success@1m before and after, and the share of steps spent in recovery."""

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
BEFORE = HERE.parent / "eve-val1000"


def load(path):
    out = {}
    if path.exists():
        for line in path.read_text().splitlines():
            r = json.loads(line)
            out[(r["scene_id"], r["episode_id"])] = r
    return out


print("| variant | episodes in both | Success@1m before | after | recovery share before | after |")
print("|---|---:|---:|---:|---:|---:|")
for v in ["eve-xfeat", "ee-xfeat", "eve-xfeat-challenge", "ee-xfeat-challenge"]:
    a = load(BEFORE / v / "episodes.jsonl")
    b = load(HERE / v / "episodes.jsonl")
    both = [k for k in b if k in a]
    n = max(1, len(both))

    def success(d):
        return sum(d[k]["success_1m"] for k in both) / n

    def recover(d):
        steps = sum(d[k]["steps"] for k in both)
        return sum(d[k]["mode_steps"]["recover"] for k in both) / max(1, steps)

    print(
        f"| {v} | {len(both)} | {success(a):.3f} | {success(b):.3f} "
        f"| {recover(a):.3f} | {recover(b):.3f} |"
    )
