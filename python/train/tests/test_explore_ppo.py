"""The exploration policy's trainer and evaluation, on the smoke episodes: a short training
writes a policy whose ONNX file computes what the network does, the same seed trains the same
weights, and the evaluation's curves are well formed."""

import json

import numpy as np
import onnxruntime
import pytest
import torch

import eval_explore
import explore_ppo

# Two updates of 2 environments x 10 decisions; episodes of 100 steps (10 decisions) end at
# each rollout's end, so 4 episodes finish.
SHORT = ["--updates", "2", "--num-envs", "2", "--rollout", "10", "--max-steps", "100",
         "--threads", "1", "--save-every", "1"]


def train(out, *extra):
    assert explore_ppo.main([*SHORT, "--out", str(out), *extra]) == 0
    return out


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    import os
    from pathlib import Path

    os.chdir(Path(__file__).resolve().parents[3])
    return train(tmp_path_factory.mktemp("rl") / "out")


def test_training_writes_the_policy_its_curve_and_its_record(trained):
    for name in ("policy.pt", "explore-rl.onnx", "curve.json", "curve.png", "train.json"):
        assert (trained / name).stat().st_size > 0, name
    record = json.loads((trained / "train.json").read_text())
    assert record["updates_done"] == 2 and record["decisions"] == 40
    assert record["settings"]["lr"] == 2.5e-5 and record["settings"]["mini_batches"] == 1
    curve = json.loads((trained / "curve.json").read_text())
    assert len(curve["episodes"]) == 4
    assert all(e["explored_m2"] > 1.0 for e in curve["episodes"])
    assert [u["update"] for u in curve["updates"]] == [0, 1]


def test_the_onnx_file_computes_the_networks_goal(trained):
    policy = explore_ppo.Policy(240)
    policy.load_state_dict(torch.load(trained / "policy.pt"))
    # The file stores float16 weights: compare with the network at those weights.
    with torch.no_grad():
        for p in policy.parameters():
            if p.numel() >= 64:
                p.copy_(p.half().float())
    rng = np.random.default_rng(0)
    maps = (rng.random((3, 14, 240, 240)) < 0.2).astype(np.float32)
    extras = np.array([[0, 0], [35, 3], [71, 5]], np.float32)
    session = onnxruntime.InferenceSession(str(trained / "explore-rl.onnx"))
    (got,) = session.run(["goal"], {"map": maps, "extras": extras})
    with torch.no_grad():
        want = explore_ppo.Exported(policy.eval())(torch.from_numpy(maps), torch.from_numpy(extras))
    assert got.shape == (3, 2)
    assert ((got >= 0) & (got <= 1)).all()
    np.testing.assert_allclose(got, want.numpy(), atol=1e-4)
    size = (trained / "explore-rl.onnx").stat().st_size
    assert 3.5e6 < size < 5e6, f"{size} bytes: the float16 weights are ~4.2 MB"


def test_the_release_gaussian_head_trains_and_exports(tmp_path):
    out = train(tmp_path / "gaussian", "--head", "gaussian")
    policy = explore_ppo.Policy(240, head="gaussian")
    policy.load_state_dict(torch.load(out / "policy.pt"))
    with torch.no_grad():
        for p in policy.parameters():
            if p.numel() >= 64:
                p.copy_(p.half().float())
    maps = (np.random.default_rng(1).random((2, 14, 240, 240)) < 0.2).astype(np.float32)
    extras = np.array([[3, 1], [60, 4]], np.float32)
    session = onnxruntime.InferenceSession(str(out / "explore-rl.onnx"))
    (got,) = session.run(["goal"], {"map": maps, "extras": extras})
    with torch.no_grad():
        _, mean = policy.eval()(torch.from_numpy(maps), torch.from_numpy(extras).long())
    np.testing.assert_allclose(got, torch.sigmoid(mean).numpy(), atol=1e-4)


def test_a_cell_goal_is_its_cells_centre():
    policy = explore_ppo.Policy(240)
    goals = torch.tensor([[0.0, 0.0], [0.999, 0.5], [0.41, 0.07]])
    cells = policy.cell_of(goals)
    assert cells.tolist() == [0, 14 * 15 + 7, 6 * 15 + 1]
    centres = policy.goal(cells)
    np.testing.assert_allclose(centres.numpy(), [[0.5 / 15, 0.5 / 15], [14.5 / 15, 7.5 / 15],
                                                 [6.5 / 15, 1.5 / 15]], atol=1e-6)


def test_the_same_seed_trains_the_same_weights(tmp_path, trained):
    again = train(tmp_path / "again")
    a = torch.load(trained / "policy.pt")
    b = torch.load(again / "policy.pt")
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_imitation_warm_start_runs_before_ppo(tmp_path):
    out = train(tmp_path / "imitate", "--imitate", "1")
    record = json.loads((out / "train.json").read_text())
    assert record["updates_done"] == 3 and record["settings"]["imitate"] == 1
    curve = json.loads((out / "curve.json").read_text())
    assert [u["phase"] for u in curve["updates"]] == ["imitate", "ppo", "ppo"]
    # The teacher's episodes are recorded as such.
    assert [e["phase"] for e in curve["episodes"]] == ["imitate"] * 2 + ["ppo"] * 4
    assert all(u["action_loss"] >= 0 for u in curve["updates"][:1])


def test_bad_settings_are_refused_by_name(tmp_path, capsys):
    with pytest.raises(SystemExit):
        explore_ppo.main(["--out", str(tmp_path), "--mini-batches", "0"])
    assert "--mini-batches = 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        explore_ppo.main(["--out", str(tmp_path), "--num-envs", "0"])
    assert "--num-envs = 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        explore_ppo.main(["--out", str(tmp_path), "--imitate", "-1"])
    assert "--imitate = -1" in capsys.readouterr().err


def test_the_evaluation_compares_the_explorers_on_the_same_episodes(tmp_path, trained):
    out = tmp_path / "eval"
    assert eval_explore.main([
        "--policy", str(trained / "explore-rl.onnx"), "--limit", "2", "--max-steps", "100",
        "--out", str(out),
    ]) == 0
    r = json.loads((out / "explore.json").read_text())
    assert r["count"] == 2 and set(r["explorers"]) == {"rl", "frontier", "random"}
    for name, e in r["explorers"].items():
        curve = e["mean_explored_m2"]
        assert len(curve) == 11, name  # the reset and 10 decisions
        assert all(b >= a for a, b in zip(curve, curve[1:])), name
        assert curve[-1] == pytest.approx(np.mean(e["final_explored_m2"]), abs=1e-2)
    # The same first view for every explorer (the same starts).
    assert len({e["mean_explored_m2"][0] for e in r["explorers"].values()}) == 1
    assert r["explorers"]["frontier"]["final_mean_m2"] > r["explorers"]["frontier"]["mean_explored_m2"][0]
    assert (out / "explore.png").stat().st_size > 0
    table = (out / "explore.md").read_text()
    assert "| frontier |" in table and "m² at 100 steps" in table
