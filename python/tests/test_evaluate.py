"""``ieve.evaluate``: a Python policy in the harness, against ``ieve run``."""

import json
import subprocess

import numpy as np

import ieve
from conftest import SMOKE


def records(path):
    """episodes.jsonl by (scene_id, episode_id), without what differs between runs."""
    out = {}
    for line in open(path):
        r = json.loads(line)
        for k in ("wall_secs", "cost", "variant"):
            r.pop(k)
        # The fingerprint names the variant's agent, which differs between the rows compared.
        r.pop("fingerprint", None)
        rec = {k: r.pop(k, None) for k in ("trajectory_xz_m", "trace", "outcome", "mode_steps")}
        rec["result"] = r
        out[(r["scene_id"], r["episode_id"])] = rec
    return out


def follow(obs):
    return obs["shortest_path_action"]


def test_a_python_shortest_path_policy_succeeds_on_every_smoke_episode(tmp_path):
    summary = ieve.evaluate(
        follow, tmp_path / "sp", SMOKE, privileged=True, obs_keys=("shortest_path_action",),
        threads=2, max_steps=500,
    )
    assert summary["episodes"] == 12
    assert summary["success"] >= 0.99, summary
    for f in ("plan.json", "episodes.jsonl", "summary.json", "report.md"):
        assert (tmp_path / "sp" / f).is_file(), f
    assert "follow" in (tmp_path / "sp" / "report.md").read_text()


def test_trajectories_are_those_of_ieve_run_for_the_same_episodes(tmp_path, ieve_bin):
    r = subprocess.run(
        [ieve_bin, "run", "--agent", "shortest-path", "--episodes", SMOKE, "--limit", "3",
         "--out", tmp_path / "rust"],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    ieve.evaluate(follow, tmp_path / "py", SMOKE, privileged=True, limit=3,
                  obs_keys=("shortest_path_action",))
    rust, py = records(tmp_path / "rust/episodes.jsonl"), records(tmp_path / "py/episodes.jsonl")
    assert len(rust) == 3 and rust.keys() == py.keys()
    for k in rust:
        assert rust[k]["result"] == py[k]["result"], k
        assert rust[k]["trajectory_xz_m"] == py[k]["trajectory_xz_m"], k
    # Stepping IINEnv by hand gives the same episode too.
    env = ieve.IINEnv(SMOKE, privileged=True, obs_keys=("shortest_path_action",))
    for (scene, episode), r in rust.items():
        obs, _ = env.reset(options={"episode_id": episode, "scene_id": scene})
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(obs["shortest_path_action"])
            done = terminated or truncated
        assert info["steps"] == r["result"]["steps"]
        # (The records hold f32 values; info holds them widened to Python floats.)
        assert np.float32(info["spl"]) == np.float32(r["result"]["spl"])
        assert np.float32(info["path_length"]) == np.float32(r["result"]["path_length_m"])


class SeededRandom:
    """A random policy seeded per episode, calling stop after 20 steps."""

    def reset(self, info):
        self.rng = np.random.default_rng(info["seed"])
        self.t = 0

    def act(self, obs):
        self.t += 1
        a = self.rng.uniform(-1, 1, 4).astype(np.float32)
        a[3] = 1.0 if self.t >= 20 else -1.0
        return a


def test_a_random_policy_gives_the_same_records_for_any_thread_count_and_resumes(tmp_path):
    one = ieve.evaluate(SeededRandom(), tmp_path / "one", SMOKE, limit=4, threads=1,
                        obs_keys=("depth",))
    two = ieve.evaluate(SeededRandom(), tmp_path / "two", SMOKE, limit=4, threads=2,
                        obs_keys=("depth",))
    one.pop("mean_wall_secs"), two.pop("mean_wall_secs")
    assert one == two and one["episodes"] == 4
    a, b = records(tmp_path / "one/episodes.jsonl"), records(tmp_path / "two/episodes.jsonl")
    assert a == b
    assert all(r["result"]["steps"] == 20 and r["result"]["stopped"] for r in a.values())
    # The same folder with more episodes runs only the new ones.
    more = ieve.evaluate(SeededRandom(), tmp_path / "one", SMOKE, limit=8, threads=2,
                         obs_keys=("depth",))
    assert more["episodes"] == 8
    sessions = (tmp_path / "one/sessions.jsonl").read_text().splitlines()
    assert [json.loads(s)["episodes_run"] for s in sessions] == [4, 4]


def test_a_failing_policy_fails_its_episodes_and_the_batch_goes_on(tmp_path):
    calls = {"n": 0}

    def flaky(obs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("boom at call 3")
        if calls["n"] == 5:
            return np.array([0, np.nan, 0, -1], np.float32)
        return np.array([0, 0, 0, 1], np.float32)

    ieve.evaluate(flaky, tmp_path / "f", SMOKE, limit=6, obs_keys=("gps",))
    recs = records(tmp_path / "f/episodes.jsonl")
    errors = sorted(r["result"].get("error", "") for r in recs.values() if r["result"].get("error"))
    assert len(recs) == 6 and len(errors) == 2, errors
    assert "RuntimeError: boom at call 3" in errors[1] or "RuntimeError: boom at call 3" in errors[0]
    assert any("angular" in e and "not finite" in e for e in errors), errors


def test_a_suite_row_shows_the_records_of_an_evaluated_policy(tmp_path, ieve_bin):
    ieve.evaluate(follow, tmp_path / "mine", SMOKE, privileged=True, limit=2,
                  obs_keys=("shortest_path_action",), name="My follower")
    suite = {
        "format": "ieve-bench-suite/1",
        "name": "mine",
        "description": "A Python policy beside the shortest-path reference.",
        "default_episodes": SMOKE,
        "variants": [
            {"name": "shortest-path", "label": "Shortest path", "agent": {"kind": "shortest-path"}},
            {"name": "mine", "label": "My follower", "agent": {
                "kind": "external", "name": "My follower",
                "privileges": {"ground_truth_instances": True, "category_table": True,
                               "goal_object_id": False, "geodesic_oracle": True},
                "records": str(tmp_path / "mine")}},
        ],
    }
    (tmp_path / "suite.json").write_text(json.dumps(suite))
    r = subprocess.run(
        [ieve_bin, "bench", "run", "--suite", tmp_path / "suite.json", "--limit", "2",
         "--out", tmp_path / "table"],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    report = (tmp_path / "table/report.md").read_text()
    assert "My follower" in report
    mine = records(tmp_path / "table/mine/episodes.jsonl")
    sp = records(tmp_path / "table/shortest-path/episodes.jsonl")
    assert mine.keys() == sp.keys() and len(mine) == 2
    for k in mine:
        assert mine[k]["result"] == sp[k]["result"]
