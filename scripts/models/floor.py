"""Arithmetic floor of a match decision on this machine: ONNX Runtime's fp32 matrix-product rate
and the convolution arithmetic of the exported extractors at the agent camera size.

`ieve perf match` prints each match's matrix-product GFLOP (LightGlue's layers and assignment,
from the points in play at each layer); the extractor's convolutions come from here. Their sum
over the best fp32 rate measured here is a floor on a decision's time: it leaves out every
softmax, normalisation and copy. The int8 rate (MatMulInteger, AMX or VNNI where the CPU has
them) is printed for reference only: the exported models are fp32.

Usage: python floor.py [MODELS_DIR]   (run with the export venv's python; default assets/models)
"""

import sys
import time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, shape_inference

HEIGHT, WIDTH = 640, 480  # the agent camera, portrait


def session(model_bytes, threads=2):
    o = ort.SessionOptions()
    o.intra_op_num_threads = threads
    o.add_session_config_entry("session.set_denormal_as_zero", "1")
    o.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(model_bytes, o, providers=["CPUExecutionProvider"])


def matmul_rate(m, k, n, integer=False, repeats=10):
    """Best-of-`repeats` rate of one [m, k] x [k, n] product, GFLOP/s (2 per multiply-add)."""
    ta, tb, tc = ((TensorProto.UINT8, TensorProto.INT8, TensorProto.INT32) if integer
                  else (TensorProto.FLOAT,) * 3)
    graph = helper.make_graph(
        [helper.make_node("MatMulInteger" if integer else "MatMul", ["a", "b"], ["c"])], "mm",
        [helper.make_tensor_value_info("a", ta, [m, k]),
         helper.make_tensor_value_info("b", tb, [k, n])],
        [helper.make_tensor_value_info("c", tc, [m, n])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    s = session(model.SerializeToString())
    rng = np.random.default_rng(0)
    if integer:
        feeds = {"a": rng.integers(0, 255, (m, k), dtype=np.uint8),
                 "b": rng.integers(-127, 127, (k, n), dtype=np.int8)}
    else:
        feeds = {"a": rng.standard_normal((m, k), dtype=np.float32),
                 "b": rng.standard_normal((k, n), dtype=np.float32)}
    s.run(None, feeds)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        s.run(None, feeds)
        best = min(best, time.perf_counter() - t)
    return 2 * m * k * n / best / 1e9


def conv_gflop(path):
    """GFLOP of the Conv and MatMul/Gemm nodes of an extractor on one HEIGHT x WIDTH image."""
    model = onnx.load(path)
    inp = model.graph.input[0].type.tensor_type.shape.dim
    inp[2].Clear()
    inp[2].dim_value = HEIGHT
    inp[3].Clear()
    inp[3].dim_value = WIDTH
    model = shape_inference.infer_shapes(model, data_prop=True)
    shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim]
              for v in list(model.graph.value_info) + list(model.graph.output)
              + list(model.graph.input)}
    inits = {i.name: list(i.dims) for i in model.graph.initializer}
    shapes.update(inits)
    flops = 0.0
    for node in model.graph.node:
        if node.op_type == "Conv":
            w = shapes[node.input[1]]  # [out, in/groups, kh, kw]
            out = shapes.get(node.output[0])
            if not out or 0 in out:
                raise SystemExit(f"{path}: no static shape for {node.output[0]}")
            flops += 2.0 * np.prod(out) * np.prod(w[1:])
        elif node.op_type in ("MatMul", "Gemm"):
            a, b = shapes.get(node.input[0]), shapes.get(node.input[1])
            if a and b and 0 not in a and 0 not in b:
                flops += 2.0 * np.prod(a) * b[-1]
    return flops / 1e9


def main():
    models = Path(sys.argv[1] if len(sys.argv) > 1 else "assets/models")
    shapes = [(2048, 256, 2048), (2048, 256, 768), (2048, 64, 2048), (2048, 2048, 2048),
              (1024, 96, 1024), (1024, 192, 192)]
    print("ONNX Runtime", ort.__version__, "on 2 threads: matrix products, GFLOP/s (best of 10)")
    best = 0.0
    for m, k, n in shapes:
        fp = matmul_rate(m, k, n)
        i8 = matmul_rate(m, k, n, integer=True)
        best = max(best, fp)
        print(f"  {m:>5} x {k:>4} x {n:>5}: fp32 {fp:7.0f}   int8 {i8:7.0f}")
    print(f"best fp32 rate: {best:.0f} GFLOP/s")
    for name in ("disk.onnx", "xfeat.onnx"):
        g = conv_gflop(models / name)
        print(f"{name}: {g:.1f} GFLOP of convolutions and products at {WIDTH}x{HEIGHT}, "
              f"floor {g / best * 1e3:.0f} ms at the best fp32 rate")


if __name__ == "__main__":
    main()
