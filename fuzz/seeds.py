#!/usr/bin/env python3
"""Seed corpora for the fuzz targets, made from the committed files (copies and small cut-downs,
so that each execution stays cheap): `python3 fuzz/seeds.py OUT_DIR` writes OUT_DIR/<target>/."""

import glob
import gzip
import json
import os
import shutil
import struct
import sys
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def put(out, target, name, data):
    d = os.path.join(out, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def read(path):
    with open(os.path.join(ROOT, path), "rb") as f:
        return f.read()


def png(w, h, color_type, bit_depth=8, palette=None):
    """A small PNG (filter 0 rows of a gradient) of the given PNG colour type."""
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[color_type]
    bpp = channels * bit_depth // 8
    rows = b""
    for y in range(h):
        rows += b"\0" + bytes(((x * 7 + y * 3 + c) % 256) for x in range(w) for c in range(bpp))

    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)

    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bit_depth, color_type, 0, 0, 0))
    if color_type == 3:
        out += chunk(b"PLTE", palette or bytes(range(256)) * 3)
    return out + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")


def glb(doc, bin_chunk):
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    bin_chunk += b"\0" * (-len(bin_chunk) % 4)
    total = 12 + 8 + len(js) + 8 + len(bin_chunk)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(bin_chunk), 0x004E4942) + bin_chunk)


def small_glb(with_texture, indexed):
    """One room node (extras.ieve_room) holding a quad, optionally textured with a tiny PNG."""
    pos = [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)]
    nrm = [(0, 1, 0)] * 4
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
    idx = [0, 1, 2, 0, 2, 3]
    blob = b"".join(struct.pack("<3f", *p) for p in pos)
    blob += b"".join(struct.pack("<3f", *n) for n in nrm)
    blob += b"".join(struct.pack("<2f", *t) for t in uv)
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
             {"buffer": 0, "byteOffset": 48, "byteLength": 48},
             {"buffer": 0, "byteOffset": 96, "byteLength": 32}]
    acc = [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 0, 1]},
           {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
           {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}]
    attrs = {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}
    prim = {"attributes": attrs, "mode": 4}
    if indexed:
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": 12})
        acc.append({"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"})
        blob += b"".join(struct.pack("<H", i) for i in idx)
        blob += b"\0" * (-len(blob) % 4)
        prim["indices"] = 3
    doc = {"asset": {"version": "2.0"}, "scene": 0,
           "scenes": [{"nodes": [0]}],
           "nodes": [{"name": "room", "mesh": 0, "extras": {"ieve_room": 1}, "children": [1]},
                     {"name": "obj", "mesh": 0, "extras": {"ieve_instance": 1}, "translation": [0.5, 0, 0.5]}],
           "meshes": [{"name": "quad", "primitives": [prim]}],
           "accessors": acc, "bufferViews": views}
    if with_texture:
        img = png(4, 4, 2)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(img)})
        blob += img
        blob += b"\0" * (-len(blob) % 4)
        doc["images"] = [{"bufferView": len(views) - 1, "mimeType": "image/png"}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [1, 0.5, 0.5, 1]}}]
        prim["material"] = 0
    doc["buffers"] = [{"byteLength": len(blob)}]
    return glb(doc, blob)


def cut_episodes(content, goals=2, episodes=3):
    """A content file cut down to its first goals and the episodes that target them."""
    keep = dict(list(content.get("goals", {}).items())[:goals])
    for goal in keep.values():
        for field in ("view_points", "image_goals"):
            if isinstance(goal.get(field), list):
                goal[field] = goal[field][:2]
    eps = [e for e in content.get("episodes", []) if any(k.endswith("_" + str(e.get("object_id", e.get("goal_object_id", "")))) for k in keep)]
    return {"goals": keep, "episodes": (eps or content.get("episodes", []))[:episodes]}


def main(out):
    shutil.rmtree(out, ignore_errors=True)
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/smoke/*.annotation.json"))):
        put(out, "scene_annotation", os.path.basename(p), read(p))
    put(out, "scene_glb", "quad.glb", small_glb(False, False))
    put(out, "scene_glb", "quad-indexed.glb", small_glb(False, True))
    put(out, "scene_glb", "quad-textured.glb", small_glb(True, True))
    # The committed meshes, only their JSON chunk and the start of the binary one (whole, they are
    # over a megabyte of JPEG each and slow every execution down).
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/smoke/*.glb"))):
        put(out, "scene_glb", os.path.basename(p) + ".head", read(p)[:65536])
    split = read("scenes/smoke/episodes/smoke/smoke.json.gz")
    put(out, "episodes", "smoke.json.gz", split)
    put(out, "episodes", "smoke.json", gzip.decompress(split))
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/smoke/episodes/smoke/content/*.json.gz"))):
        content = json.loads(gzip.decompress(read(p)))
        small = json.dumps(cut_episodes(content)).encode()
        name = os.path.basename(p)[: -len(".json.gz")]
        put(out, "episodes", name + ".cut.json", small)
        put(out, "episodes", name + ".cut.json.gz", gzip.compress(small, mtime=0))
    for p in sorted(glob.glob(os.path.join(ROOT, "reid-dataset/results/*/thresholds*.json"))):
        put(out, "thresholds", p.split("/")[-2] + "-" + os.path.basename(p), read(p))
    for p in sorted(glob.glob(os.path.join(ROOT, "bench/src/suites/*.json"))):
        put(out, "suite", os.path.basename(p), read(p))
        suite = json.loads(read(p))
        for v in suite.get("variants", []):
            agent = v.get("agent", {})
            if agent.get("kind") == "ieve":
                cfg = json.dumps(agent.get("config", {}), indent=2).encode()
                put(out, "agent_config", os.path.basename(p)[:-5] + "-" + v["name"] + ".json", cfg)
                put(out, "run_config", os.path.basename(p)[:-5] + "-" + v["name"] + ".json", cfg)
    # reid_sequences: eval.json, NUL, pairs.jsonl. No evaluation folder is committed, so the
    # seed is the smallest folder the reader takes apart, plus the first pairs of any local
    # evaluation (runs/reid*/*/eval-*/, git-ignored) when there is one.
    put(out, "reid_sequences", "empty", b"{}\0")
    for d in sorted(glob.glob(os.path.join(ROOT, "runs/reid*/*/eval-*")))[:4]:
        pairs = b"".join(open(os.path.join(d, "pairs.jsonl"), "rb").readlines()[:8])
        put(out, "reid_sequences", d.replace("/", "_")[-60:], read(os.path.join(d, "eval.json")) + b"\0" + pairs)
    # seg_index: index.jsonl lines of a segmentation dataset (none committed).
    put(out, "seg_index", "empty-object", b"{}\n")
    # HM3D: a `.semantic.txt`, NUL, a textured `.semantic.glb` whose texels (the gradient of
    # png(): texel (x, y) = (7x + 3y, +1, +2)) carry the instance colours of the table.
    table = ("HM3D Semantic Annotations\n"
             '1,000102,"chair",0\n2,070809,"bed",1\n3,030405,"sofa",1\n4,0A0B0C,"plant",2\n')
    put(out, "hm3d", "quad.semantic", table.encode() + b"\0" + small_glb(True, True))
    put(out, "hm3d", "quad-untextured.semantic", table.encode() + b"\0" + small_glb(False, False))
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/smoke/*.floorplan.png"))):
        put(out, "match_png", os.path.basename(p), read(p))
    for name, (w, h, ct, bd) in {"rgb": (64, 64, 2, 8), "rgba": (64, 72, 6, 8), "gray": (80, 64, 0, 8),
                                 "palette": (64, 64, 3, 8), "gray-alpha": (64, 64, 4, 8),
                                 "rgb16": (64, 64, 2, 16)}.items():
        put(out, "match_png", name + ".png", png(w, h, ct, bd))
    # match_onnx: byte 0 picks the matcher (bit 0) and input scale (bits 1-2), byte 1 the
    # keypoint budget; then a PNG of at most 256 px a side.
    for pick in range(8):
        for budget in range(2):
            put(out, "match_onnx", f"rgb-{pick}-{budget}.png", bytes([pick, budget]) + png(96, 128, 2))
        put(out, "match_onnx", f"gray-{pick}.png", bytes([pick, 3]) + png(64, 64, 0))


if __name__ == "__main__":
    main(sys.argv[1])
