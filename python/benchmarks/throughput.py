"""Python overhead: environment steps/s from Python (ieve.IINEnv at N = 1, ieve.VectorIINEnv at
N = 1, 2) against Rust's `ieve perf sim` measurement (`ieve_sim::env::bench_steps`) run in the
same process, paired round by round (this machine's speed drifts by 20-40% over minutes, so
separate runs cannot be compared): each round runs every series once in a shuffled order, and
the overhead is 1 − the median over rounds of Python / Rust within a round.

Both step the same random velocities (environment t draws from SplitMix64 seeded t + 1, as
`ieve perf sim` does, so both render the same views: a frame's cost depends on what it sees),
with RGB + depth + instance ids rendered, on the first episode of the smoke split
(scenes/smoke/smoke-000.glb); each timing includes one reset and excludes making the renderer and loading the scene.
A vector env steps in lockstep (each step waits for all), so its Rust baseline does too. Writes OUT.json and OUT.md (--out, default runs/python-throughput); a recorded run goes in a folder of runs/bench/ (see its README.md).

    python python/benchmarks/throughput.py [--steps 100] [--rounds 20] [--bin target/release/ieve]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import ieve
from ieve import _ieve

SMOKE = "scenes/smoke/episodes/smoke"


def first_episode_index(env) -> int:
    """The episode `ieve perf sim` steps: the split file's first (not the run order's)."""
    import gzip

    with gzip.open(os.path.join(SMOKE, "content", "smoke-000.json.gz")) as f:
        e = json.load(f)["episodes"][0]
    return env.episodes.index((e["scene_id"], e["episode_id"]))


M64 = (1 << 64) - 1


def splitmix_actions(seed: int, steps: int) -> np.ndarray:
    """`ieve perf sim`'s actions for the thread seeded `seed`: (linear, angular) uniform in
    [-1, 1) from `SplitMix64::next_f32`, no pitch, no stop."""
    state = seed
    out = np.empty((steps, 4), np.float32)
    for i in range(steps):
        row = []
        for _ in range(2):
            state = (state + 0x9E3779B97F4A7C15) & M64
            z = state
            z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
            z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
            z ^= z >> 31
            u = np.float32(z >> 40) * np.float32(1.0 / (1 << 24))
            row.append(u * np.float32(2.0) - np.float32(1.0))
        out[i] = (row[0], row[1], 0.0, -1.0)
    return out


KEYS = ("rgb", "depth", "gps", "compass")


def python_single(steps: int, index: int) -> float:
    env = ieve.IINEnv(SMOKE, obs_keys=KEYS)
    actions = splitmix_actions(1, steps)
    env.reset(options={"episode_index": index})  # loads the scene: not timed (nor in Rust)
    t = time.perf_counter()
    env.reset(options={"episode_index": index})
    for a in actions:
        env.step(a)
    return steps / (time.perf_counter() - t)


def python_vector(n: int, steps: int, index: int) -> float:
    venv = ieve.VectorIINEnv(n, SMOKE, obs_keys=KEYS)
    actions = np.stack([splitmix_actions(t + 1, steps) for t in range(n)], axis=1)
    venv.reset(options={"episode_indices": [index] * n})  # loads the scene: not timed
    t = time.perf_counter()
    venv.reset(options={"episode_indices": [index] * n})
    for a in actions:
        venv.step(a)
    return n * steps / (time.perf_counter() - t)


def rust(steps: int, threads: int, lockstep: bool) -> float:
    """Rust's steps/s (`ieve perf sim`'s function, in this process)."""
    return _ieve.bench_steps(SMOKE, threads, steps, lockstep)


def cli(bin_path: str, steps: int) -> list:
    """`ieve perf sim`'s own figures (a separate process; for reference)."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "sim.json")
        subprocess.run([bin_path, "perf", "sim", "--steps", str(steps), "--out", out],
                       check=True, capture_output=True)
        return json.load(open(out))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=100, help="steps per env per round")
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--bin", default="target/release/ieve")
    p.add_argument("--out", default="runs/python-throughput")
    args = p.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    index = first_episode_index(ieve.IINEnv(SMOKE, obs_keys=("gps",)))
    cores = os.cpu_count() or 1
    n = min(cores, 2)
    # Each round runs every series once, in a shuffled order (no series always runs first);
    # a Python figure is compared with the Rust one of its own round.
    keys = ["rust1", "single", "vector1"] + (["rustN", "vectorN"] if n > 1 else [])
    runs = {
        "rust1": lambda: rust(args.steps, 1, False),
        "single": lambda: python_single(args.steps, index),
        "vector1": lambda: python_vector(1, args.steps, index),
        "rustN": lambda: rust(args.steps, n, True),
        "vectorN": lambda: python_vector(n, args.steps, index),
    }
    rounds = []
    order = np.random.default_rng(0)
    for _ in range(args.rounds):
        r = {}
        for k in order.permutation(keys):
            r[str(k)] = runs[str(k)]()
        rounds.append(r)

    def series(py_key, rust_key, envs):
        py = [r[py_key] for r in rounds]
        rs = [r[rust_key] for r in rounds]
        ratio = np.array(py) / np.array(rs)
        q1, q3 = np.percentile(ratio, [25, 75])
        # Pooled rates: all steps over all time of the series.
        pooled = lambda xs: len(xs) / sum(1 / x for x in xs)  # noqa: E731
        return {"envs": envs, "python_steps_per_s": pooled(py), "rust_steps_per_s": pooled(rs),
                "overhead": 1 - float(np.median(ratio)),
                "overhead_iqr": [1 - float(q3), 1 - float(q1)]}

    rows = [("IINEnv", series("single", "rust1", 1)), ("VectorIINEnv", series("vector1", "rust1", 1))]
    if n > 1:
        rows.append(("VectorIINEnv", series("vectorN", "rustN", n)))
    reference = cli(args.bin, 300) if os.path.exists(args.bin) else []
    result = {
        "steps_per_env_per_round": args.steps,
        "rounds": args.rounds,
        "cores": cores,
        "python": sys.version.split()[0],
        "rows": [{"api": api, **row} for api, row in rows],
        "per_round": rounds,
        "ieve_perf_sim": reference,
    }
    lines = [
        "# Python vs Rust environment throughput",
        "",
        f"`python python/benchmarks/throughput.py --steps {args.steps} --rounds {args.rounds}` "
        f"on this machine ({cores} cores; Python {result['python']}).",
        "Rust = `ieve perf sim`'s measurement (`ieve_sim::env::bench_steps`) in the same process;",
        "every round runs each series once in a shuffled order; the same random velocities in",
        "both, RGB + depth + instance ids rendered every step, first smoke episode (smoke-000).",
        "A vector env steps in lockstep, so its Rust baseline does too. Steps/s: all steps over",
        "all time of a series. Overhead: 1 − the median over rounds of Python / Rust in the same",
        "round (interquartile range in brackets).",
        "",
        "| API | envs | Python steps/s | Rust steps/s | Python overhead |",
        "|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        lo, hi = row["overhead_iqr"]
        lines.append(
            f"| {row['api']} | {row['envs']} | {row['python_steps_per_s']:.1f} | "
            f"{row['rust_steps_per_s']:.1f} | {100 * row['overhead']:+.1f}% "
            f"[{100 * lo:+.1f}%, {100 * hi:+.1f}%] |"
        )
    if reference:
        lines += ["", "`ieve perf sim --steps 300` in its own process, after the rounds: " + ", ".join(
            f"{b['threads']} env{'s' if b['threads'] > 1 else ''}"
            f"{' in lockstep' if b.get('lockstep') else ''} {b['steps_per_s']:.1f} steps/s"
            for b in reference) + "."]
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    for ext, text in (("json", json.dumps(result, indent=2)), ("md", "\n".join(lines) + "\n")):
        tmp = f"{args.out}.{ext}.tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, f"{args.out}.{ext}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
