"""ieve: Instance ImageGoal Navigation in procedurally furnished houses, from Python.

- :class:`IINEnv`: one environment, a ``gymnasium.Env`` over an episode split;
- :class:`VectorIINEnv`: N environments stepped in parallel in one call (gymnasium's vector
  API), each with its own renderer;
- :func:`evaluate`: a policy of yours run by the benchmark harness, writing the same
  ``episodes.jsonl``, ``summary.json`` and ``report.md`` as ``ieve bench run``.

The simulator is Rust (``ieve._ieve``); the GIL is released while it renders and steps.
"""

from ieve.env import ACTION_NAMES, DEFAULT_KEYS, PRIVILEGED_KEYS, IINEnv, check_action
from ieve.evaluate import evaluate
from ieve.vector import VectorIINEnv

__all__ = [
    "ACTION_NAMES",
    "DEFAULT_KEYS",
    "PRIVILEGED_KEYS",
    "IINEnv",
    "VectorIINEnv",
    "check_action",
    "evaluate",
]
