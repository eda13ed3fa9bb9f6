"""A random agent in ieve: one episode stepped by hand, then the same policy evaluated by the
benchmark harness (records, summary and report under runs/python-random/).

    python examples/random_agent.py        # from the repository root, with `ieve` installed
"""

import numpy as np

import ieve

env = ieve.IINEnv("scenes/smoke/episodes/smoke", max_steps=200)
obs, info = env.reset(seed=0)
print(f"episode {info['episode_id']} of {info['scene_id']}: find the {info['object_category']} "
      f"of the goal image {obs['instance_imagegoal'].shape}, {info['distance_to_goal']:.1f} m away")
rng = np.random.default_rng(0)
done = False
while not done:
    action = rng.uniform(-1, 1, 4).astype(np.float32)
    action[3] = -1.0  # never stop
    obs, reward, terminated, truncated, info = env.step(action)
    done = terminated or truncated
print(f"after {info['steps']} steps: {info['distance_to_goal']:.2f} m to go, "
      f"{info['collisions']} collisions, success {info['success']}")


class RandomPolicy:
    """Seeded per episode from the harness's seed, so results do not depend on threads."""

    def reset(self, info):
        self.rng = np.random.default_rng(info["seed"])

    def act(self, obs):
        a = self.rng.uniform(-1, 1, 4).astype(np.float32)
        a[3] = 1.0 if self.rng.random() < 0.01 else -1.0
        return a


summary = ieve.evaluate(RandomPolicy(), "runs/python-random", "scenes/smoke/episodes/smoke",
                        name="random (Python)", obs_keys=("depth",), max_steps=200, threads=2)
print(f"{summary['episodes']} episodes: Success {summary['success']:.2f}, SPL {summary['spl']:.2f}"
      " -> runs/python-random/report.md")
