"""``ieve.VectorIINEnv``: parallel stepping gives each environment's own episode, as one
``IINEnv`` would; autoreset; batched spaces; bad actions."""

import numpy as np
import pytest

import ieve
from conftest import SMOKE

KEYS = ("depth", "gps", "shortest_path_action", "instance_imagegoal")


def test_each_environment_runs_its_episode_as_a_single_env_would():
    venv = ieve.VectorIINEnv(2, SMOKE, privileged=True, obs_keys=KEYS, max_steps=300)
    obs, infos = venv.reset()
    assert venv.observation_space.contains(obs)
    assert obs["depth"].shape == (2, 640, 480, 1)
    assert list(infos["episode_index"]) == [0, 1]
    final = [None, None]
    ended = np.zeros(2, bool)
    started = []
    for _ in range(400):
        obs, reward, terminated, truncated, infos = venv.step(obs["shortest_path_action"])
        for i in range(2):
            if ended[i]:
                # The step after an end starts the next episode (reward 0, action ignored).
                assert infos["steps"][i] == 0 and reward[i] == 0 and infos["_episode_index"][i]
                started.append(int(infos["episode_index"][i]))
            if (terminated[i] or truncated[i]) and final[i] is None:
                final[i] = {k: infos[k][i] for k in ("steps", "spl", "success", "path_length")}
        ended = terminated | truncated
        if len(started) == 2:
            break
    assert started == [2, 3]
    single = ieve.IINEnv(SMOKE, privileged=True, obs_keys=KEYS, max_steps=300)
    for i in range(2):
        o, _ = single.reset(options={"episode_index": i})
        done = False
        while not done:
            o, _, te, tr, info = single.step(o["shortest_path_action"])
            done = te or tr
        assert final[i] == {k: info[k] for k in final[i]}, i
    assert not np.array_equal(obs["instance_imagegoal"][0], obs["instance_imagegoal"][1])


def test_bad_vector_actions_raise_and_leave_it_usable():
    venv = ieve.VectorIINEnv(2, SMOKE, obs_keys=("gps",))
    venv.reset()
    with pytest.raises(ValueError, match=r"actions shape \(4,\): must be \(2, 4\)"):
        venv.step(np.zeros(4, np.float32))
    bad = np.zeros((2, 4), np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1, 0\] \(linear\) = nan"):
        venv.step(bad)
    with pytest.raises(TypeError, match="dtype"):
        venv.step(np.zeros((2, 4), np.int32))
    _, _, _, _, infos = venv.step(np.zeros((2, 4), np.float32))
    assert list(infos["steps"]) == [1, 1]
