"""Decisions per second of the global policy's map-level environment (``ieve.MapExploreEnv``,
``ieve.MapExploreVectorEnv``): random long-term goals (seeded), 1,000-step episodes (100
decisions) of a split, the scene loading and the first reset untimed. Prints a table and
writes it as JSON.

    python python/benchmarks/map_explore.py [--episodes scenes/val/episodes/val] [--decisions 400]
        [--out runs/map-explore.json]
"""

import argparse
import json
import time

import numpy as np

import ieve


def single(episodes: str, decisions: int) -> float:
    env = ieve.MapExploreEnv(episodes)
    rng = np.random.default_rng(0)
    env.reset(options={"episode_index": 0})
    t, n = time.perf_counter(), 0
    while n < decisions:
        _, _, _, truncated, _ = env.step(rng.random(2).astype(np.float32))
        n += 1
        if truncated:
            env.reset()
    return n / (time.perf_counter() - t)


def vector(episodes: str, envs: int, decisions: int) -> float:
    venv = ieve.MapExploreVectorEnv(envs, episodes)
    rng = np.random.default_rng(0)
    venv.reset()
    t, n = time.perf_counter(), 0
    while n < decisions:
        venv.step(rng.random((envs, 2)).astype(np.float32))
        n += envs
    return n / (time.perf_counter() - t)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", default="scenes/smoke/episodes/smoke")
    p.add_argument("--decisions", type=int, default=400)
    p.add_argument("--out")
    a = p.parse_args()
    rows = [("MapExploreEnv", 1, single(a.episodes, a.decisions))]
    for n in (1, 2, 4):
        rows.append(("MapExploreVectorEnv", n, vector(a.episodes, n, a.decisions)))
    print(f"episodes {a.episodes}, {a.decisions} decisions per row (10 steps each)")
    print("| API | envs | decisions/s | steps/s |\n|---|---|---|---|")
    for api, n, rate in rows:
        print(f"| {api} | {n} | {rate:.1f} | {10 * rate:.0f} |")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(
                {"episodes": a.episodes, "decisions": a.decisions,
                 "rows": [{"api": api, "envs": n, "decisions_per_s": r} for api, n, r in rows]},
                f, indent=2,
            )


if __name__ == "__main__":
    main()
