"""Trains the instance segmenter of the agent's ``--perception onnx`` on a dataset of
``seg_data.py``, from scratch, and exports it to ONNX.

The model is torchvision's LR-ASPP with a MobileNetV3-Large backbone (``lraspp_mobilenet_v3_large``,
no pretrained weights: none can be fetched here), a semantic segmenter over the background and
the six goal categories. It is the CPU's choice in place of the paper's Mask R-CNN: one
forward and backward costs ~0.12 s per 240 × 320 frame here against ~1 s for a Mask R-CNN with
the same backbone at the same size, and Mask R-CNN from scratch needs many more epochs.
Instances are the connected regions of one category in its output, cut by the agent
(``agent/src/segmenter.rs``, the ``semantic`` outputs), so look-alikes that touch in the image
merge into one instance — the mask AP on val measures what that costs.

The network sees the frame at half its size (each 2 × 2 block averaged, which is what the
exported model's bilinear resize by 0.5 computes); the exported ONNX file takes the frame at
full size and returns class probabilities at full size:

- input ``image``: float32 ``(1, 3, H, W)``, RGB in [0, 1] (normalised inside);
- output ``probs``: float32 ``(1, 7, H, W)``, softmax over background, chair, couch, plant,
  bed, toilet, tv (class ``k`` is ``ieve.env.CATEGORIES[k - 1]``);
- weights stored as float16, cast to float32 in the graph.

Outputs in ``--out``: ``segmenter.onnx``, ``class-map.json`` (the agent's class map),
``agent.json`` (an agent config: ``--perception onnx`` with this model, each pixel its most
probable class, regions of 100 pixels or more scoring 0.5), ``model.pt`` (state dict),
``curve.json`` / ``curve.png`` (training loss and val pixel IoU per epoch) and ``train.json``
(command, settings, wall time).

Usage::

    python python/train/seg_train.py --train runs/seg/train --val runs/seg/val \\
        --epochs 12 --out runs/train/segmenter
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

from ieve.env import CATEGORIES

from common import has_bf16, save_figure, store_half, write_json

CLASSES = 1 + len(CATEGORIES)
MEAN = (0.485, 0.456, 0.406)
STD = (0.229, 0.224, 0.225)
CLASS_MAP_FORMAT = "ieve-class-map/1"
#: The agent drops regions of fewer pixels (at 480 × 640: a 10 × 10 patch).
MIN_AREA_PX = 100


def network() -> nn.Module:
    from torchvision.models.segmentation import lraspp_mobilenet_v3_large

    return lraspp_mobilenet_v3_large(weights=None, weights_backbone=None, num_classes=CLASSES)


_MEAN = torch.tensor(MEAN).view(1, 3, 1, 1)
_STD = torch.tensor(STD).view(1, 3, 1, 1)


def normalise(x: torch.Tensor) -> torch.Tensor:
    return (x - _MEAN) / _STD


class Exported(nn.Module):
    """The file's graph: full-size RGB in [0, 1] → class probabilities at full size."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        size = image.shape[-2:]
        x = F.interpolate(normalise(image), scale_factor=0.5, mode="bilinear",
                          align_corners=False)
        logits = self.net(x)["out"]
        logits = F.interpolate(logits, size=size, mode="bilinear", align_corners=False)
        return logits.softmax(1)


def half(rgb: np.ndarray) -> np.ndarray:
    """Each 2 × 2 block averaged (what a bilinear resize by 0.5 computes)."""
    h, w = rgb.shape[0] // 2 * 2, rgb.shape[1] // 2 * 2
    blocks = rgb[:h, :w].reshape(h // 2, 2, w // 2, 2, -1).astype(np.float32)
    return (blocks.mean(axis=(1, 3)) + 0.5).astype(np.uint8)


def load(folder: Path, limit=None) -> tuple:
    """The frames of a dataset at half size: RGB (N, h, w, 3) uint8 and categories (N, h, w)."""
    index = folder / "index.jsonl"
    if not index.is_file():
        raise FileNotFoundError(f"{index}: no such dataset index (make it with seg_data.py)")
    rows = [json.loads(line) for line in index.read_text().splitlines() if line.strip()]
    if limit is not None:
        rows = rows[: max(limit, 0)]
    if not rows:
        raise ValueError(f"{index}: no frames")
    rgb, sem = [], []
    for row in rows:
        image = np.asarray(Image.open(folder / row["image"]).convert("RGB"))
        labels = np.asarray(Image.open(folder / row["semantic"]))
        if labels.shape != image.shape[:2]:
            raise ValueError(f"{folder / row['semantic']}: size {labels.shape} differs from "
                             f"its image's {image.shape[:2]}")
        if int(labels.max()) >= CLASSES:
            raise ValueError(f"{folder / row['semantic']}: category {int(labels.max())} "
                             f"(expected 0..{CLASSES - 1})")
        rgb.append(half(image))
        sem.append(labels[::2, ::2][: rgb[-1].shape[0], : rgb[-1].shape[1]])
    return np.stack(rgb), np.stack(sem)


def class_weights(sem: np.ndarray) -> torch.Tensor:
    """1 / √frequency, relative to the background's, at most 10 (absent classes: 10)."""
    counts = np.bincount(sem.reshape(-1), minlength=CLASSES).astype(np.float64)
    freq = counts / counts.sum()
    w = np.where(freq > 0, np.sqrt(freq[0] / np.maximum(freq, 1e-12)), 10.0)
    return torch.tensor(np.clip(w, 1.0, 10.0), dtype=torch.float32)


def batch(rgb: np.ndarray, sem: np.ndarray, picks: np.ndarray, rng, augment: bool) -> tuple:
    x = torch.from_numpy(rgb[picks]).permute(0, 3, 1, 2).float() / 255.0
    y = torch.from_numpy(sem[picks].astype(np.int64))
    if augment:
        flip = torch.from_numpy(rng.random(len(picks)) < 0.5)
        x[flip] = x[flip].flip(-1)
        y[flip] = y[flip].flip(-1)
        gain = torch.from_numpy(rng.uniform(0.75, 1.25, (len(picks), 1, 1, 1))).float()
        bias = torch.from_numpy(rng.uniform(-0.08, 0.08, (len(picks), 1, 1, 1))).float()
        x = (x * gain + bias).clamp(0.0, 1.0)
    return x, y


def forward(net: nn.Module, x: torch.Tensor, bf16: bool) -> torch.Tensor:
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        x = normalise(x)
        if bf16:
            x = x.contiguous(memory_format=torch.channels_last)
        return net(x)["out"].float()


@torch.no_grad()
def pixel_iou(net: nn.Module, rgb, sem, bf16: bool, size: int = 16) -> list:
    """Per class: intersection over union of the argmax with the ground truth, all frames."""
    net.eval()
    inter = np.zeros(CLASSES)
    union = np.zeros(CLASSES)
    for start in range(0, len(rgb), size):
        picks = np.arange(start, min(start + size, len(rgb)))
        x, y = batch(rgb, sem, picks, None, augment=False)
        pred = forward(net, x, bf16).argmax(1)
        for c in range(CLASSES):
            p, t = pred == c, y == c
            inter[c] += (p & t).sum().item()
            union[c] += (p | t).sum().item()
    net.train()
    return [float(i / u) if u > 0 else None for i, u in zip(inter, union)]


def export(net: nn.Module, out: Path) -> None:
    tmp = out / "segmenter.f32.onnx"
    model = Exported(net).eval()
    image = torch.zeros(1, 3, 640, 480)
    warnings.filterwarnings("ignore", "You are using the legacy TorchScript", DeprecationWarning)
    with torch.no_grad():
        torch.onnx.export(
            model, (image,), tmp, opset_version=17, dynamo=False,
            input_names=["image"], output_names=["probs"],
            dynamic_axes={"image": {2: "height", 3: "width"},
                          "probs": {2: "height", 3: "width"}},
        )
    store_half(tmp, out / "segmenter.onnx")
    classes = {str(k + 1): name for k, name in enumerate(CATEGORIES)}
    write_json(out / "class-map.json", {"format": CLASS_MAP_FORMAT, "classes": classes})
    write_json(out / "agent.json", {
        "perception": "onnx",
        "onnx": {
            "model": str(out / "segmenter.onnx"),
            "class_map": str(out / "class-map.json"),
            "outputs": {"kind": "semantic", "probs": "probs", "min_area_px": MIN_AREA_PX},
            "mask_threshold": 0.0,
            "score_threshold": 0.5,
        },
    })


def plot(curve: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    epochs = [c["epoch"] for c in curve]
    ax.plot(epochs, [c["loss"] for c in curve], "o-", label="training loss (weighted CE)")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax2 = ax.twinx()
    miou = [c["val_mean_iou"] for c in curve]
    ax2.plot(epochs, miou, "s-", color="tab:orange", label="val mean IoU, goal categories")
    ax2.set_ylabel("IoU")
    ax2.set_ylim(0, 1)
    ax.set_title("Segmenter (LR-ASPP MobileNetV3, from scratch): train houses → val houses")
    handles = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(handles=handles, loc="center right")
    save_figure(fig, ax, path)


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--train", required=True, type=Path, help="seg_data.py dataset (train houses)")
    p.add_argument("--val", required=True, type=Path, help="seg_data.py dataset (val houses)")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--epochs", type=int, default=12)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--limit", type=int, default=None, help="train frames used (first N)")
    p.add_argument("--val-limit", type=int, default=300, help="val frames for the IoU curve")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--init", type=Path, default=None,
                   help="start from this model.pt (a further run of the schedule)")
    p.add_argument("--precision", choices=["auto", "f32", "bf16"], default="auto",
                   help="auto: bf16 autocast where the CPU has AMX or AVX512-BF16")
    p.add_argument("--max-wall-s", type=float, default=None,
                   help="stop after the epoch that passes this wall time, and export")
    args = p.parse_args(argv)
    if args.epochs < 1 or args.batch < 1 or args.threads < 1:
        p.error("--epochs, --batch and --threads must be >= 1")
    if args.precision == "auto":
        args.precision = "bf16" if has_bf16() else "f32"
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    start = time.time()
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    rgb, sem = load(args.train, args.limit)
    val_rgb, val_sem = load(args.val, args.val_limit)
    weights = class_weights(sem)
    bf16 = args.precision == "bf16"
    net = network()
    if args.init is not None:
        net.load_state_dict(torch.load(args.init))
    if bf16:
        net = net.to(memory_format=torch.channels_last)
    steps_per_epoch = math.ceil(len(rgb) / args.batch)
    total = steps_per_epoch * args.epochs
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    warmup = min(100, total // 10 + 1)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * s / total)))
    curve = []
    net.train()
    for epoch in range(1, args.epochs + 1):
        order = rng.permutation(len(rgb))
        losses = []
        for k in range(steps_per_epoch):
            picks = order[k * args.batch:(k + 1) * args.batch]
            x, y = batch(rgb, sem, picks, rng, augment=True)
            loss = F.cross_entropy(forward(net, x, bf16), y, weight=weights)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
        iou = pixel_iou(net, val_rgb, val_sem, bf16)
        goal = [v for v in iou[1:] if v is not None]
        curve.append({
            "epoch": epoch,
            "loss": float(np.mean(losses)),
            "val_iou": dict(zip(["background", *CATEGORIES], iou)),
            "val_mean_iou": float(np.mean(goal)) if goal else None,
            "wall_s": round(time.time() - start, 1),
        })
        print(f"epoch {epoch}: loss {curve[-1]['loss']:.3f}, val mean IoU "
              f"{curve[-1]['val_mean_iou']:.3f}, {curve[-1]['wall_s']:.0f} s", flush=True)
        write_json(args.out / "curve.json", curve)
        if args.max_wall_s is not None and time.time() - start > args.max_wall_s:
            break
    part = args.out / "model.pt.part"
    torch.save(net.state_dict(), part)
    os.replace(part, args.out / "model.pt")
    export(net.float().to(memory_format=torch.contiguous_format), args.out)
    plot(curve, args.out / "curve.png")
    write_json(args.out / "train.json", {
        "command": shlex.join([sys.executable, *sys.argv]),
        "settings": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "train_frames": int(len(rgb)),
        "val_frames": int(len(val_rgb)),
        "class_weights": weights.tolist(),
        "epochs_done": len(curve),
        "wall_s": round(time.time() - start, 1),
        "torch": torch.__version__,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
