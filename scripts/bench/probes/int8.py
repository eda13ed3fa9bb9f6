"""int8 probes: (1) DISK quantised by NNCF (post-training, 64 train views, OpenVINO) against
f32 and bf16: time per view and the share of f32's keypoints at the same pixel, on 12 val views;
(2) LightGlue layer 0 with ONNX Runtime's dynamic int8 quantisation against f32: time and the
outputs' relative error. Run by runtime_probes.sh with argv: models, train views, val views."""
import glob, json, random, sys, time
import numpy as np, openvino as ov, nncf
from PIL import Image

models, train_dir, val_dir = sys.argv[1:4]
random.seed(0)
core = ov.Core()
props = {"INFERENCE_NUM_THREADS": "2", "NUM_STREAMS": "1", "PERFORMANCE_HINT": "LATENCY",
         "ENABLE_CPU_PINNING": "NO"}


def views(folder, n):
    paths = sorted(p for p in glob.glob(f"{folder}/anchors/*/*.png") if "_mask" not in p)
    imgs = [np.asarray(Image.open(p).convert("RGB"), dtype=np.float32).transpose(2, 0, 1)[None] / 255.0
            for p in random.sample(paths, n)]
    return [i for i in imgs if i.shape[2:] == (640, 480)]


out = {}
disk = core.read_model(f"{models}/disk.onnx")
t = time.time()
q = nncf.quantize(disk, nncf.Dataset(views(train_dir, 64)), preset=nncf.QuantizationPreset.PERFORMANCE)
out["disk_quantise_s"] = round(time.time() - t)
val = views(val_dir, 14)[:12]
ref = None
for name, model, hint in [("f32", disk, "f32"), ("bf16", disk, "bf16"), ("int8", q, "f32"), ("int8_bf16", q, "bf16")]:
    r = core.compile_model(model, "CPU", {**props, "INFERENCE_PRECISION_HINT": hint}).create_infer_request()
    kps, ts = [], []
    for v in val:
        r.infer({"image": v})
        s = time.perf_counter()
        r.infer({"image": v})
        ts.append((time.perf_counter() - s) * 1e3)
        kps.append({tuple(k) for k in np.round(r.get_tensor("keypoints").data).astype(int)})
    ref = ref or kps
    out[f"disk_{name}_ms"] = float(np.median(ts))
    out[f"disk_{name}_keypoints_at_f32_pixel"] = float(np.mean([len(a & b) / len(b) for a, b in zip(kps, ref)]))

import onnxruntime as ort
from onnxruntime.quantization import QuantType, quantize_dynamic
src, dst = f"{models}/lightglue_layer0.onnx", "/tmp/ieve-probe-lightglue_layer0.int8.onnx"
quantize_dynamic(src, dst, weight_type=QuantType.QInt8)
so = ort.SessionOptions()
so.intra_op_num_threads, so.inter_op_num_threads = 2, 1
f, g = (ort.InferenceSession(p, so, providers=["CPUExecutionProvider"]) for p in (src, dst))
rng = np.random.default_rng(0)
d = {i.name: rng.standard_normal([(1800 if "0" in i.name else 1700) if not isinstance(x, int) else x for x in i.shape],
                                 dtype=np.float32) for i in f.get_inputs()}
a, b = f.run(None, d), g.run(None, d)
out["lightglue_layer0_int8_rel_error"] = {o.name: float(np.linalg.norm(x - y) / np.linalg.norm(x))
                                          for o, x, y in zip(f.get_outputs(), a, b)}
for name, s in (("f32", f), ("int8_dynamic", g)):
    ts = []
    for _ in range(5):
        t = time.perf_counter()
        s.run(None, d)
        ts.append((time.perf_counter() - t) * 1e3)
    out[f"lightglue_layer0_{name}_ms"] = float(np.median(ts))
print(json.dumps(out, indent=1))
