"""ONNX Runtime's OpenVINO execution provider (the onnxruntime-openvino wheel) against its CPU
provider, on LightGlue layer 0 (1,800 × 1,700 points) and DISK (480 × 640): medians of 5.
Run by runtime_probes.sh with argv: models."""
import json, sys, time
import numpy as np, onnxruntime as ort

models = sys.argv[1]
out = {"onnxruntime": ort.__version__, "providers": ort.get_available_providers()}
rng = np.random.default_rng(0)
for model, dims in (("lightglue_layer0", (1800, 1700)), ("disk", None)):
    for label, providers in (("cpu", ["CPUExecutionProvider"]),
                             ("openvino_ep_fp32", [("OpenVINOExecutionProvider", {"device_type": "CPU", "precision": "FP32", "num_of_threads": "2", "num_streams": "1"})]),
                             ("openvino_ep_accuracy", [("OpenVINOExecutionProvider", {"device_type": "CPU", "precision": "ACCURACY", "num_of_threads": "2", "num_streams": "1"})]),
                             ("openvino_ep_bf16", [("OpenVINOExecutionProvider", {"device_type": "CPU", "precision": "BF16", "num_of_threads": "2", "num_streams": "1"})])):
        so = ort.SessionOptions()
        so.intra_op_num_threads, so.inter_op_num_threads = 2, 1
        try:
            s = ort.InferenceSession(f"{models}/{model}.onnx", so, providers=providers)
        except Exception as e:
            out[f"{model}_{label}"] = f"failed: {e}"
            continue
        if dims:
            d = {i.name: rng.standard_normal([(dims[0] if "0" in i.name else dims[1]) if not isinstance(x, int) else x for x in i.shape], dtype=np.float32) for i in s.get_inputs()}
        else:
            d = {"image": rng.random((1, 3, 640, 480), dtype=np.float32)}
        s.run(None, d)
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            s.run(None, d)
            ts.append((time.perf_counter() - t) * 1e3)
        out[f"{model}_{label}_ms"] = float(np.median(ts))
        out[f"{model}_{label}_providers"] = s.get_providers()
print(json.dumps(out, indent=1))
