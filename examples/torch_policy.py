"""A minimal PyTorch policy stepping the vector environment (no training): a small CNN over the
depth image and the goal image, a Gaussian over the three velocities, stop never called.
Shows the shapes and dtypes a learned policy meets; replace the network with yours.

    pip install torch   # CPU wheel: pip install torch --index-url https://download.pytorch.org/whl/cpu
    python examples/torch_policy.py
"""

import time

import numpy as np
import torch
from torch import nn

import ieve


class Policy(nn.Module):
    def __init__(self):
        super().__init__()

        def encoder(channels):
            return nn.Sequential(
                nn.Conv2d(channels, 16, 8, stride=4), nn.ReLU(),
                nn.Conv2d(16, 32, 4, stride=2), nn.ReLU(),
                nn.AdaptiveAvgPool2d(4), nn.Flatten(),
            )

        self.depth = encoder(1)
        self.goal = encoder(3)
        self.head = nn.Sequential(nn.Linear(2 * 32 * 16 + 3, 128), nn.ReLU(), nn.Linear(128, 3))

    def forward(self, obs):
        depth = torch.from_numpy(obs["depth"]).permute(0, 3, 1, 2)  # N×1×640×480, metres
        goal = torch.from_numpy(np.array(obs["instance_imagegoal"])).permute(0, 3, 1, 2).float() / 255
        pose = torch.cat([torch.from_numpy(obs["gps"]), torch.from_numpy(obs["compass"])], 1)
        return self.head(torch.cat([self.depth(depth), self.goal(goal), pose], 1))


def main(num_envs=2, steps=50):
    envs = ieve.VectorIINEnv(num_envs, "scenes/smoke/episodes/smoke",
                             obs_keys=("depth", "gps", "compass", "instance_imagegoal"))
    policy = Policy().eval()
    obs, infos = envs.reset(seed=0)
    started = time.perf_counter()
    with torch.no_grad():
        for _ in range(steps):
            mean = torch.tanh(policy(obs))
            velocities = torch.clamp(mean + 0.3 * torch.randn_like(mean), -1, 1).numpy()
            actions = np.concatenate([velocities, -np.ones((num_envs, 1), np.float32)], 1)
            obs, reward, terminated, truncated, infos = envs.step(actions)
    secs = time.perf_counter() - started
    print(f"{num_envs} envs x {steps} steps in {secs:.1f} s ({num_envs * steps / secs:.0f} "
          f"steps/s with the policy); distance to goal now {infos['distance_to_goal'].round(2)}")


if __name__ == "__main__":
    main()
