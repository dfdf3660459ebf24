"""Shared fixtures of the Python tests: model files written by hand (the safetensors layout
of ``tsd-dqn``'s models), and the path of the shipped models."""

from __future__ import annotations

import json
import struct
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tsd

REPO = Path(__file__).resolve().parent.parent
#: The release CLI the parity tests hold Python against (`cargo build --release -p tsd-cli`).
CLI = REPO / "target" / "release" / "tsd"
#: Report fields that differ from run to run.
TIMING_KEYS = {"wall_time_s"}
MODELS = REPO / "models"

#: The observation layout of the default environment configuration.
DEFAULT_LAYOUT = "lidar24/3.5m+box(d/10m,cos,sin)+goal_from_box(d/10m,cos,sin)+yaw4(cos,sin)"
PAPER_ACTIONS = [[0.3, 0.0], [0.3, 1.0], [0.3, -1.0], [0.0, 1.0], [0.0, -1.0]]


def write_model(
    path: Path,
    layers: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    obs_layout: str = DEFAULT_LAYOUT,
    actions: list[list[float]] | None = None,
    sle_size: float = 6.0,
    env_config: dict[str, Any] | None = None,
    meta_overrides: dict[str, Any] | None = None,
) -> Path:
    """Write a model file as ``tsd-dqn`` does: tensors ``layers.{i}.weight`` ``[in, out]`` and
    ``layers.{i}.bias`` (float32), the metadata JSON under ``__metadata__["tsd"]``."""
    actions = PAPER_ACTIONS if actions is None else actions
    sizes = [int(layers[0][0].shape[0])] + [int(w.shape[1]) for w, _ in layers]
    meta: dict[str, Any] = {
        "obs_layout": obs_layout,
        "obs_dim": sizes[0],
        "actions": actions,
        "sle_size_m": sle_size,
        "preset": "custom",
        "config": {},
        "seed": 0,
        "episodes": 0,
        "env_steps": 0,
        "eval_success_rate": None,
        "test_success_rate": None,
        "version": tsd.__version__,
        "env_config": env_config,
        "sizes": sizes,
    }
    meta.update(meta_overrides or {})
    header: dict[str, Any] = {"__metadata__": {"tsd": json.dumps(meta)}}
    blobs = []
    offset = 0
    for i, (w, b) in enumerate(layers):
        for name, t in ((f"layers.{i}.weight", w), (f"layers.{i}.bias", b)):
            data = np.ascontiguousarray(t, dtype="<f4").tobytes()
            header[name] = {
                "dtype": "F32",
                "shape": list(t.shape),
                "data_offsets": [offset, offset + len(data)],
            }
            blobs.append(data)
            offset += len(data)
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    path.write_bytes(struct.pack("<Q", len(text)) + text + b"".join(blobs))
    return path


def linear_model(
    path: Path, obs_dim: int = 32, n_actions: int = 5, seed: int = 0, **kw: Any
) -> tuple[Path, np.ndarray, np.ndarray]:
    """A one-layer model ``Q = obs @ W + b`` with random weights; returns ``(path, W, b)``."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(obs_dim, n_actions)).astype(np.float32)
    b = rng.normal(size=n_actions).astype(np.float32)
    return write_model(path, [(w, b)], **kw), w, b


@pytest.fixture
def linear_policy(tmp_path: Path) -> tuple[tsd.Policy, np.ndarray, np.ndarray]:
    """A loaded one-layer policy and its weights."""
    path, w, b = linear_model(tmp_path / "linear.safetensors")
    return tsd.Policy.load(path), w, b


def shipped_model(name: str) -> Path:
    """The path of a shipped model, or skip the test while it does not exist yet."""
    path = MODELS / f"{name}.safetensors"
    if not path.is_file():
        pytest.skip(f"{path} does not exist yet (train it with `tsd train`)")
    return path


def cli_eval(*args: str) -> dict[str, Any]:
    """``tsd eval --json ARGS`` (with ``--no-picture`` on a map), parsed; skips the test when
    the release CLI is not built."""
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    extra = ["--no-picture"] if "--map" in args else []
    out = subprocess.run(
        [str(CLI), "eval", "--json", *extra, *args],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    ).stdout
    return json.loads(out)


def assert_same_report(cli: dict[str, Any], py: dict[str, Any]) -> None:
    """The same keys, and the same values but for the timings."""
    assert set(cli) == set(py), (
        f"keys only in the CLI: {set(cli) - set(py)}, only in Python: {set(py) - set(cli)}"
    )
    for key in set(cli) - TIMING_KEYS:
        assert cli[key] == py[key], f"{key}: CLI {cli[key]!r}, Python {py[key]!r}"
