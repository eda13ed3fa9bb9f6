"""The IIN environment as a ``gymnasium.Env``."""

from __future__ import annotations

import json
import math
import os
from typing import Any, Iterable, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from ieve import _ieve

#: Habitat's order of the continuous action's components.
ACTION_NAMES = ("linear", "angular", "camera_pitch", "stop")
#: What every agent observes.
DEFAULT_KEYS = ("rgb", "depth", "gps", "compass", "instance_imagegoal")
#: Ground truth, only with ``privileged=True``: instance ids, categories (0 none, 1-6 chair,
#: couch, plant, bed, toilet, tv), the geodesic distance to the goal (m) and the
#: shortest-path follower's action (the policy of ``ieve run --agent shortest-path``).
PRIVILEGED_KEYS = ("instance", "semantic", "geodesic_distance", "shortest_path_action")
#: The goal categories, in the order of the ``semantic`` ids (id = index + 1).
CATEGORIES = ("chair", "couch", "plant", "bed", "toilet", "tv")


def check_action(action: Any) -> tuple:
    """The action as 4 floats, or an exception naming what is wrong with it.

    An action is a floating-point array of shape (4,): linear, angular and camera-pitch
    velocities in [-1, 1] (values outside are clipped and counted, as in Habitat) and stop
    (> 0 ends the episode).
    """
    a = np.asarray(action)
    if a.dtype.kind != "f":
        raise TypeError(
            f"action dtype {a.dtype}: must be floating point (float32 or float64)"
        )
    if a.shape != (4,):
        raise ValueError(
            f"action shape {a.shape}: must be (4,) = ({', '.join(ACTION_NAMES)})"
        )
    for i, v in enumerate(a.tolist()):
        if not math.isfinite(v):
            raise ValueError(f"action[{i}] ({ACTION_NAMES[i]}) = {v}: not finite")
    return tuple(float(v) for v in a.tolist())


def resolve_keys(obs_keys: Optional[Iterable[str]], privileged: bool) -> tuple:
    """The observation keys asked for, checked against what exists and what is granted."""
    if obs_keys is None:
        return DEFAULT_KEYS + (PRIVILEGED_KEYS if privileged else ())
    keys = tuple(obs_keys)
    for k in keys:
        if k in PRIVILEGED_KEYS and not privileged:
            raise ValueError(f"obs_keys: {k!r} is privileged: pass privileged=True")
        if k not in DEFAULT_KEYS + PRIVILEGED_KEYS:
            raise ValueError(
                f"obs_keys: unknown key {k!r} (known: {', '.join(DEFAULT_KEYS + PRIVILEGED_KEYS)})"
            )
    return keys


def env_spec_json(env_spec: Optional[dict], max_steps: Optional[int]) -> Optional[str]:
    """The Rust ``EnvSpec`` as JSON: ``env_spec``'s fields (unknown fields are refused by the
    simulator, naming them), with ``max_steps`` on top."""
    spec = dict(env_spec or {})
    if max_steps is not None:
        if int(max_steps) < 1:
            raise ValueError(f"max_steps = {max_steps}: must be at least 1")
        spec["max_steps"] = int(max_steps)
    return json.dumps(spec) if spec else None


def observation_space(spec: dict, keys: Iterable[str]) -> spaces.Dict:
    """The observation space of an environment with ``EnvSpec`` ``spec``."""
    cam = spec["camera"]
    h, w = cam["height_px"], cam["width_px"]
    g = spec["goal_image_px"]
    f32 = np.float32
    all_spaces = {
        "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
        "depth": spaces.Box(cam["depth_min_m"], cam["depth_max_m"], (h, w, 1), f32),
        "gps": spaces.Box(-np.inf, np.inf, (2,), f32),
        "compass": spaces.Box(-np.pi, np.pi, (1,), f32),
        "instance_imagegoal": spaces.Box(0, 255, (g, g, 3), np.uint8),
        "instance": spaces.Box(0, np.iinfo(np.uint32).max, (h, w, 1), np.uint32),
        "semantic": spaces.Box(0, len(CATEGORIES), (h, w, 1), np.uint8),
        "geodesic_distance": spaces.Box(0, np.inf, (1,), f32),
        "shortest_path_action": spaces.Box(-1, 1, (4,), f32),
    }
    return spaces.Dict({k: all_spaces[k] for k in keys})


def default_episodes() -> str:
    """The embedded smoke episodes of a repository checkout (``$IEVE_ROOT`` or the working
    folder)."""
    return os.path.join(os.environ.get("IEVE_ROOT", "."), "scenes/smoke/episodes/smoke")


class IINEnv(gymnasium.Env):
    """Instance ImageGoal Navigation over an episode split.

    Args:
        episodes: a split folder (``<split>.json.gz`` + ``content/``) or a split file.
        scenes: the folder of the ``<scene>.glb`` files; by default scene ids are paths.
        obs_keys: the observation keys (default :data:`DEFAULT_KEYS`, plus
            :data:`PRIVILEGED_KEYS` when privileged); colour is rendered only when ``rgb``
            is among them (or ``render_mode="rgb_array"``).
        privileged: grant ground truth (:data:`PRIVILEGED_KEYS`, :meth:`geodesic_distance`,
            :meth:`shortest_path_action`, :meth:`agent_state`).
        scene_id, episode_id: keep only the episodes of that scene, or that one episode (one
            scene + episode: every ``reset()`` starts it).
        max_steps: the step limit (default 1,000, the challenge's).
        env_spec: any other field of the simulator's ``EnvSpec`` (camera, embodiment,
            metrics, nav), as a dict.
        render_mode: ``None`` or ``"rgb_array"``.

    ``reset(seed=s)`` restarts the episode order, shuffled by ``s``; ``reset()`` takes the
    next episode (in run order, the harness's); ``options={"episode_id": ..., "scene_id":
    ...}`` or ``{"episode_index": i}`` picks one. ``step`` takes :func:`check_action`'s
    action and returns Habitat's measures in ``info`` (``distance_to_goal``, ``success``,
    ``success_1m``, ``spl``, ``soft_spl``, ``collisions``, ...); ``terminated`` when stop was
    called, ``truncated`` at the step limit. The reward is the geodesic progress toward the
    goal this step, metres.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        episodes: Optional[str] = None,
        scenes: Optional[str] = None,
        *,
        obs_keys: Optional[Iterable[str]] = None,
        privileged: bool = False,
        max_steps: Optional[int] = None,
        env_spec: Optional[dict] = None,
        render_mode: Optional[str] = None,
        scene_id: Optional[str] = None,
        episode_id: Optional[str] = None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: must be None or 'rgb_array'")
        self.render_mode = render_mode
        self.obs_keys = resolve_keys(obs_keys, privileged)
        self.privileged = privileged
        self._rgb = "rgb" in self.obs_keys or render_mode == "rgb_array"
        self._sim = _ieve.Sim(
            str(episodes or default_episodes()),
            None if scenes is None else str(scenes),
            env_spec_json(env_spec, max_steps),
            self._rgb,
            privileged,
        )
        self.env_spec = json.loads(self._sim.spec())
        self.episodes = self._sim.episodes()
        self.observation_space = observation_space(self.env_spec, self.obs_keys)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self._episodes = [
            i
            for i, (scene, episode) in enumerate(self.episodes)
            if scene_id in (None, scene) and (episode_id is None or str(episode_id) == episode)
        ]
        self._order = list(self._episodes)
        if not self._order:
            raise ValueError(
                f"scene_id = {scene_id!r}, episode_id = {episode_id!r}: no such episode in "
                f"{episodes or default_episodes()}"
            )
        self._cursor = 0
        self._goal = None
        self._last_rgb = None
        self.episode: Optional[dict] = None

    def _observation(self, obs: dict) -> dict:
        self._last_rgb = obs.get("rgb")
        obs["instance_imagegoal"] = self._goal
        return {k: obs[k] for k in self.obs_keys}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        n = len(self._order)
        if "episode_id" in options:
            index = self._sim.find(str(options["episode_id"]), options.get("scene_id"))
        elif "episode_index" in options:
            index = int(options["episode_index"])
            if not 0 <= index < len(self.episodes):
                raise ValueError(
                    f"options['episode_index'] = {index}: out of range (0..{len(self.episodes)})"
                )
        else:
            if seed is not None:
                self._order = [self._episodes[int(i)] for i in self.np_random.permutation(n)]
                self._cursor = 0
            index = self._order[self._cursor % n]
            self._cursor += 1
        obs, goal, info = self._sim.reset(index)
        self._goal = goal
        self.episode = dict(info)
        return self._observation(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self._sim.step(check_action(action))
        return self._observation(obs), float(reward), terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self._last_rgb
        return None

    def geodesic_distance(self) -> float:
        """Privileged: the geodesic distance from the robot to the goal's nearest view point,
        metres (``inf`` where unreachable)."""
        return self._sim.oracle()[0]

    def shortest_path_action(self) -> np.ndarray:
        """Privileged: the next action of the shortest-path follower (the policy of ``ieve run
        --agent shortest-path``)."""
        return np.asarray(self._sim.oracle()[1], dtype=np.float32)

    def agent_state(self) -> dict:
        """Privileged: the robot's true floor position (x, y, z) m, yaw and camera pitch, rad."""
        position, yaw, pitch = self._sim.state()
        return {"position": np.asarray(position, np.float32), "yaw": yaw, "pitch": pitch}

    def close(self):
        self._last_rgb = None
