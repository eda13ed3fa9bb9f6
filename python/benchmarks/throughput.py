"""Python overhead: environment steps/s from Python (ieve.IINEnv at N = 1, ieve.VectorIINEnv at
N = 1, 2) against the Rust `ieve perf sim` figures of the same machine, in one run.

Both step the same random velocities (environment t draws from SplitMix64 seeded t + 1, as
`ieve perf sim` does, so both render the same views: a frame's cost depends on what it sees),
with RGB + depth + instance ids rendered, on the first episode of the smoke split
(scenes/smoke/smoke-000.glb); each timing includes one reset. Writes
runs/bench/python-throughput.{json,md}.

    python python/benchmarks/throughput.py [--steps 300] [--bin target/release/ieve]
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
    t = time.perf_counter()
    env.reset(options={"episode_index": index})
    for a in actions:
        env.step(a)
    return steps / (time.perf_counter() - t)


def python_vector(n: int, steps: int, index: int) -> float:
    venv = ieve.VectorIINEnv(n, SMOKE, obs_keys=KEYS)
    actions = np.stack([splitmix_actions(t + 1, steps) for t in range(n)], axis=1)
    t = time.perf_counter()
    venv.reset(options={"episode_indices": [index] * n})
    for a in actions:
        venv.step(a)
    return n * steps / (time.perf_counter() - t)


def rust(bin_path: str, steps: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "sim.json")
        subprocess.run([bin_path, "perf", "sim", "--steps", str(steps), "--out", out],
                       check=True, capture_output=True)
        return {(b["threads"], b["lockstep"]): b["steps_per_s"] for b in json.load(open(out))}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=5,
                   help="interleaved repetitions; the table shows medians (this machine's "
                        "steps/s vary by 20%% from run to run)")
    p.add_argument("--bin", default="target/release/ieve")
    p.add_argument("--out", default="runs/bench/python-throughput")
    args = p.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    index = first_episode_index(ieve.IINEnv(SMOKE, obs_keys=("gps",)))
    cores = os.cpu_count() or 1
    samples = {k: [] for k in ("rust", "single", "vector1", "vector")}
    for _ in range(args.repeats):
        samples["rust"].append(rust(args.bin, args.steps))
        samples["single"].append(python_single(args.steps, index))
        samples["vector1"].append(python_vector(1, args.steps, index))
        if cores > 1:
            samples["vector"].append(python_vector(cores, args.steps, index))
    med = lambda xs: float(np.median(xs))  # noqa: E731
    r = {k: med([s[k] for s in samples["rust"]]) for k in samples["rust"][0]}
    # A vector env steps its environments in lockstep: its Rust baseline does too.
    rows = [
        ("IINEnv", 1, med(samples["single"]), r[(1, False)]),
        ("VectorIINEnv", 1, med(samples["vector1"]), r[(1, False)]),
    ]
    if cores > 1:
        rows.append(("VectorIINEnv", cores, med(samples["vector"]), r[(cores, True)]))
    result = {
        "steps_per_env": args.steps,
        "repeats": args.repeats,
        "samples": {
            "rust": [{f"{t}{' lockstep' if l else ''}": v for (t, l), v in x.items()}
                     for x in samples["rust"]],
            **{k: v for k, v in samples.items() if k != "rust"},
        },
        "cores": cores,
        "python": sys.version.split()[0],
        "rust_free_running_steps_per_s": r.get((cores, False)),
        "rows": [
            {"api": api, "envs": n, "python_steps_per_s": py, "rust_steps_per_s": rs,
             "overhead": 1 - py / rs}
            for api, n, py, rs in rows
        ],
    }
    lines = [
        "# Python vs Rust environment throughput",
        "",
        f"`python python/benchmarks/throughput.py --steps {args.steps} --repeats "
        f"{args.repeats}` on this machine ({cores} cores; Python {result['python']}); Rust = "
        "`ieve perf sim` in the same run, interleaved; medians of the repeats.",
        "The same random velocities in both, RGB + depth + instance ids rendered every step,",
        "first smoke episode (smoke-000); each figure includes one reset.",
        "",
        "Rust baseline: one env, or the same number of envs in lockstep (each step waits for",
        "all: what a vector env's `step` is); Rust's free-running threads are listed below.",
        "",
        "| API | envs | Python steps/s | Rust steps/s | Python overhead |",
        "|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        lines.append(
            f"| {row['api']} | {row['envs']} | {row['python_steps_per_s']:.1f} | "
            f"{row['rust_steps_per_s']:.1f} | {100 * row['overhead']:+.1f}% |"
        )
    if cores > 1:
        lines += ["", f"Rust, {cores} free-running envs (`ieve perf sim`): "
                  f"{r[(cores, False)]:.1f} steps/s."]
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    for ext, text in (("json", json.dumps(result, indent=2)), ("md", "\n".join(lines) + "\n")):
        tmp = f"{args.out}.{ext}.tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, f"{args.out}.{ext}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
