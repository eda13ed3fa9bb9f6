"""N IIN environments stepped in parallel: gymnasium's vector API over ``ieve._ieve.VecSim``."""

from __future__ import annotations

import json
from typing import Iterable, Optional

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ieve import _ieve
from ieve.env import (
    ACTION_NAMES,
    default_episodes,
    env_spec_json,
    observation_space,
    resolve_keys,
)


def check_actions(actions, num_envs: int) -> np.ndarray:
    """The actions as a (num_envs, 4) float32 array, or an exception naming the problem."""
    a = np.asarray(actions)
    if a.dtype.kind != "f":
        raise TypeError(f"actions dtype {a.dtype}: must be floating point")
    if a.shape != (num_envs, 4):
        raise ValueError(
            f"actions shape {a.shape}: must be ({num_envs}, 4) = one "
            f"({', '.join(ACTION_NAMES)}) per environment"
        )
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        i, j = (int(v) for v in bad[0])
        raise ValueError(f"actions[{i}, {j}] ({ACTION_NAMES[j]}) = {a[i, j]}: not finite")
    return np.ascontiguousarray(a, dtype=np.float32)


class VectorIINEnv(VectorEnv):
    """``num_envs`` IIN environments over the same episodes, stepped in one call on rayon
    threads with the GIL released, each with its own renderer.

    Arguments as :class:`ieve.IINEnv`. Episodes are dealt in run order (shuffled by
    ``reset(seed=...)``): each environment that resets takes the next one;
    ``reset(options={"episode_indices": [...]})`` starts the given ones. Autoreset is
    gymnasium's ``NEXT_STEP``: the step after an environment ends starts its next episode
    (reward 0, its action ignored). ``infos`` hold Habitat's measures per environment.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        episodes: Optional[str] = None,
        scenes: Optional[str] = None,
        *,
        obs_keys: Optional[Iterable[str]] = None,
        privileged: bool = False,
        max_steps: Optional[int] = None,
        env_spec: Optional[dict] = None,
    ):
        self.num_envs = int(num_envs)
        self.obs_keys = resolve_keys(obs_keys, privileged)
        self._sim = _ieve.VecSim(
            str(episodes or default_episodes()),
            self.num_envs,
            None if scenes is None else str(scenes),
            env_spec_json(env_spec, max_steps),
            "rgb" in self.obs_keys,
            privileged,
        )
        self.env_spec = json.loads(self._sim.spec())
        self.single_observation_space = observation_space(self.env_spec, self.obs_keys)
        self.single_action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        g = self.env_spec["goal_image_px"]
        self._goals = np.zeros((self.num_envs, g, g, 3), np.uint8)
        self._episodes = self._sim.episode_count()
        self._order = list(range(self._episodes))
        self._cursor = 0
        self._autoreset = np.zeros(self.num_envs, bool)

    def _next_episode(self) -> int:
        i = self._order[self._cursor % self._episodes]
        self._cursor += 1
        return i

    def _call(self, actions: np.ndarray, resets: list):
        obs, goals, reward, terminated, truncated, infos = self._sim.step(actions, resets)
        if any(g is not None for g in goals):
            # A new read-only batch when a goal changes; the same one otherwise (no copy).
            self._goals = self._goals.copy()
            for i, goal in enumerate(goals):
                if goal is not None:
                    self._goals[i] = goal
            self._goals.setflags(write=False)
        obs["instance_imagegoal"] = self._goals
        obs = {k: obs[k] for k in self.obs_keys}
        return obs, reward, terminated, truncated, self._batch_infos(infos)

    def _batch_infos(self, infos: list) -> dict:
        """gymnasium's vector infos: one array per key, and ``_key`` marking the environments
        that have it (the reset ones add ``episode_index``, ``seed``, ...; the stepped ones
        ``collided``)."""
        out = {}
        keys = list(dict.fromkeys(k for info in infos for k in info))
        for key in keys:
            sample = next(info[key] for info in infos if key in info)
            text = isinstance(sample, str)
            values = [info.get(key, "" if text else type(sample)()) for info in infos]
            out[key] = np.asarray(values, dtype=object if text else None)
            out["_" + key] = np.array([key in info for info in infos])
        return out

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seed)
            self._order = [int(i) for i in self.np_random.permutation(self._episodes)]
            self._cursor = 0
        pinned = (options or {}).get("episode_indices")
        if pinned is not None:
            pinned = [int(i) for i in pinned]
            if len(pinned) != self.num_envs or not all(0 <= i < self._episodes for i in pinned):
                raise ValueError(
                    f"options['episode_indices'] = {pinned}: need {self.num_envs} indices in "
                    f"0..{self._episodes}"
                )
        resets = pinned or [self._next_episode() for _ in range(self.num_envs)]
        self._autoreset[:] = False
        obs, _, _, _, infos = self._call(np.zeros((self.num_envs, 4), np.float32), resets)
        return obs, infos

    def step(self, actions):
        a = check_actions(actions, self.num_envs)
        resets = [self._next_episode() if done else None for done in self._autoreset]
        obs, reward, terminated, truncated, infos = self._call(a, resets)
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, infos
