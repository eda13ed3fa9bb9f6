"""ieve: Instance ImageGoal Navigation in procedurally furnished houses, from Python.

- :class:`IINEnv`: one environment, a ``gymnasium.Env`` over an episode split (also
  ``gymnasium.make("ieve/IIN-v0", ...)``);
- :class:`VectorIINEnv`: N environments stepped in parallel in one call (gymnasium's vector
  API), each with its own renderer;
- :class:`MapExploreEnv`, :class:`MapExploreVectorEnv`: the map-level environment the global
  exploration policy is trained in (the house's geometry instead of rendering);
- :func:`evaluate`: a policy of yours run by the benchmark harness, writing the same
  ``episodes.jsonl``, ``summary.json`` and ``report.md`` as ``ieve bench run``.

The simulator is Rust (``ieve._ieve``); the GIL is released while it renders and steps.
"""

import gymnasium

from ieve.env import ACTION_NAMES, DEFAULT_KEYS, PRIVILEGED_KEYS, IINEnv, check_action
from ieve.evaluate import evaluate
from ieve.explore import MapExploreEnv, MapExploreVectorEnv
from ieve.vector import VectorIINEnv

# gymnasium.make("ieve/IIN-v0", episodes=..., ...) (the same arguments as IINEnv).
gymnasium.register(id="ieve/IIN-v0", entry_point="ieve.env:IINEnv")

__all__ = [
    "ACTION_NAMES",
    "DEFAULT_KEYS",
    "PRIVILEGED_KEYS",
    "IINEnv",
    "MapExploreEnv",
    "MapExploreVectorEnv",
    "VectorIINEnv",
    "check_action",
    "evaluate",
]
