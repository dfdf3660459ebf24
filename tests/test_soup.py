"""``tsd.soup``: the weight average of models (``tsd soup``) from Python."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tsd
from conftest import linear_model


def test_a_soup_averages_the_weights_and_lists_its_members(tmp_path: Path) -> None:
    pa, wa, ba = linear_model(tmp_path / "a.safetensors", seed=1, meta_overrides={"seed": 1})
    pb, wb, bb = linear_model(tmp_path / "b.safetensors", seed=2, meta_overrides={"seed": 2})
    out = tmp_path / "soup.safetensors"
    soup = tsd.soup([pa, tsd.Policy.load(pb)], out)
    assert out.is_file()
    obs = np.random.default_rng(0).random((16, 32), dtype=np.float32)
    want = obs @ ((wa + wb) / 2) + (ba + bb) / 2
    got = np.stack([soup.q_values(o) for o in obs])
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    meta = json.loads(tsd.Policy.load(out).metadata)
    assert [m["seed"] for m in meta["soup_of"]] == [1, 2]


def test_a_soup_of_different_models_is_refused(tmp_path: Path) -> None:
    pa, _, _ = linear_model(tmp_path / "a.safetensors", seed=1)
    pb, _, _ = linear_model(tmp_path / "b.safetensors", obs_dim=16, seed=2)
    with pytest.raises(tsd.ModelError, match="sizes|obs_dim"):
        tsd.soup([pa, pb], tmp_path / "soup.safetensors")
    with pytest.raises(tsd.ConfigError, match="at least two"):
        tsd.soup([pa], tmp_path / "soup.safetensors")
    assert not (tmp_path / "soup.safetensors").exists()


def test_a_soup_is_not_written_over_one_of_its_members(tmp_path: Path) -> None:
    pa, _, _ = linear_model(tmp_path / "a.safetensors", seed=1)
    pb, _, _ = linear_model(tmp_path / "b.safetensors", seed=2)
    before = Path(pb).read_bytes()
    (tmp_path / "sub").mkdir()
    # the member given as a path, and as a policy loaded from that file
    for member in (pb, tsd.Policy.load(pb)):
        with pytest.raises(tsd.ConfigError, match="is the member"):
            tsd.soup([pa, member], tmp_path / "sub" / ".." / "b.safetensors")
    assert Path(pb).read_bytes() == before


def test_an_interpolation_weighs_the_fine_tune_against_its_base(tmp_path: Path) -> None:
    pa, wa, ba = linear_model(tmp_path / "a.safetensors", seed=1, meta_overrides={"seed": 1})
    pb, wb, bb = linear_model(tmp_path / "b.safetensors", seed=2, meta_overrides={"seed": 2})
    out = tmp_path / "wise.safetensors"
    wise = tsd.interpolate(pa, tsd.Policy.load(pb), 0.25, out)
    obs = np.random.default_rng(0).random((16, 32), dtype=np.float32)
    want = obs @ (0.25 * wb + 0.75 * wa) + (0.25 * bb + 0.75 * ba)
    got = np.stack([wise.q_values(o) for o in obs])
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    meta = json.loads(tsd.Policy.load(out).metadata)
    of = meta["interpolation_of"]
    assert (of["alpha"], of["base"]["seed"], of["fine_tune"]["seed"]) == (0.25, 1, 2)
    assert meta["seed"] == 2 and meta["eval_success_rate"] is None


def test_an_interpolation_refuses_bad_input_and_writes_nothing(tmp_path: Path) -> None:
    pa, _, _ = linear_model(tmp_path / "a.safetensors", seed=1)
    pb, _, _ = linear_model(tmp_path / "b.safetensors", seed=2)
    narrow, _, _ = linear_model(tmp_path / "n.safetensors", obs_dim=16, seed=3)
    out = tmp_path / "wise.safetensors"
    for alpha in (-0.5, 1.01, float("nan")):
        with pytest.raises(tsd.ConfigError, match="alpha"):
            tsd.interpolate(pa, pb, alpha, out)
    with pytest.raises(tsd.ModelError, match="obs_dim|sizes"):
        tsd.interpolate(narrow, pb, 0.5, out)
    assert not out.exists()
    before = Path(pb).read_bytes()
    with pytest.raises(tsd.ConfigError, match="itself"):
        tsd.interpolate(pa, pb, 0.5, pb)
    assert Path(pb).read_bytes() == before
