"""A policy of yours, run by the benchmark harness."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, Iterable, Optional

from ieve import _ieve
from ieve.env import check_action, default_episodes, env_spec_json, resolve_keys


class _EpisodePolicy:
    """One episode's policy as the harness calls it: ``reset(info)`` then ``act(obs)``."""

    def __init__(self, policy: Any, keys: tuple):
        self.policy = policy
        self.keys = keys

    def reset(self, info: dict) -> None:
        if hasattr(self.policy, "reset"):
            self.policy.reset(info)

    def act(self, obs: dict) -> tuple:
        obs = {k: obs[k] for k in self.keys}
        act = getattr(self.policy, "act", None)
        action = act(obs) if act is not None else self.policy(obs)
        return check_action(action)


def evaluate(
    policy: Any,
    out: str,
    episodes: Optional[str] = None,
    *,
    scenes: Optional[str] = None,
    name: Optional[str] = None,
    limit: Optional[int] = None,
    threads: Optional[int] = 1,
    privileged: bool = False,
    obs_keys: Optional[Iterable[str]] = None,
    max_steps: Optional[int] = None,
    env_spec: Optional[dict] = None,
    progress: bool = False,
) -> dict:
    """Runs ``policy`` over the episodes with the harness of ``ieve bench run`` and returns the
    summary (Habitat's means).

    ``policy`` is a callable ``obs -> action`` or an object with ``act(obs)`` (and optionally
    ``reset(info)``, called at each episode's start with ``episode_id``, ``scene_id``,
    ``seed`` (seed your randomness from it: results then do not depend on ``threads``),
    ``max_steps``, ``goal_hfov_deg`` and ``instance_imagegoal``). Observations are those of
    :class:`ieve.IINEnv` (``obs_keys``, ``privileged`` as there).

    ``out`` receives ``plan.json``, ``episodes.jsonl`` (one record per episode: measures,
    trajectory, failure class), ``summary.json`` and ``report.md``. A second call with the
    same ``out`` and agent resumes: episodes already recorded are skipped, failed ones retried.
    An exception in the policy fails that episode (recorded with its message); the others go
    on. ``limit`` takes that many episodes evenly spaced over the run order; ``threads``
    episodes run at once (rendering in parallel, the policy under the GIL; a policy with
    ``reset`` is deep-copied per episode when ``threads != 1``).

    To show the run as a row of a suite beside IEVE, add a variant ``{"name": ..., "label":
    ..., "agent": {"kind": "external", "name": NAME, "records": OUT}}`` to a suite file and
    run ``ieve bench run --suite FILE``.
    """
    keys = resolve_keys(obs_keys, privileged)
    stateful = hasattr(policy, "reset")

    def make():
        p = copy.deepcopy(policy) if stateful and threads != 1 else policy
        return _EpisodePolicy(p, keys)

    if name is None:
        name = getattr(policy, "name", None) or getattr(
            policy, "__name__", type(policy).__name__
        )
    summary = _ieve.evaluate(
        make,
        str(name),
        str(episodes or default_episodes()),
        str(Path(out)),
        None if scenes is None else str(scenes),
        limit,
        threads,
        privileged,
        "rgb" in keys,
        env_spec_json(env_spec, max_steps),
        progress,
    )
    return json.loads(summary)
