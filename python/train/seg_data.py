"""Renders a segmentation dataset: the agent camera's RGB frames with their ground-truth
category and instance images, from ``ieve.IINEnv`` (privileged) walking the episodes of a split.

Each walk starts at an episode's start and mixes the shortest-path follower's action (towards
the goal, so goal-category objects come into view near and far) with random turns and camera
pitches; every ``--every`` steps it keeps the frame. Writes into ``--out``:

- ``frames/NNNNNN.png`` (RGB), ``frames/NNNNNN_sem.png`` (8 bit: 0 none, 1-6 the goal
  categories in ``ieve.env.CATEGORIES`` order), ``frames/NNNNNN_inst.png`` (16 bit instance ids,
  0 none);
- ``goals/NNNNNN.png``: each walked episode's goal image, listed in ``goals.jsonl`` with its
  category (the goal-image classifier's test set);
- ``index.jsonl``: one line per frame (file names, scene, episode, step, the goal category and
  the instances of each category in view with their pixel counts and mean depths, the
  noise model's fit in ``ieve seg evaluate``);
- ``spec.json``: the command's settings.

Usage::

    python python/train/seg_data.py --episodes scenes/train/episodes/train --scenes scenes/train \\
        --episodes-limit 400 --out runs/seg/train
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
from PIL import Image

import ieve
from ieve.env import CATEGORIES

from common import evenly_spread

FORMAT = "ieve-seg-dataset/1"


def walk_action(env, rng, follow: float) -> np.ndarray:
    """The shortest-path follower's action with probability ``follow``, else a random turn and
    pitch (never stop: the walk ends by its own count)."""
    if rng.random() < follow:
        action = env.shortest_path_action().copy()
    else:
        action = np.array(
            [rng.uniform(0.0, 1.0), rng.uniform(-1.0, 1.0), 0.0, -1.0], np.float32
        )
    # A random pitch drift: frames from the floor-level to the horizon.
    action[2] = rng.uniform(-0.15, 0.15)
    action[3] = -1.0
    return action.astype(np.float32)


def instances_in_view(sem: np.ndarray, inst: np.ndarray, depth: np.ndarray) -> list:
    """(instance id, category id, pixels, mean depth in m) of each goal-category instance in
    view."""
    keep = sem > 0
    ids, counts = np.unique(inst[keep], return_counts=True)
    out = []
    for i, n in zip(ids.tolist(), counts.tolist()):
        mine = keep & (inst == i)
        cats = np.unique(sem[mine])
        out.append({"id": int(i), "category": int(cats[0]), "pixels": int(n),
                    "depth_m": round(float(depth[mine].mean()), 3)})
    return out


def save_png(array: np.ndarray, path: Path) -> None:
    tmp = path.with_suffix(".tmp.png")
    Image.fromarray(array).save(tmp)
    os.replace(tmp, path)


def generate(args) -> dict:
    out = Path(args.out)
    frames = out / "frames"
    frames.mkdir(parents=True, exist_ok=True)
    (out / "goals").mkdir(exist_ok=True)
    env = ieve.IINEnv(
        args.episodes,
        args.scenes,
        obs_keys=("rgb", "depth", "semantic", "instance", "instance_imagegoal"),
        privileged=True,
        max_steps=args.steps + 1,
    )
    rng = np.random.default_rng(args.seed)
    chosen = evenly_spread(len(env.episodes), args.episodes_limit)
    lines, goals = [], []
    for index in chosen:
        obs, info = env.reset(options={"episode_index": index})
        scene, episode = env.episodes[index]
        goal_category = info["object_category"]
        goal_name = f"goals/{len(goals):06d}.png"
        save_png(obs["instance_imagegoal"], out / goal_name)
        goals.append(
            {
                "image": goal_name,
                "scene": scene,
                "episode": episode,
                "category": goal_category,
                "hfov_deg": float(info["goal_hfov_deg"]),
            }
        )
        for step in range(args.steps):
            if step % args.every == args.every - 1:
                sem = obs["semantic"][..., 0]
                inst = obs["instance"][..., 0]
                if int(inst.max()) > np.iinfo(np.uint16).max:
                    raise ValueError(f"{scene}: instance id {int(inst.max())} exceeds 16 bits")
                name = f"{len(lines):06d}"
                save_png(obs["rgb"], frames / f"{name}.png")
                save_png(sem.astype(np.uint8), frames / f"{name}_sem.png")
                save_png(inst.astype(np.uint16), frames / f"{name}_inst.png")
                lines.append(
                    {
                        "image": f"frames/{name}.png",
                        "semantic": f"frames/{name}_sem.png",
                        "instance": f"frames/{name}_inst.png",
                        "scene": scene,
                        "episode": episode,
                        "step": step + 1,
                        "goal_category": goal_category,
                        "instances": instances_in_view(sem, inst, obs["depth"][..., 0]),
                    }
                )
            obs, _, terminated, truncated, info = env.step(walk_action(env, rng, args.follow))
            if terminated or truncated:
                break
    env.close()
    for name, rows in (("index.jsonl", lines), ("goals.jsonl", goals)):
        tmp = out / f"{name}.tmp"
        tmp.write_text("".join(json.dumps(row) + "\n" for row in rows))
        os.replace(tmp, out / name)
    spec = {
        "format": FORMAT,
        "command": " ".join(sys.argv),
        "episodes": str(args.episodes),
        "scenes": None if args.scenes is None else str(args.scenes),
        "episodes_used": len(chosen),
        "steps": args.steps,
        "every": args.every,
        "follow": args.follow,
        "seed": args.seed,
        "frames": len(lines),
        "categories": list(CATEGORIES),
    }
    (out / "spec.json").write_text(json.dumps(spec, indent=2) + "\n")
    return spec


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", required=True, help="split folder or file")
    p.add_argument("--scenes", help="folder of the <scene>.glb files")
    p.add_argument("--episodes-limit", type=int, help="episodes walked, evenly spread")
    p.add_argument("--steps", type=int, default=60, help="steps per walk")
    p.add_argument("--every", type=int, default=6, help="keep every N-th frame")
    p.add_argument("--follow", type=float, default=0.7, help="share of shortest-path steps")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    if args.steps < 1 or args.every < 1 or not 0.0 <= args.follow <= 1.0:
        p.error("--steps and --every must be >= 1 and --follow in [0, 1]")
    return args


if __name__ == "__main__":
    spec = generate(parse())
    print(f"{spec['frames']} frames from {spec['episodes_used']} walks")
