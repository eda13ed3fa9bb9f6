"""``ieve.MapExploreEnv`` and ``ieve.MapExploreVectorEnv``: the global policy's map-level
environment — its contract, rewards that add up to the explored area, determinism, the vector
version's autoreset, and bad input."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ieve
from conftest import SMOKE
from ieve.explore import MAP_CHANNELS


def test_map_env_passes_gymnasium_checks_and_rewards_add_up_to_explored_area():
    env = ieve.MapExploreEnv(SMOKE, max_steps=100)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(options={"episode_index": 1})
    assert obs["map"].shape == (len(MAP_CHANNELS), 240, 240) and obs["map"].dtype == np.float32
    assert env.observation_space.contains(obs)
    assert info["episode_index"] == 1 and info["steps"] == 0
    # The agent stands at the window's centre: the current-location channel marks it.
    current = obs["map"][MAP_CHANNELS.index("current")]
    assert current[118:123, 118:123].all() and current.sum() == 25
    first = info["explored_m2"]
    total, decisions = 0.0, 0
    rng = np.random.default_rng(0)
    while True:
        obs, reward, terminated, truncated, info = env.step(rng.random(2).astype(np.float32))
        assert not terminated and reward >= 0.0
        total += reward
        decisions += 1
        if truncated:
            break
    assert decisions == 10 and info["steps"] == 100
    assert abs(first + total - info["explored_m2"]) < 1e-3
    assert info["explored_m2"] > first
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.5, 0.5], np.float32))


def test_map_env_is_deterministic_and_refuses_bad_goals():
    runs = []
    for _ in range(2):
        env = ieve.MapExploreEnv(SMOKE, max_steps=50)
        obs, _ = env.reset(options={"episode_index": 3})
        out = [obs["map"].copy()]
        for a in ([0.1, 0.9], [0.8, 0.2], [0.5, 0.5]):
            obs, reward, _, _, info = env.step(np.array(a, np.float32))
            out.append((obs["map"].copy(), obs["orientation"], reward, info["collisions"]))
        runs.append(out)
    assert np.array_equal(runs[0][0], runs[1][0])
    for a, b in zip(runs[0][1:], runs[1][1:]):
        assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]
    with pytest.raises(ValueError, match=r"action\[1\] = nan"):
        env.step(np.array([0.5, np.nan], np.float32))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(TypeError, match="floating point"):
        env.step(np.array([0, 1]))
    with pytest.raises(ValueError, match="map_spec.local_steps"):
        ieve.MapExploreEnv(SMOKE, map_spec={"local_steps": 0})
    with pytest.raises(ValueError, match="max_stepz"):
        ieve.MapExploreEnv(SMOKE, map_spec={"max_stepz": 3})


def test_vector_map_env_autoresets_in_the_same_step_and_matches_single_envs():
    venv = ieve.MapExploreVectorEnv(2, SMOKE, max_steps=30)
    obs, infos = venv.reset()
    assert venv.observation_space.contains(obs)
    assert list(infos["episode_index"]) == [0, 1]
    singles = [ieve.MapExploreEnv(SMOKE, max_steps=30) for _ in range(2)]
    for i, env in enumerate(singles):
        o, _ = env.reset(options={"episode_index": i})
        assert np.array_equal(o["map"], obs["map"][i])
    actions = np.array([[0.2, 0.7], [0.9, 0.1]], np.float32)
    for step in range(3):
        obs, reward, terminated, truncated, infos = venv.step(actions)
        for i, env in enumerate(singles):
            o, r, _, t, info = env.step(actions[i])
            assert r == pytest.approx(reward[i])
            assert t == truncated[i]
            if step < 2:
                assert np.array_equal(o["map"], obs["map"][i])
            else:
                # Done: the last reward, and already the next episode's first observation.
                assert infos["final_explored_m2"][i] == pytest.approx(info["explored_m2"])
                assert infos["steps"][i] == 0
    assert list(infos["episode_index"]) == [2, 3] and not terminated.any()
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        venv.step(np.zeros((3, 2), np.float32))


def test_the_frontier_explorer_is_a_baseline_and_a_teacher():
    # step_frontier walks to the map's frontier: it explores, deterministically.
    def frontier_run():
        env = ieve.MapExploreEnv(SMOKE, max_steps=200)
        _, info = env.reset(options={"episode_index": 2})
        areas = [info["explored_m2"]]
        done = False
        while not done:
            _, _, _, done, info = env.step_frontier()
            areas.append(info["explored_m2"])
        return areas

    a = frontier_run()
    assert a == frontier_run() and len(a) == 21
    assert a[-1] > 2 * a[0] and all(y >= x for x, y in zip(a, a[1:]))
    # The vector env's frontier goals are actions (the teacher's labels): in the window, the
    # same for the same state, and stepping them explores.
    vec = ieve.MapExploreVectorEnv(2, SMOKE, max_steps=200)
    vec.reset()
    goals = vec.frontier_goals()
    assert goals.shape == (2, 2) and goals.dtype == np.float32
    assert np.isfinite(goals).all() and ((goals >= 0) & (goals <= 1)).all()
    np.testing.assert_array_equal(goals, vec.frontier_goals())
    _, reward, _, _, _ = vec.step(goals)
    assert (reward > 0).all()
