"""Explored area against steps for the learned exploration policy, the frontier explorer and
random long-term goals, in the map-level environment (``ieve.MapExploreEnv``) over an episode
split: the same starts, the same dynamics, only the long-term goals differ.

- ``rl``: the exported ONNX policy (the file the agent's ``--explore rl`` runs), through
  onnxruntime, deterministic (the sigmoid of the mean);
- ``frontier``: ``MapExploreEnv.step_frontier`` (the agent's ``explore: frontier``);
- ``random``: a uniform random point of the local window per decision (seeded).

Writes ``explore.json`` (per explorer: mean explored m² after each decision, and per episode at
the end), ``explore.png`` and ``explore.md`` (m² after 100, 200, 500 and 1,000 steps, with the
standard error over episodes) in ``--out``. Usage::

    python python/train/eval_explore.py --policy assets/policies/explore-rl.onnx \\
        --episodes scenes/val/episodes/val --limit 50 --out runs/explore-eval
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

import ieve
from common import evenly_spread, save_figure

EXPLORERS = ("rl", "frontier", "random")


def run_episode(env, index: int, explorer: str, session, rng) -> list:
    """Explored m² after the reset and after each decision."""
    obs, info = env.reset(options={"episode_index": index})
    explored = [float(info["explored_m2"])]
    done = False
    while not done:
        if explorer == "frontier":
            obs, _, _, done, info = env.step_frontier()
        else:
            if explorer == "rl":
                extras = np.array([[obs["orientation"], obs["goal_category"]]], np.float32)
                (goal,) = session.run(["goal"], {"map": obs["map"][None], "extras": extras})
                action = goal[0].astype(np.float32)
            else:
                action = rng.random(2).astype(np.float32)
            obs, _, _, done, info = env.step(action)
        explored.append(float(info["explored_m2"]))
    return explored


def plot(result: dict, path: Path, local_steps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for name, r in result["explorers"].items():
        y = np.array(r["mean_explored_m2"])
        ax.plot(np.arange(len(y)) * local_steps, y, label=f"{name} ({y[-1]:.1f} m² at the end)")
    ax.set_xlabel("agent steps")
    ax.set_ylabel("explored area, m² (mean over episodes)")
    ax.set_title(f"Exploration on {result['episodes']} ({result['count']} episodes)")
    save_figure(fig, ax, path)


def table(result: dict) -> str:
    local = result["local_steps"]
    marks = [m for m in (100, 200, 500, 1000) if m <= result["max_steps"]]
    head = "| explorer | " + " | ".join(f"m² at {m} steps" for m in marks) + " |"
    rows = [head, "|---|" + "---:|" * len(marks)]
    for name, r in result["explorers"].items():
        per = np.array(r["per_episode_m2"])
        cells = []
        for m in marks:
            col = per[:, min(m // local, per.shape[1] - 1)]
            cells.append(f"{col.mean():.1f} ± {col.std(ddof=1) / np.sqrt(len(col)):.1f}"
                         if len(col) > 1 else f"{col.mean():.1f}")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return (f"Explored area on {result['episodes']} ({result['count']} episodes, mean ± "
            f"standard error; policy {result['policy']}):\n\n" + "\n".join(rows) + "\n")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, type=Path, help="the exported ONNX policy")
    p.add_argument("--episodes", default=None, help="episode split (default: smoke)")
    p.add_argument("--scenes", default=None)
    p.add_argument("--limit", type=int, default=None, help="evenly spread episodes")
    p.add_argument("--max-steps", type=int, default=1000)
    p.add_argument("--explorers", default=",".join(EXPLORERS))
    p.add_argument("--seed", type=int, default=0, help="of the random explorer")
    p.add_argument("--out", required=True, type=Path)
    args = p.parse_args(argv)
    explorers = args.explorers.split(",")
    for e in explorers:
        if e not in EXPLORERS:
            p.error(f"--explorers: {e!r} is not one of {', '.join(EXPLORERS)}")
    if not args.policy.is_file():
        p.error(f"--policy {args.policy}: no such file")
    import onnxruntime

    opts = onnxruntime.SessionOptions()
    opts.intra_op_num_threads = 1
    session = onnxruntime.InferenceSession(str(args.policy), opts)
    env = ieve.MapExploreEnv(args.episodes, args.scenes, max_steps=args.max_steps)
    indices = evenly_spread(len(env._order), args.limit)
    result = {
        "format": "ieve-explore-eval/1",
        "policy": str(args.policy),
        "episodes": str(args.episodes or "smoke"),
        "count": len(indices),
        "max_steps": args.max_steps,
        "local_steps": env.map_spec["local_steps"],
        "explorers": {},
    }
    for name in explorers:
        rng = np.random.default_rng(args.seed)
        started = time.time()
        curves = [run_episode(env, i, name, session, rng) for i in indices]
        length = max(len(c) for c in curves)
        padded = np.array([c + [c[-1]] * (length - len(c)) for c in curves])
        final = padded[:, -1]
        result["explorers"][name] = {
            "mean_explored_m2": [round(float(v), 3) for v in padded.mean(0)],
            "per_episode_m2": [[round(float(v), 2) for v in row] for row in padded],
            "final_explored_m2": [round(float(v), 3) for v in final],
            "final_mean_m2": round(float(final.mean()), 3),
            "final_sem_m2": round(float(final.std(ddof=1) / np.sqrt(len(final))), 3)
            if len(final) > 1 else None,
            "wall_s": round(time.time() - started, 1),
        }
        print(f"{name}: {final.mean():.1f} m² explored at the end (mean of {len(final)})",
              flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    part = args.out / "explore.json.part"
    part.write_text(json.dumps(result) + "\n")  # (explore.md is the readable form)
    os.replace(part, args.out / "explore.json")
    plot(result, args.out / "explore.png", result["local_steps"])
    text = table(result)
    (args.out / "explore.md.part").write_text(text)
    os.replace(args.out / "explore.md.part", args.out / "explore.md")
    print(text, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
