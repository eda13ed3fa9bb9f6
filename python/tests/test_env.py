"""``ieve.IINEnv``: gymnasium's checker, the observation and action contract, bad actions,
the privileged helpers."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ieve
from conftest import SMOKE


def test_check_env_passes():
    env = ieve.IINEnv(SMOKE, max_steps=50, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    # Registered with gymnasium too (with its checker and order-enforcing wrappers).
    made = gymnasium.make("ieve/IIN-v0", episodes=SMOKE, max_steps=50, render_mode="rgb_array")
    check_env(made.unwrapped)
    obs, _ = made.reset(seed=1)
    assert made.observation_space.contains(obs)
    assert made.render().shape == (640, 480, 3)


def test_observations_match_the_space_and_colour_is_rendered_only_when_asked():
    env = ieve.IINEnv(SMOKE, obs_keys=("depth", "gps", "compass", "instance_imagegoal"))
    obs, info = env.reset(options={"episode_index": 0})
    assert set(obs) == {"depth", "gps", "compass", "instance_imagegoal"}
    assert env.observation_space.contains(obs)
    assert obs["depth"].shape == (640, 480, 1) and obs["depth"].dtype == np.float32
    assert obs["instance_imagegoal"].shape == (512, 512, 3)
    assert not obs["instance_imagegoal"].flags.writeable
    # The goal image is a picture of something, not a blank.
    assert obs["instance_imagegoal"].std() > 5
    assert info["distance_to_goal"] > 0 and info["steps"] == 0
    assert env._sim is not None and env._rgb is False
    # GPS and compass start at the origin of the start pose.
    assert np.allclose(obs["gps"], 0) and np.allclose(obs["compass"], 0)
    obs, reward, terminated, truncated, info = env.step(np.array([1, 0, 0, -1], np.float32))
    assert obs["gps"][0] > 0.05, "a full forward step moves forward"
    assert (terminated, truncated) == (False, False) and info["steps"] == 1
    # Privileged keys need the privilege.
    with pytest.raises(ValueError, match="privileged"):
        ieve.IINEnv(SMOKE, obs_keys=("depth", "instance"))


def test_bad_actions_raise_naming_the_problem_and_leave_the_env_usable():
    env = ieve.IINEnv(SMOKE, obs_keys=("depth",))
    env.reset(options={"episode_index": 1})
    with pytest.raises(ValueError, match=r"action\[1\] \(angular\) = nan: not finite"):
        env.step(np.array([0, np.nan, 0, -1], np.float32))
    with pytest.raises(ValueError, match=r"action shape \(3,\): must be \(4,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(TypeError, match="action dtype int64: must be floating point"):
        env.step(np.array([0, 0, 0, -1]))
    with pytest.raises(ValueError, match="not finite"):
        env.step([np.inf, 0.0, 0.0, -1.0])
    _, _, _, _, info = env.step(np.array([0.5, 0.2, 0, -1], np.float64))
    assert info["steps"] == 1, "the refused actions did not count"
    # Stepping after the end asks for a reset.
    env.step(np.array([0, 0, 0, 1], np.float32))
    with pytest.raises(ValueError, match=r"call reset\(\) first"):
        env.step(np.array([0, 0, 0, -1], np.float32))
    env.reset()


def test_reset_picks_episodes_in_order_by_id_and_by_seed():
    env = ieve.IINEnv(SMOKE, obs_keys=("gps",))
    ids = [env.reset()[1]["episode_id"] for _ in range(3)]
    assert [e for _, e in env.episodes[:3]] == ids
    scene, episode = env.episodes[5]
    _, info = env.reset(options={"episode_id": episode, "scene_id": scene})
    assert (info["scene_id"], info["episode_id"]) == (scene, episode)
    with pytest.raises(ValueError, match="no such episode"):
        env.reset(options={"episode_id": "nope"})
    # One scene + episode: every reset starts it.
    one = ieve.IINEnv(SMOKE, obs_keys=("gps",), scene_id=scene, episode_id=episode)
    assert {one.reset()[1]["episode_id"] for _ in range(2)} | {
        one.reset(seed=3)[1]["episode_id"]} == {episode}
    with pytest.raises(ValueError, match="no such episode"):
        ieve.IINEnv(SMOKE, scene_id="nowhere.glb")
    a = [env.reset(seed=7)[1]["episode_index"]] + [env.reset()[1]["episode_index"] for _ in range(3)]
    b = [env.reset(seed=7)[1]["episode_index"]] + [env.reset()[1]["episode_index"] for _ in range(3)]
    assert a == b and len(set(a)) == 4


def test_privileged_helpers_lead_to_the_goal_and_the_ground_truth_is_consistent():
    env = ieve.IINEnv(SMOKE, privileged=True, obs_keys=("depth", "semantic", "instance",
                                                        "geodesic_distance",
                                                        "shortest_path_action"))
    obs, info = env.reset(options={"episode_index": 2})
    d0 = env.geodesic_distance()
    assert d0 == pytest.approx(info["distance_to_goal"], abs=1e-5)
    assert obs["geodesic_distance"][0] == pytest.approx(d0)
    assert np.array_equal(obs["shortest_path_action"], env.shortest_path_action())
    # The category image is the instance image through the scene's table.
    ids, cats = obs["instance"][..., 0], obs["semantic"][..., 0]
    assert ((ids == 0) <= (cats == 0)).all()
    assert cats.max() <= 6
    start = env.agent_state()["position"]
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(obs["shortest_path_action"])
        done = terminated or truncated
    assert terminated and info["success"] == 1.0 and info["spl"] > 0.9
    assert np.linalg.norm(env.agent_state()["position"] - start) > 0.5
    with pytest.raises(ValueError, match="privileged=True"):
        ieve.IINEnv(SMOKE).geodesic_distance()


def test_a_camera_preset_names_the_release_camera_and_depth_follows_its_range():
    env = ieve.IINEnv(SMOKE, obs_keys=("depth",), env_spec={"camera": "ieve-release"})
    cam = env.env_spec["camera"]
    assert (cam["width_px"], cam["height_px"], cam["hfov_deg"]) == (480, 640, 79.0)
    assert (cam["depth_min_m"], cam["depth_max_m"]) == (0.0, 30.0)
    obs, _ = env.reset(options={"episode_index": 0})
    assert env.observation_space.contains(obs)
    assert obs["depth"].shape == (640, 480, 1)
    # The same pose through the challenge camera sees a narrower field: another image.
    narrow = ieve.IINEnv(SMOKE, obs_keys=("depth",))
    narrow_obs, _ = narrow.reset(options={"episode_index": 0})
    assert narrow.env_spec["camera"]["hfov_deg"] == 42.0
    assert not np.array_equal(obs["depth"], narrow_obs["depth"])
    with pytest.raises(ValueError, match="unknown camera preset"):
        ieve.IINEnv(SMOKE, env_spec={"camera": "habitat"})


def test_bad_construction_names_the_problem():
    with pytest.raises(ValueError, match="no-such-folder"):
        ieve.IINEnv("no-such-folder")
    with pytest.raises(ValueError, match="max_stepz"):
        ieve.IINEnv(SMOKE, env_spec={"max_stepz": 3})
    with pytest.raises(ValueError, match=r"env_spec.embodiment: .*radius_m"):
        ieve.IINEnv(SMOKE, env_spec={"embodiment": {"radius_m": -1.0}})
    with pytest.raises(ValueError, match="render_mode"):
        ieve.IINEnv(SMOKE, render_mode="human")
