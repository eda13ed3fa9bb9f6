"""The segmentation dataset and the segmenter's trainer, on the smoke episodes: the dataset's
images agree with its index, a short training exports an ONNX file that computes what the
network does at any frame size, and the same seed trains the same weights."""

import json

import numpy as np
import onnxruntime
import pytest
import torch
from PIL import Image

import seg_data
import seg_train


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    import os
    from pathlib import Path

    os.chdir(Path(__file__).resolve().parents[3])
    out = tmp_path_factory.mktemp("seg") / "data"
    args = seg_data.parse(["--episodes", "scenes/smoke/episodes/smoke", "--episodes-limit", "2",
                           "--steps", "12", "--every", "4", "--out", str(out)])
    spec = seg_data.generate(args)
    assert spec["frames"] == 6 and spec["episodes_used"] == 2
    return out


def test_the_dataset_images_agree_with_the_index(dataset):
    rows = [json.loads(line) for line in (dataset / "index.jsonl").read_text().splitlines()]
    assert len(rows) == 6
    seen = 0
    for row in rows:
        rgb = np.asarray(Image.open(dataset / row["image"]))
        sem = np.asarray(Image.open(dataset / row["semantic"]))
        inst = np.asarray(Image.open(dataset / row["instance"]))
        assert rgb.shape == (640, 480, 3) and sem.shape == inst.shape == (640, 480)
        assert sem.dtype == np.uint8 and inst.dtype == np.uint16 and sem.max() <= 6
        # Every goal-category pixel belongs to an instance; the index lists them with their
        # pixel counts.
        assert np.all(inst[sem > 0] > 0)
        for i in row["instances"]:
            mask = inst == i["id"]
            assert mask.sum() == i["pixels"] and np.all(sem[mask] == i["category"])
            assert 0.1 < i["depth_m"] < 20.0, i  # the instance's mean depth, metres
        assert sum(i["pixels"] for i in row["instances"]) == int((sem > 0).sum())
        seen += len(row["instances"])
    assert seen > 0, "no goal-category object in view in any frame"
    goals = [json.loads(line) for line in (dataset / "goals.jsonl").read_text().splitlines()]
    assert len(goals) == 2
    assert np.asarray(Image.open(dataset / goals[0]["image"])).shape == (512, 512, 3)


def train(dataset, out):
    argv = ["--train", str(dataset), "--val", str(dataset), "--epochs", "1", "--batch", "3",
            "--threads", "1", "--precision", "f32", "--out", str(out)]
    assert seg_train.main(argv) == 0
    return out


def test_the_export_computes_what_the_network_does(dataset, tmp_path):
    out = train(dataset, tmp_path / "a")
    for name in ("segmenter.onnx", "class-map.json", "agent.json", "model.pt", "curve.json",
                 "curve.png", "train.json"):
        assert (out / name).stat().st_size > 0, name
    config = json.loads((out / "agent.json").read_text())
    assert config["perception"] == "onnx"
    assert config["onnx"]["outputs"]["kind"] == "semantic"
    classes = json.loads((out / "class-map.json").read_text())["classes"]
    assert classes == {"1": "chair", "2": "couch", "3": "plant", "4": "bed", "5": "toilet",
                       "6": "tv"}
    net = seg_train.network()
    state = torch.load(out / "model.pt")
    # The file stores the weights as float16: compare with the network at those weights.
    net.load_state_dict({k: v.half().float() if v.is_floating_point() else v
                         for k, v in state.items()})
    model = seg_train.Exported(net).eval()
    session = onnxruntime.InferenceSession(str(out / "segmenter.onnx"))
    rng = np.random.default_rng(0)
    for h, w in ((640, 480), (512, 512)):
        image = rng.random((1, 3, h, w), dtype=np.float32)
        (probs,) = session.run(["probs"], {"image": image})
        with torch.no_grad():
            expected = model(torch.from_numpy(image)).numpy()
        assert probs.shape == (1, 7, h, w)
        np.testing.assert_allclose(probs.sum(1), 1.0, atol=1e-5)
        np.testing.assert_allclose(probs, expected, atol=2e-4)


def test_the_same_seed_trains_the_same_weights(dataset, tmp_path):
    a = torch.load(train(dataset, tmp_path / "a") / "model.pt")
    b = torch.load(train(dataset, tmp_path / "b") / "model.pt")
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_half_size_is_the_block_mean():
    rgb = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    half = seg_train.half(rgb)
    assert half.shape == (2, 3, 3)
    block = [int(rgb[r, c, 0]) for r in (0, 1) for c in (0, 1)]
    assert half[0, 0, 0] == int(np.floor(sum(block) / 4 + 0.5))
    # What the exported model's bilinear resize by 0.5 computes.
    x = torch.from_numpy(rgb.astype(np.float32)).permute(2, 0, 1)[None]
    resized = torch.nn.functional.interpolate(x, scale_factor=0.5, mode="bilinear",
                                              align_corners=False)
    assert np.allclose(resized[0].permute(1, 2, 0).numpy(), half, atol=0.5)
