"""The map-level exploration environment the global exploration policy is trained in.

IEVE explores with SemExp's learned global policy (``RL_Policy``): every 10 steps it reads the
agent's map and picks a long-term goal in a 240 × 240-cell window around the agent (12 m at
5 cm), which the agent's planner walks to. Here the map comes from the house's geometry
instead of rendered depth (``ieve_agent::global_policy::MapEnv`` in Rust), so a decision costs
milliseconds, and the reward is the area newly explored (m²; the release multiplies it by
``intrinsic_rew_coeff`` = 0.02).

Observations (the release's ``global_input`` and ``extras``): ``map``, float32
``(14, 240, 240)`` in [0, 1] — obstacle, explored, current location, visited of the window;
the same four of the whole 720 × 720 map max-pooled by 3; one channel per goal category
(chair, couch, plant, bed, toilet, tv) — ``orientation`` (0..71, 5° bins) and
``goal_category`` (0..5). Actions: ``Box(0, 1, (2,))``, ``[row, col]`` of the window (apply
the sigmoid to a policy's raw outputs first, as the release does).
"""

from __future__ import annotations

import json
import math
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ieve import _ieve
from ieve.env import CATEGORIES, default_episodes, env_spec_json

#: Channels of the ``map`` observation, in order.
MAP_CHANNELS = (
    "obstacle", "explored", "current", "visited",
    "global_obstacle", "global_explored", "global_current", "global_visited",
) + CATEGORIES
#: Orientation bins (the release's 5°).
ORIENTATION_BINS = 72


def check_goal(action: Any, where: str = "action") -> tuple:
    """A long-term goal as 2 floats in [0, 1], or an exception naming the problem."""
    a = np.asarray(action)
    if a.dtype.kind != "f":
        raise TypeError(f"{where} dtype {a.dtype}: must be floating point")
    if a.shape != (2,):
        raise ValueError(f"{where} shape {a.shape}: must be (2,) = (row, col) in [0, 1]")
    for i, v in enumerate(a.tolist()):
        if not math.isfinite(v):
            raise ValueError(f"{where}[{i}] = {v}: not finite")
    return tuple(float(v) for v in a.tolist())


def _space(side: int) -> spaces.Dict:
    return spaces.Dict(
        {
            "map": spaces.Box(0.0, 1.0, (len(MAP_CHANNELS), side, side), np.float32),
            "orientation": spaces.Discrete(ORIENTATION_BINS),
            "goal_category": spaces.Discrete(len(CATEGORIES)),
        }
    )


def _side(spec: dict) -> int:
    return spec["map"]["size_cells"] // 3


def _sim_args(episodes, scenes, env_spec, map_spec, max_steps) -> dict:
    """The native environments' keyword arguments (a ``MapEnvSpec`` takes its fields and
    ``max_steps`` by the same rule as an ``EnvSpec``)."""
    return {
        "episodes": str(episodes or default_episodes()),
        "scenes": None if scenes is None else str(scenes),
        "env_spec": env_spec_json(env_spec, None),
        "map_spec": env_spec_json(map_spec, max_steps),
    }


class MapExploreEnv(gymnasium.Env):
    """The global policy's environment over an episode split (see the module docs).

    Args:
        episodes: a split folder or file (default: the embedded smoke episodes).
        scenes: the folder of the ``<scene>.glb`` files; by default scene ids are paths.
        max_steps: steps per episode (default 1000, the release's; 10 per decision).
        map_spec: other ``MapEnvSpec`` fields (``local_steps``, ``map``, ``planner``, ...).
        env_spec: ``EnvSpec`` fields (the head camera and the embodiment).

    ``reset(seed=...)`` shuffles the episode order; ``options={"episode_index": i}`` starts
    episode ``i``. ``truncated`` at the step limit (never ``terminated``); ``info`` has
    ``explored_m2``, ``steps``, ``collisions`` and the episode's ids.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        episodes: Optional[str] = None,
        scenes: Optional[str] = None,
        *,
        max_steps: Optional[int] = None,
        map_spec: Optional[dict] = None,
        env_spec: Optional[dict] = None,
    ):
        self._sim = _ieve.MapExplore(**_sim_args(episodes, scenes, env_spec, map_spec, max_steps))
        self.map_spec = json.loads(self._sim.spec())
        self.observation_space = _space(_side(self.map_spec))
        self.action_space = spaces.Box(0.0, 1.0, (2,), np.float32)
        self._order = list(range(len(self._sim)))
        self._cursor = 0
        self._started = False

    @staticmethod
    def _obs(out) -> tuple:
        m, orientation, goal, reward, done, info = out
        return {"map": m, "orientation": orientation, "goal_category": goal}, reward, done, info

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None:
            self._order = [int(i) for i in self.np_random.permutation(len(self._order))]
            self._cursor = 0
        index = (options or {}).get("episode_index")
        if index is None:
            index = self._order[self._cursor % len(self._order)]
            self._cursor += 1
        elif not 0 <= int(index) < len(self._order):
            raise ValueError(
                f"options['episode_index'] = {index}: must be in 0..{len(self._order)}"
            )
        obs, _, _, info = self._obs(self._sim.reset(int(index)))
        self._started = True
        return obs, info

    def step(self, action):
        if not self._started:
            raise RuntimeError("step before reset: call reset first")
        obs, reward, done, info = self._obs(self._sim.step(check_goal(action)))
        if done:
            self._started = False
        return obs, float(reward), False, bool(done), info

    def step_frontier(self):
        """One decision of the frontier explorer instead of a policy's (the agent's
        ``explore: frontier``: walk to the nearest cell of the map's frontier), the baseline a
        learned policy is measured against; returns what ``step`` returns."""
        if not self._started:
            raise RuntimeError("step before reset: call reset first")
        obs, reward, done, info = self._obs(self._sim.step_frontier())
        if done:
            self._started = False
        return obs, float(reward), False, bool(done), info


class MapExploreVectorEnv(VectorEnv):
    """``num_envs`` map-level environments stepped in one call on rayon threads (the GIL
    released), sharing their houses' worlds. Environment ``i`` starts episode ``start + i``
    (``reset(options={"start": start})``, default 0), and each that finishes takes the next
    episode in run order. Autoreset is gymnasium's
    ``SAME_STEP``: an environment that reaches its step limit returns its last reward with
    ``truncated`` set, and already the next episode's first observation; its info has
    ``final_explored_m2`` (no final observation is kept)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        episodes: Optional[str] = None,
        scenes: Optional[str] = None,
        *,
        max_steps: Optional[int] = None,
        map_spec: Optional[dict] = None,
        env_spec: Optional[dict] = None,
    ):
        self.num_envs = int(num_envs)
        self._sim = _ieve.MapExploreVec(
            n=self.num_envs, **_sim_args(episodes, scenes, env_spec, map_spec, max_steps)
        )
        self.map_spec = json.loads(self._sim.spec())
        self.single_observation_space = _space(_side(self.map_spec))
        self.single_action_space = spaces.Box(0.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.num_episodes = self._sim.num_episodes()

    @staticmethod
    def _batch(out) -> tuple:
        maps, orientation, goal, reward, done, infos = out
        obs = {"map": maps, "orientation": orientation, "goal_category": goal}
        batched = {}
        for key in dict.fromkeys(k for info in infos for k in info):
            present = [key in info for info in infos]
            values = [info.get(key, 0.0) for info in infos]
            text = isinstance(next(v for v, p in zip(values, present) if p), str)
            batched[key] = np.asarray(values, dtype=object if text else None)
            batched["_" + key] = np.asarray(present)
        return obs, reward, done, batched

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        start = int((options or {}).get("start", 0))
        obs, _, _, infos = self._batch(self._sim.reset(start))
        return obs, infos

    def frontier_goals(self) -> np.ndarray:
        """Each environment's frontier explorer goal as an action, ``(num_envs, 2)`` float32:
        the frontier cell nearest the agent along the planner's traversible cells, as ``[row,
        col]`` of the local window (clamped to it); NaN where no frontier cell is reachable.
        Labels for imitating the frontier explorer (``step`` them to act as it does)."""
        return self._sim.frontier_goals()

    def step(self, actions):
        a = np.asarray(actions)
        if a.dtype.kind != "f":
            raise TypeError(f"actions dtype {a.dtype}: must be floating point")
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions shape {a.shape}: must be ({self.num_envs}, 2)")
        if not np.isfinite(a).all():
            i, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"actions[{i}, {j}] = {a[i, j]}: not finite")
        obs, reward, done, infos = self._batch(
            self._sim.step(np.ascontiguousarray(a, dtype=np.float32))
        )
        return obs, reward, np.zeros(self.num_envs, bool), done, infos
