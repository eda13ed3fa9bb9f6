"""The trainers' tests run in the training environment (scripts/setup-train.sh: torch, onnx,
onnxruntime, gymnasium and the ieve wheel), from the repository root, with python/train on the
path."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "python/train"))


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("XDG_RUNTIME_DIR", os.environ.get("XDG_RUNTIME_DIR", "/tmp"))
