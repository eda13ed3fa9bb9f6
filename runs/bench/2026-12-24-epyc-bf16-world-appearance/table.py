#!/usr/bin/env python3
"""The world-appearance table of issue 15 from re-ID evaluation folders (standard library only).

    python3 table.py LABEL=DATA/eval-MATCHER@SCENES [LABEL=...] [--anchors N] [--json OUT.json]

DATA is an `ieve reid generate` folder (index.jsonl), DATA/eval-MATCHER an `ieve reid evaluate
--mask` folder of it and SCENES the folder of its houses (their annotations name identical
copies). `--anchors N` keeps the pairs of the first N anchors of DATA/anchors.jsonl (what
`ieve reid evaluate --limit-anchors N` matches).
Per evaluation and level it prints:
  - the AUC of omega (whole image, in the candidate's box, on the candidate's mask) of the
    level's positives against its negatives that face a same-category look-alike, and against
    those look-alikes that are not identical copies of the target;
  - the median whole-image omega of the positives;
  - the share of a positive's matches that fall on the goal object (median over positives, and
    matches on the object / all matches pooled).
"""

import json
import statistics
import sys
from pathlib import Path


def auc(pos, neg):
    if not pos or not neg:
        return float("nan")
    neg = sorted(neg)
    import bisect

    wins = 0.0
    for p in pos:
        lo = bisect.bisect_left(neg, p)
        hi = bisect.bisect_right(neg, p)
        wins += lo + 0.5 * (hi - lo)
    return wins / (len(pos) * len(neg))


def load(eval_dir, scenes_dir, anchors):
    eval_dir, scenes_dir = Path(eval_dir), Path(scenes_dir)
    info = json.loads((eval_dir / "eval.json").read_text())
    data = eval_dir.parent
    order = [json.loads(l)["anchor"] for l in (data / "anchors.jsonl").read_text().splitlines() if l.strip()]
    keep = set(order[:anchors] if anchors else order)
    index = {}
    for line in (data / "index.jsonl").read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            index[(r["anchor"], r["image"])] = r
    identical = {}
    for scene in {r["scene"] for r in index.values()}:
        ann_path = scenes_dir / f"{scene}.annotation.json"
        if not ann_path.exists():
            continue
        ann = json.loads(ann_path.read_text())
        first = {i["id"]: i.get("identical_to") or i["id"] for i in ann["instances"]}
        identical[scene] = first
    pairs = [json.loads(l) for l in (eval_dir / "pairs.jsonl").read_text().splitlines() if l.strip()]
    pairs = [p for p in pairs if p["anchor"] in keep]
    return info, index, identical, pairs


def table(eval_dir, scenes_dir, anchors=None):
    info, index, identical, pairs = load(eval_dir, scenes_dir, anchors)
    rows = []
    for level in ["easy", "medium", "hard"]:
        at = [p for p in pairs if p["level"] == level]
        pos = [p for p in at if p["label"] == "positive"]
        neg = [p for p in at if p["label"] == "negative" and p["negative_kind"] == "lookalike"]

        def copy(p):
            r = index.get((p["anchor"], p["image"]))
            first = identical.get(p["scene"], {})
            if r is None or p["candidate_id"] is None:
                return False
            return first.get(r["target_id"], -1) == first.get(p["candidate_id"], -2)

        distinct = [p for p in neg if not copy(p)]
        row = {"matcher": info["matcher"], "level": level, "anchors": len({p["anchor"] for p in at}),
               "positives": len(pos),
               "lookalike_negatives": len(neg), "identical_copy_negatives": len(neg) - len(distinct)}
        for key in ["omega_whole", "omega_box", "omega_in_mask"]:
            val = lambda p: p[key] if p[key] is not None else 0
            row[f"auc_{key}"] = auc([val(p) for p in pos], [val(p) for p in neg])
            row[f"auc_{key}_distinct"] = auc([val(p) for p in pos], [val(p) for p in distinct])
        row["median_omega_positive"] = statistics.median([p["omega_whole"] for p in pos]) if pos else None
        shares = [p["omega_in_mask"] / p["omega_whole"] for p in pos if p["omega_whole"] > 0]
        row["median_share_on_object"] = statistics.median(shares) if shares else None
        total = sum(p["omega_whole"] for p in pos)
        row["pooled_share_on_object"] = sum(p["omega_in_mask"] for p in pos) / total if total else None
        rows.append(row)
    return rows


def main():
    args = sys.argv[1:]
    out = None
    anchors = None
    if "--anchors" in args:
        k = args.index("--anchors")
        anchors = int(args[k + 1])
        del args[k : k + 2]
    if "--json" in args:
        k = args.index("--json")
        out = args[k + 1]
        del args[k : k + 2]
    if not args:
        sys.exit(__doc__)
    result = {}
    print("| world | matcher | level | pos / look-alike neg (copies) | AUC whole | AUC box | AUC in-mask "
          "| AUC whole, copies left out | median ω pos | share on object (median / pooled) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for arg in args:
        label, path = arg.split("=", 1)
        rows = table(*path.split("@", 1), anchors)
        result[label] = rows
        for r in rows:
            f = lambda x: "-" if x is None or x != x else f"{x:.3f}"
            print(f"| {label} | {r['matcher']} | {r['level']} | {r['positives']} / "
                  f"{r['lookalike_negatives']} ({r['identical_copy_negatives']}) | "
                  f"{f(r['auc_omega_whole'])} | {f(r['auc_omega_box'])} | {f(r['auc_omega_in_mask'])} | "
                  f"{f(r['auc_omega_whole_distinct'])} | {r['median_omega_positive']} | "
                  f"{f(r['median_share_on_object'])} / {f(r['pooled_share_on_object'])} |")
    if out:
        Path(out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
