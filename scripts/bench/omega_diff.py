#!/usr/bin/env python3
"""ω of one re-ID evaluation against a reference evaluation, pair by pair.

    scripts/bench/omega_diff.py REFERENCE_EVAL OTHER_EVAL [--omega omega_whole]

Each argument is an `ieve reid evaluate --out` folder (its pairs.jsonl). Over the pairs both
hold: the share with the very same ω, the largest |Δω| (and the pair), the mean |Δω|, and the
largest relative difference |Δω| / max(ω_ref, 1). Standard library only.
"""
import json
import sys
from pathlib import Path


def read(folder, field):
    out = {}
    for line in (Path(folder) / "pairs.jsonl").read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            out[r["image"]] = r.get(field)
    return out


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    field = "omega_whole"
    if "--omega" in sys.argv:
        field = sys.argv[sys.argv.index("--omega") + 1]
        args = [a for a in args if a != field]
    if len(args) != 2:
        sys.exit(__doc__)
    ref, other = read(args[0], field), read(args[1], field)
    keys = sorted(k for k in ref if k in other and ref[k] is not None and other[k] is not None)
    if not keys:
        sys.exit("no pairs in common")
    diffs = [(abs(other[k] - ref[k]), k) for k in keys]
    same = sum(1 for d, _ in diffs if d == 0)
    worst, worst_key = max(diffs)
    rel = max(d / max(ref[k], 1) for d, k in diffs)
    print(json.dumps({
        "omega": field,
        "pairs": len(keys),
        "identical_share": round(same / len(keys), 4),
        "largest_abs_diff": worst,
        "largest_abs_diff_pair": worst_key,
        "largest_abs_diff_values": [ref[worst_key], other[worst_key]],
        "mean_abs_diff": round(sum(d for d, _ in diffs) / len(keys), 3),
        "largest_rel_diff": round(rel, 4),
        "mean_omega_reference": round(sum(ref[k] for k in keys) / len(keys), 2),
    }, indent=1))


if __name__ == "__main__":
    main()
