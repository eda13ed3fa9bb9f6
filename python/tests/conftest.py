"""What the Python package's tests share: the repository root as working folder (the smoke
episodes name their scenes relative to it) and the ``ieve`` binary the Rust tests built."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMOKE = "scenes/smoke/episodes/smoke"


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("XDG_RUNTIME_DIR", os.environ.get("XDG_RUNTIME_DIR", "/tmp"))


@pytest.fixture
def ieve_bin() -> Path:
    """``target/release/ieve`` (built by the README's test command before pytest runs)."""
    path = Path(os.environ.get("IEVE_BIN", ROOT / "target/release/ieve"))
    assert path.is_file(), f"{path}: build it with `cargo build --release` (or set IEVE_BIN)"
    return path
