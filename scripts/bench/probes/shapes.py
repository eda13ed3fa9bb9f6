"""OpenVINO's cost of a new input shape: LightGlue layer 0 (bf16 hint) on one shape repeated,
then on shapes it has not seen; and RSS over 200 random shapes with the CPU plugin's runtime
cache at its default (5,000 shapes) and at ieve's 32. Run by runtime_probes.sh."""
import json, sys, time
import numpy as np, openvino as ov

LAYER = sys.argv[1]
out = {}


def request(capacity=None):
    core = ov.Core()
    props = {"INFERENCE_PRECISION_HINT": "bf16", "INFERENCE_NUM_THREADS": "2", "NUM_STREAMS": "1",
             "PERFORMANCE_HINT": "LATENCY", "ENABLE_CPU_PINNING": "NO"}
    if capacity is not None:
        props["CPU_RUNTIME_CACHE_CAPACITY"] = str(capacity)
    core.set_property("CPU", props)
    return core.compile_model(core.read_model(LAYER), "CPU").create_infer_request()


rng = np.random.default_rng(0)


def feed(n0, n1):
    return {"desc0": rng.standard_normal((1, n0, 256), dtype=np.float32),
            "desc1": rng.standard_normal((1, n1, 256), dtype=np.float32),
            "enc0": rng.standard_normal((2, 1, 1, n0, 64), dtype=np.float32),
            "enc1": rng.standard_normal((2, 1, 1, n1, 64), dtype=np.float32)}


def ms(r, d):
    t = time.perf_counter()
    r.infer(d)
    return (time.perf_counter() - t) * 1e3


r = request()
ms(r, feed(1500, 1500))
d = feed(1800, 1700)
ms(r, d)
out["same_shape_ms"] = float(np.median([ms(r, d) for _ in range(7)]))
out["new_shape_ms"] = float(np.median([ms(r, feed(1800 + k, 1700 - k)) for k in range(1, 8)]))


def rss_mb():
    return int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20


for cap in (None, 32):
    r = request(cap)
    base = rss_mb()
    t = time.perf_counter()
    for _ in range(200):
        r.infer(feed(int(rng.integers(200, 2048)), int(rng.integers(200, 2048))))
    out[f"rss_growth_mb_200_shapes_cache_{cap or 'default'}"] = round(rss_mb() - base)
    out[f"s_200_shapes_cache_{cap or 'default'}"] = round(time.perf_counter() - t, 1)
print(json.dumps(out, indent=1))
