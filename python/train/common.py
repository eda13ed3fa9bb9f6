"""What the trainers share: episode selection, atomic outputs, figures, the bfloat16 check and float16
ONNX weights."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np


def evenly_spread(n: int, limit) -> list:
    """``limit`` indices of ``range(n)``, evenly spaced (all of them when ``limit`` is None)."""
    if limit is None or limit >= n:
        return list(range(n))
    return sorted({int(i * n / limit) for i in range(limit)})


def write_json(path: Path, value) -> None:
    part = path.with_suffix(path.suffix + ".part")
    part.write_text(json.dumps(value, indent=1) + "\n")
    os.replace(part, path)


def save_figure(fig, ax, path: Path) -> None:
    """Grid, legend, layout; written atomically as PNG."""
    import matplotlib.pyplot as plt

    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    part = path.with_suffix(".part.png")
    fig.savefig(part)
    os.replace(part, path)
    plt.close(fig)


def has_bf16() -> bool:
    """Whether the CPU multiplies bfloat16 natively (AMX or AVX512-BF16): there bfloat16
    autocast trains 2.4× (AVX512-BF16, a policy update) to 3.5× (AMX) faster than float32."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def store_half(exported: Path, path: Path) -> None:
    """Rewrites the float32 ONNX file ``exported`` as ``path`` with its float32 weights of 64
    values or more stored as float16 and cast back to float32 in the graph (half the file,
    the same arithmetic); removes ``exported``."""
    import onnx
    from onnx import helper, numpy_helper

    model = onnx.load(exported)
    graph = model.graph
    casts = []
    for init in list(graph.initializer):
        w = numpy_helper.to_array(init)
        if w.dtype != np.float32 or w.size < 64:
            continue
        name = init.name
        graph.initializer.remove(init)
        graph.initializer.append(numpy_helper.from_array(w.astype(np.float16), name + "_f16"))
        casts.append(helper.make_node("Cast", [name + "_f16"], [name], to=onnx.TensorProto.FLOAT))
    for node in reversed(casts):
        graph.node.insert(0, node)
    onnx.checker.check_model(model)
    part = path.with_suffix(".onnx.part")
    onnx.save(model, part)
    os.replace(part, path)
    exported.unlink()
