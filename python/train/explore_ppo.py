"""Trains the global exploration policy (IEVE's ``RL_Policy``, SemExp's) with PPO in the
map-level environment (``ieve.MapExploreVectorEnv``), and exports it to ONNX for the agent's
``--explore rl``.

The network, the distribution and the optimiser follow the release (``XiaohanLei/IEVE``:
``model.py`` ``Goal_Oriented_Semantic_Policy`` and ``RL_Policy``, ``utils/distributions.py``
``DiagGaussian``, ``algo/ppo.py``, ``utils/storage.py``, defaults of ``arguments.py``):

- input: the map (14 × 240 × 240: 4 local, 4 global max-pooled, 6 category channels; the
  release's ``num_sem_categories + 8``), the orientation bin (``nn.Embedding(72, 8)``) and the
  goal category (``nn.Embedding(6, 8)``);
- ``MaxPool2d(2)``, then conv 3 × 3 to 32, 64, 128 channels each followed by a max-pool, conv to
  64 and 32 (15 × 15 × 32), flattened into ``linear1`` (hidden 256, ``global_hidden_size``),
  ``linear2`` (256) and a critic; non-recurrent;
- the action (``--head``): ``gaussian`` is the release's diagonal Gaussian over 2 outputs with
  a state-independent log-std, the environment getting ``sigmoid`` of the sample as ``[row,
  col]`` of the local window (``cpu_actions = nn.Sigmoid()(g_action)``); ``cells``, the
  default here, is a departure: a categorical distribution over the trunk's 15 × 15 cells
  (0.8 m each) of the window, each cell scored from its own features and the hidden state,
  the goal being the chosen cell's centre. A Gaussian has one mode, so imitating a teacher
  whose goals lie in every direction regresses it onto their mean (the agent's own position);
  a categorical holds every mode;
- PPO: clip 0.2, 4 epochs, ``num_processes // 2`` mini-batches, value loss 0.5 (clipped),
  entropy 0.001, Adam lr 2.5e-5 eps 1e-5, gradient norm 0.5, 20 decisions per rollout
  (``num_global_steps``), discounted returns with gamma 0.99 (``use_gae`` is off by default),
  advantages normalised per update;
- reward: ``intrinsic_rew_coeff`` (0.02) × the area newly explored, m² (the release adds the
  object-goal reward of its environment; this trains exploration only).

A second departure, off by default: ``--imitate K`` first runs K rollouts that learn the
frontier explorer's goals (``MapExploreVectorEnv.frontier_goals``: the nearest reachable
frontier cell) where it has one (cross-entropy of its cell, or the squared error of the
sigmoid output for ``gaussian``) and the returns (the critic), at ``--imitate-lr``. The
teacher acts with a probability falling from 1 to 0 over the K rollouts and the network's
own sample otherwise and wherever the teacher has no goal (DAgger: the network learns on the
states it reaches itself). PPO then starts from there with a fresh optimiser. The release
trains by PPO alone over some 10⁷ frames; at this CPU's budget (~10⁴ decisions an hour) PPO
from scratch learns a fixed goal direction and explores less than random goals
(``assets/policies/README.md``).

Outputs in ``--out``: ``policy.pt`` (state dict), ``explore-rl.onnx`` (inputs ``map``
f32 ``(B, 14, 240, 240)`` and ``extras`` f32 ``(B, 2)`` = orientation bin, goal category;
output ``goal`` f32 ``(B, 2)`` in [0, 1], the distribution's mode (the most probable cell's
centre, or the sigmoid of the Gaussian's mean); weights stored as float16
and cast to float32 on load, so the file is half the size), ``curve.json`` and ``curve.png``
(explored area at the end of each training episode, against decisions), ``train.json`` (the
command, the settings, the wall time).

Usage (``scripts/train-explore.sh`` sets up the environment and the train episodes)::

    python python/train/explore_ppo.py --episodes scenes/train/episodes/train \\
        --scenes scenes/train --imitate 60 --updates 60 --max-steps 400 --lr 5e-5 \\
        --threads 1 --out runs/train/explore-rl
"""

from __future__ import annotations

import argparse
import warnings
import math
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

import ieve
from ieve.env import CATEGORIES as CATEGORY_NAMES
from ieve.explore import MAP_CHANNELS, ORIENTATION_BINS

from common import has_bf16, save_figure, store_half, write_json

CATEGORIES = len(CATEGORY_NAMES)
CHANNELS = len(MAP_CHANNELS)


HEADS = ("cells", "gaussian")


class Policy(nn.Module):
    """``RL_Policy(model_type=1)`` with ``Goal_Oriented_Semantic_Policy``'s trunk and critic.

    ``head``: ``gaussian`` is the release's ``DiagGaussian`` over 2 outputs (the sigmoid of a
    sample is the goal); ``cells`` (this repository's default) is a categorical distribution
    over the trunk's ``side / 16`` squared cells of the local window (15 × 15 cells of 0.8 m at
    the default 240 × 240 map), scored by a 1 × 1 convolution over each cell's features and the
    hidden state, the goal being the cell's centre."""

    def __init__(self, side: int = 240, hidden: int = 256, head: str = "cells"):
        super().__init__()
        if side % 16:
            raise ValueError(f"map side {side}: must be a multiple of 16")
        if head not in HEADS:
            raise ValueError(f"head {head!r}: must be one of {', '.join(HEADS)}")
        self.head, self.cells = head, side // 16
        conv = lambda i, o: nn.Conv2d(i, o, 3, stride=1, padding=1)  # noqa: E731
        self.main = nn.Sequential(
            nn.MaxPool2d(2), conv(CHANNELS, 32), nn.ReLU(),
            nn.MaxPool2d(2), conv(32, 64), nn.ReLU(),
            nn.MaxPool2d(2), conv(64, 128), nn.ReLU(),
            nn.MaxPool2d(2), conv(128, 64), nn.ReLU(),
            conv(64, 32), nn.ReLU(),
        )
        self.linear1 = nn.Linear(self.cells ** 2 * 32 + 8 * 2, hidden)
        self.linear2 = nn.Linear(hidden, 256)
        self.critic_linear = nn.Linear(256, 1)
        self.orientation_emb = nn.Embedding(ORIENTATION_BINS, 8)
        self.goal_emb = nn.Embedding(CATEGORIES, 8)
        if head == "gaussian":
            self.fc_mean = nn.Linear(256, 2)
            self.logstd = nn.Parameter(torch.zeros(2))
        else:
            self.cell_context = nn.Linear(256, 32)
            self.cell_score = nn.Sequential(nn.Conv2d(64, 32, 1), nn.ReLU(), nn.Conv2d(32, 1, 1))

    def forward(self, maps: torch.Tensor, extras: torch.Tensor, bf16: bool = False):
        """Value ``(B,)`` and the action distribution's parameters, float32: the mean ``(B, 2)``
        before the sigmoid (``gaussian``) or the cells' logits ``(B, cells²)``, row-major
        (``cells``); ``bf16``: the layers run under bfloat16 autocast, channels-last."""
        if bf16:
            maps = maps.contiguous(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            features = self.main(maps)
            x = torch.cat((features.flatten(1), self.orientation_emb(extras[:, 0]),
                           self.goal_emb(extras[:, 1])), 1)
            x = torch.relu(self.linear1(x))
            x = torch.relu(self.linear2(x))
            value = self.critic_linear(x).squeeze(-1)
            if self.head == "gaussian":
                out = self.fc_mean(x)
            else:
                context = torch.relu(self.cell_context(x))[:, :, None, None]
                context = context.expand(-1, -1, self.cells, self.cells)
                out = self.cell_score(torch.cat((features, context), 1)).flatten(1)
        return value.float(), out.float()

    def dist(self, out: torch.Tensor):
        if self.head == "gaussian":
            return torch.distributions.Independent(
                torch.distributions.Normal(out, self.logstd.exp().expand_as(out)), 1)
        return torch.distributions.Categorical(logits=out)

    def goal(self, action: torch.Tensor) -> torch.Tensor:
        """The long-term goal ``(B, 2)`` of actions: ``[row, col]`` of the window in [0, 1]."""
        if self.head == "gaussian":
            return torch.sigmoid(action)
        row = torch.div(action, self.cells, rounding_mode="floor")
        col = action - row * self.cells
        return (torch.stack((row, col), -1).float() + 0.5) / self.cells

    def deterministic(self, out: torch.Tensor) -> torch.Tensor:
        """The distribution's mode, as the release acts (``deterministic=True``)."""
        return out if self.head == "gaussian" else out.argmax(-1)

    def cell_of(self, goal: torch.Tensor) -> torch.Tensor:
        """The cell (``cells`` head) holding each goal ``(B, 2)`` in [0, 1]²."""
        rc = (goal * self.cells).long().clamp(0, self.cells - 1)
        return rc[:, 0] * self.cells + rc[:, 1]


class Exported(nn.Module):
    """What the agent runs: floats in (the ONNX backend feeds f32), the mode's goal out."""

    def __init__(self, policy: Policy):
        super().__init__()
        self.policy = policy

    def forward(self, maps: torch.Tensor, extras: torch.Tensor) -> torch.Tensor:
        _, out = self.policy(maps, extras.round().long())
        return self.policy.goal(self.policy.deterministic(out))


def extras_of(obs: dict) -> np.ndarray:
    return np.stack([obs["orientation"], obs["goal_category"]], axis=1).astype(np.int64)


def export_onnx(policy: Policy, path: Path, side: int) -> None:
    """Writes the policy's ONNX file with float16 weights (cast to float32 in the graph)."""
    tmp = path.with_suffix(".f32.onnx")
    exported = Exported(policy).eval()
    maps = torch.zeros(1, CHANNELS, side, side)
    extras = torch.zeros(1, 2)
    warnings.filterwarnings("ignore", "You are using the legacy TorchScript", DeprecationWarning)
    torch.onnx.export(
        exported, (maps, extras), tmp, opset_version=17, dynamo=False,
        input_names=["map", "extras"], output_names=["goal"],
        dynamic_axes={"map": {0: "batch"}, "extras": {0: "batch"}, "goal": {0: "batch"}},
    )
    store_half(tmp, path)


def plot_curve(curve: list, path: Path, window: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for phase, colour, name in (("imitate", "tab:green", "frontier explorer (imitated)"),
                                ("ppo", "tab:blue", "policy (PPO)")):
        part = [c for c in curve if c.get("phase", "ppo") == phase]
        if not part:
            continue
        x = np.array([c["decisions"] for c in part])
        y = np.array([c["explored_m2"] for c in part])
        ax.plot(x, y, ".", alpha=0.3, color=colour, label=f"episode, {name}")
        if len(y) >= window:
            smooth = np.convolve(y, np.ones(window) / window, mode="valid")
            ax.plot(x[window - 1:], smooth, color=colour, label=f"mean of {window}, {name}")
    ax.set_xlabel("decisions (10 agent steps each)")
    ax.set_ylabel("explored area at episode end, m²")
    ax.set_title("RL exploration policy: PPO in the map-level environment (train houses)")
    save_figure(fig, ax, path)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", default=None, help="episode split (default: the smoke split)")
    p.add_argument("--scenes", default=None, help="folder of the split's .glb files")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--updates", type=int, default=600, help="PPO updates")
    p.add_argument("--imitate", type=int, default=0,
                   help="updates of imitating the frontier explorer before PPO (a warm start "
                   "for a CPU budget; 0: PPO from scratch, as the release)")
    p.add_argument("--imitate-lr", type=float, default=1e-3)
    p.add_argument("--init", type=Path, default=None,
                   help="start from this policy.pt (of the same --head)")
    p.add_argument("--head", choices=HEADS, default="cells",
                   help="the action's distribution: cells (a categorical over the window's "
                   "cells, this repository's) or gaussian (the release's DiagGaussian)")
    p.add_argument("--max-wall-s", type=float, default=None,
                   help="stop (and save) after the update that passes this wall time")
    p.add_argument("--num-envs", type=int, default=4, help="the release's num_processes")
    p.add_argument("--rollout", type=int, default=20, help="num_global_steps")
    p.add_argument("--max-steps", type=int, default=1000, help="agent steps per episode")
    p.add_argument("--lr", type=float, default=2.5e-5)
    p.add_argument("--eps", type=float, default=1e-5)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--ppo-epochs", type=int, default=4)
    p.add_argument("--mini-batches", type=int, default=None, help="default num_envs // 2")
    p.add_argument("--value-coef", type=float, default=0.5)
    p.add_argument("--entropy-coef", type=float, default=0.001)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--reward-coef", type=float, default=0.02, help="intrinsic_rew_coeff")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=2, help="torch's CPU threads")
    p.add_argument("--precision", choices=["auto", "f32", "bf16"], default="auto",
                   help="of training's forward and backward passes (auto: bf16 where the CPU "
                   "has AMX or AVX512-BF16, 2.4-3.5x faster; the export is float32 either way)")
    p.add_argument("--save-every", type=int, default=50, help="updates between checkpoints")
    args = p.parse_args(argv)
    if args.imitate < 0:
        p.error(f"--imitate = {args.imitate}: must be ≥ 0")
    if args.updates < 0 or args.updates + args.imitate < 1:
        p.error(f"--updates = {args.updates}: must be ≥ 0, and ≥ 1 without --imitate")
    for name in ("num_envs", "rollout", "max_steps", "ppo_epochs", "threads"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} = {getattr(args, name)}: must be at least 1")
    if args.precision == "auto":
        args.precision = "bf16" if has_bf16() else "f32"
    if args.mini_batches is None:
        args.mini_batches = max(args.num_envs // 2, 1)
    if not 1 <= args.mini_batches <= args.num_envs * args.rollout:
        p.error(f"--mini-batches = {args.mini_batches}: must be in 1..num_envs × rollout")
    return args


def train(args: argparse.Namespace) -> dict:
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    env = ieve.MapExploreVectorEnv(
        args.num_envs, args.episodes, args.scenes, max_steps=args.max_steps
    )
    side = env.single_observation_space["map"].shape[-1]
    policy = Policy(side, head=args.head)
    if args.init is not None:
        policy.load_state_dict(torch.load(args.init))
    bf16 = args.precision == "bf16"
    if bf16:
        policy = policy.to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(policy.parameters(), lr=args.lr, eps=args.eps)
    opt_imitate = torch.optim.Adam(policy.parameters(), lr=args.imitate_lr, eps=args.eps)
    n, t_len = args.num_envs, args.rollout
    # The episode order starts at a seed-chosen episode so that seeds see different houses.
    start = int(np.random.default_rng(args.seed).integers(env.num_episodes))
    obs, _ = env.reset(seed=args.seed, options={"start": start})
    maps = torch.zeros(t_len + 1, n, CHANNELS, side, side)
    extras = torch.zeros(t_len + 1, n, 2, dtype=torch.long)
    actions = (torch.zeros(t_len, n, 2) if args.head == "gaussian"
               else torch.zeros(t_len, n, dtype=torch.long))
    logps = torch.zeros(t_len, n)
    values = torch.zeros(t_len + 1, n)
    rewards = torch.zeros(t_len, n)
    masks = torch.ones(t_len + 1, n)
    maps[0] = torch.from_numpy(obs["map"])
    extras[0] = torch.from_numpy(extras_of(obs))
    labels = torch.zeros(t_len, n, 2)
    labelled = torch.zeros(t_len, n, dtype=torch.bool)
    curve, log = [], []
    decisions, started = 0, time.time()
    env_secs = 0.0
    rng = np.random.default_rng(args.seed)
    total = args.imitate + args.updates
    for update in range(total):
        phase = "imitate" if update < args.imitate else "ppo"
        if update == args.imitate:
            opt = torch.optim.Adam(policy.parameters(), lr=args.lr, eps=args.eps)
        for t in range(t_len):
            if phase == "imitate":
                # The frontier explorer's goals are the labels (where it has one); it acts
                # with probability beta, falling from 1 to 0 over the imitation (DAgger), the
                # network's sample otherwise and wherever the teacher has no goal.
                goal = env.frontier_goals()
                none = ~np.isfinite(goal).all(axis=1)
                labels[t] = torch.from_numpy(np.where(none[:, None], 0.5, goal))
                labelled[t] = torch.from_numpy(~none)
                beta = 1.0 - update / args.imitate
                student = (rng.random(n) >= beta) | none
                if student.any():
                    with torch.no_grad():
                        _, out = policy(maps[t], extras[t], bf16)
                        own = policy.goal(policy.dist(out).sample()).numpy()
                    goal[student] = own[student]
            else:
                with torch.no_grad():
                    value, out = policy(maps[t], extras[t], bf16)
                    dist = policy.dist(out)
                    action = dist.sample()
                    logps[t] = dist.log_prob(action)
                values[t], actions[t] = value, action
                goal = policy.goal(action).numpy()
            t0 = time.time()
            obs, reward, _, truncated, info = env.step(goal)
            env_secs += time.time() - t0
            decisions += n
            maps[t + 1] = torch.from_numpy(obs["map"])
            extras[t + 1] = torch.from_numpy(extras_of(obs))
            rewards[t] = torch.from_numpy(np.asarray(reward, np.float32)) * args.reward_coef
            masks[t + 1] = torch.from_numpy((~np.asarray(truncated)).astype(np.float32))
            for i in np.flatnonzero(truncated):
                curve.append({
                    "decisions": decisions,
                    "update": update,
                    "phase": phase,
                    "explored_m2": float(info["final_explored_m2"][i]),
                })
        with torch.no_grad():
            values[t_len], _ = policy(maps[t_len], extras[t_len], bf16)
        returns = torch.zeros(t_len + 1, n)
        returns[t_len] = values[t_len]
        for t in reversed(range(t_len)):
            returns[t] = returns[t + 1] * args.gamma * masks[t + 1] + rewards[t]
        adv = returns[:-1] - values[:-1]
        adv = (adv - adv.mean()) / (adv.std() + 1e-5)
        batch = t_len * n
        flat = lambda x: x.reshape(batch, *x.shape[2:])  # noqa: E731
        b_maps, b_extras = flat(maps[:-1]), flat(extras[:-1])
        b_actions, b_logps, b_values = flat(actions), flat(logps), flat(values[:-1])
        b_returns, b_adv = flat(returns[:-1]), flat(adv)
        losses = np.zeros(3)
        if phase == "imitate":
            b_labels, b_labelled = flat(labels), flat(labelled).float()
            for _ in range(args.ppo_epochs):
                for idx in torch.randperm(batch).chunk(args.mini_batches):
                    value, out = policy(b_maps[idx], b_extras[idx], bf16)
                    # Only decisions where the teacher had a frontier to go to: the squared
                    # error of the goal (gaussian), the cross-entropy of its cell (cells).
                    if args.head == "gaussian":
                        err = (torch.sigmoid(out) - b_labels[idx]).pow(2).sum(-1)
                    else:
                        err = nn.functional.cross_entropy(
                            out, policy.cell_of(b_labels[idx]), reduction="none")
                    w = b_labelled[idx]
                    goal_loss = (err * w).sum() / w.sum().clamp(min=1.0)
                    value_loss = 0.5 * (value - b_returns[idx]).pow(2).mean()
                    opt_imitate.zero_grad()
                    (goal_loss + value_loss * args.value_coef).backward()
                    nn.utils.clip_grad_norm_(policy.parameters(), args.max_grad_norm)
                    opt_imitate.step()
                    losses += [value_loss.item(), goal_loss.item(), 0.0]
        for _ in range(args.ppo_epochs if phase == "ppo" else 0):
            perm = torch.randperm(batch)
            for idx in perm.chunk(args.mini_batches):
                value, out = policy(b_maps[idx], b_extras[idx], bf16)
                dist = policy.dist(out)
                logp = dist.log_prob(b_actions[idx])
                entropy = dist.entropy().mean()
                ratio = torch.exp(logp - b_logps[idx])
                s1 = ratio * b_adv[idx]
                s2 = torch.clamp(ratio, 1 - args.clip, 1 + args.clip) * b_adv[idx]
                action_loss = -torch.min(s1, s2).mean()
                clipped = b_values[idx] + (value - b_values[idx]).clamp(-args.clip, args.clip)
                value_loss = 0.5 * torch.max(
                    (value - b_returns[idx]).pow(2), (clipped - b_returns[idx]).pow(2)
                ).mean()
                opt.zero_grad()
                (value_loss * args.value_coef + action_loss - entropy * args.entropy_coef).backward()
                nn.utils.clip_grad_norm_(policy.parameters(), args.max_grad_norm)
                opt.step()
                losses += [value_loss.item(), action_loss.item(), entropy.item()]
        losses /= args.ppo_epochs * args.mini_batches
        maps[0], extras[0], masks[0] = maps[t_len], extras[t_len], masks[t_len]
        recent = [c["explored_m2"] for c in curve[-20:]]
        entry = {
            "update": update,
            "phase": phase,
            "decisions": decisions,
            "wall_s": round(time.time() - started, 2),
            "value_loss": losses[0],
            # (imitation: the squared goal error, in window sides²)
            "action_loss": losses[1],
            "entropy": losses[2],
            "mean_reward": float(rewards.mean()),
            "recent_explored_m2": float(np.mean(recent)) if recent else None,
        }
        log.append(entry)
        print(
            f"{phase} {update + 1}/{total}: {decisions} decisions, "
            f"{entry['wall_s']:.0f} s, reward {entry['mean_reward']:.3f}, "
            f"explored (last 20 episodes) {entry['recent_explored_m2'] or float('nan'):.1f} m², "
            f"value loss {losses[0]:.4f}, "
            + (f"goal loss {losses[1]:.4f}" if phase == "imitate" else f"entropy {losses[2]:.3f}"),
            flush=True,
        )
        over = args.max_wall_s is not None and time.time() - started > args.max_wall_s
        if (update + 1) % args.save_every == 0 or update + 1 == total or over:
            save(args, policy, side, curve, log, time.time() - started, env_secs, decisions)
        if over:
            print(f"stopping: --max-wall-s {args.max_wall_s} passed", flush=True)
            break
    return {"curve": curve, "log": log}


def save(args, policy, side, curve, log, wall_s, env_secs, decisions) -> None:
    part = args.out / "policy.pt.part"
    torch.save(policy.state_dict(), part)
    os.replace(part, args.out / "policy.pt")
    export_onnx(policy, args.out / "explore-rl.onnx", side)
    write_json(args.out / "curve.json", {"episodes": curve, "updates": log})
    plot_curve(curve, args.out / "curve.png", window=20)
    settings = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    write_json(args.out / "train.json", {
        "command": " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv]),
        "settings": settings,
        "updates_done": len(log),
        "decisions": decisions,
        "episodes_finished": len(curve),
        "wall_s": round(wall_s, 1),
        "env_s": round(env_secs, 1),
        "torch": torch.__version__,
        "threads": args.threads,
    })


def main(argv=None) -> int:
    args = parse_args(argv)
    started = time.time()
    train(args)
    print(f"wrote {args.out} in {time.time() - started:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
