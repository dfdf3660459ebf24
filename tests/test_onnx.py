"""ONNX export (``Policy.export_onnx``, ``tsd.export_onnx``): every shipped model, run by
onnxruntime on observations of real episodes, gives the Q-values and the greedy actions of
``tsd.Policy``; the file's metadata describes the observation, the actions and the training.

Tolerance: ``|ΔQ| ≤ 1e-5`` absolute (the shipped models' |Q| reach 1-3 on these observations,
so this is also at most 1e-5 relative to their scale; measured: below 1e-6); the greedy action
must agree on every observation.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tsd
from conftest import MODELS, linear_model

ort = pytest.importorskip(
    "onnxruntime", reason="onnxruntime is not installed (pip install 'tsd[onnx]')"
)

SHIPPED = sorted(MODELS.glob("*.safetensors"))
#: Observations compared per model.
N_OBS = 10_000
#: Largest accepted |Q_onnx - Q_tsd| (absolute).
ATOL = 1e-5
#: Share of random actions while the observations are gathered (the rest: the policy's own).
EPSILON = 0.3


def session(path: Path) -> Any:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])


def gather_observations(policy: tsd.Policy, n: int, seed: int) -> np.ndarray:
    """``n`` observations of episodes in the model's own SLE (its size, its environment
    configuration, its regime), driven by the policy with ``EPSILON`` random actions."""
    cfg = json.loads(policy.env_config)
    venv = tsd.PushBoxVectorEnv(32, sle_size=policy.sle_size, config=cfg)
    rng = np.random.default_rng(seed)
    obs, _ = venv.reset(seed=seed)
    chunks = [obs]
    total = len(obs)
    while total < n:
        greedy = np.asarray(policy.act(obs))
        random = rng.integers(0, policy.n_actions, size=len(greedy))
        actions = np.where(rng.random(len(greedy)) < EPSILON, random, greedy)
        obs, _, _, _, _ = venv.step(actions)
        chunks.append(obs)
        total += len(obs)
    venv.close()
    return np.concatenate(chunks)[:n].astype(np.float32)


def test_models_are_shipped() -> None:
    assert SHIPPED, f"no models/*.safetensors in {MODELS}"


@pytest.mark.parametrize("model_path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_onnx_matches_the_policy_on_real_observations(model_path: Path, tmp_path: Path) -> None:
    policy = tsd.Policy.load(model_path)
    out = tmp_path / f"{model_path.stem}.onnx"
    policy.export_onnx(out)
    sess = session(out)
    (inp,) = sess.get_inputs()
    (outp,) = sess.get_outputs()
    assert inp.name == "obs" and inp.type == "tensor(float)"
    assert isinstance(inp.shape[0], str), "the batch dimension is dynamic"
    assert inp.shape[1] == policy.obs_dim
    assert outp.name == "q" and outp.shape[1] == policy.n_actions

    seed = sum(map(ord, model_path.stem))
    obs = gather_observations(policy, N_OBS, seed)
    assert obs.shape == (N_OBS, policy.obs_dim)
    assert np.isfinite(obs).all()

    q_onnx = sess.run(["q"], {"obs": obs})[0]
    assert q_onnx.shape == (N_OBS, policy.n_actions) and q_onnx.dtype == np.float32
    # The policy's one-observation path (plain f32 loops) for every row.
    q_tsd = np.stack([policy.q_values(row) for row in obs])
    dq = np.abs(q_onnx - q_tsd)
    worst = float(dq.max())
    scale = float(np.abs(q_tsd).max())
    print(
        f"{model_path.stem}: {N_OBS} observations, max |dQ| = {worst:.3g} "
        f"(max |Q| = {scale:.3g}, relative {worst / scale:.3g})"
    )
    at = int(dq.max(axis=1).argmax())
    assert worst <= ATOL, f"{model_path.stem}: max |dQ| = {worst} > {ATOL} at observation {at}"
    greedy_onnx = q_onnx.argmax(axis=1)
    greedy_rows = q_tsd.argmax(axis=1)
    greedy_batch = np.asarray(policy.act(obs))  # the batched (candle) path
    for name, other in (("q_values rows", greedy_rows), ("act(batch)", greedy_batch)):
        bad = np.flatnonzero(greedy_onnx != other)
        assert bad.size == 0, (
            f"{model_path.stem}: the greedy action differs from {name} on {bad.size} of "
            f"{N_OBS} observations (first {bad[:5].tolist()})"
        )
    # Any batch size, a single row included.
    for n in (1, 7):
        np.testing.assert_allclose(sess.run(["q"], {"obs": obs[:n]})[0], q_onnx[:n], atol=ATOL)


@pytest.mark.parametrize("model_path", SHIPPED[:1] + SHIPPED[-1:], ids=lambda p: p.stem)
def test_metadata_describes_the_observation_actions_and_training(
    model_path: Path, tmp_path: Path
) -> None:
    policy = tsd.Policy.load(model_path)
    meta = json.loads(policy.metadata)
    env_cfg = json.loads(policy.env_config)
    out = tmp_path / "m.onnx"
    tsd.export_onnx(model_path, out)
    props = session(out).get_modelmeta().custom_metadata_map
    for key in (
        "tsd.version",
        "tsd.obs_layout",
        "tsd.observation",
        "tsd.lidar",
        "tsd.actions",
        "tsd.control_period_s",
        "tsd.sle_size_m",
        "tsd.preset",
        "tsd.env_config",
    ):
        assert key in props, f"metadata lacks {key}"
    assert props["tsd.version"] == tsd.__version__
    assert props["tsd.obs_layout"] == policy.obs_layout
    assert float(props["tsd.sle_size_m"]) == policy.sle_size
    assert props["tsd.preset"] == meta["preset"]
    assert math.isclose(float(props["tsd.control_period_s"]), env_cfg["control_period_s"])

    observation = json.loads(props["tsd.observation"])
    assert [e["index"] for e in observation] == list(range(policy.obs_dim))
    n_rays = env_cfg["n_rays"]
    names = [e["name"] for e in observation]
    assert names[:n_rays] == [f"lidar_{i}" for i in range(n_rays)]
    assert names[n_rays:] == [
        "box_dist",
        "box_cos",
        "box_sin",
        "goal_dist",
        "goal_cos",
        "goal_sin",
        "yaw4_cos",
        "yaw4_sin",
    ]
    assert all(e["meaning"] for e in observation)

    lidar = json.loads(props["tsd.lidar"])
    assert lidar["n_beams"] == n_rays
    assert math.isclose(lidar["max_range_m"], env_cfg["lidar_range_m"], rel_tol=1e-6)
    np.testing.assert_allclose(
        lidar["angles_rad"], 2 * np.pi * np.arange(n_rays) / n_rays, atol=1e-6
    )

    actions = json.loads(props["tsd.actions"])
    assert [a["index"] for a in actions] == list(range(policy.n_actions))
    np.testing.assert_allclose(
        [(a["v_mps"], a["omega_radps"]) for a in actions], policy.actions, atol=1e-6
    )
    assert json.loads(props["tsd.env_config"])["n_rays"] == n_rays
    assert json.loads(props["tsd.model_meta"])["sizes"] == meta["sizes"]


def test_the_function_and_the_method_write_the_same_file(tmp_path: Path) -> None:
    path, w, b = linear_model(tmp_path / "lin.safetensors")
    a, c = tmp_path / "a.onnx", tmp_path / "c.onnx"
    tsd.Policy.load(path).export_onnx(a)
    tsd.export_onnx(str(path), c)
    assert a.read_bytes() == c.read_bytes()
    obs = np.random.default_rng(0).normal(size=(50, 32)).astype(np.float32)
    q = session(a).run(["q"], {"obs": obs})[0]
    np.testing.assert_allclose(q, obs.astype(np.float64) @ w + b, atol=1e-4)


def test_export_errors_are_clear(tmp_path: Path) -> None:
    policy = tsd.Policy.load(linear_model(tmp_path / "lin.safetensors")[0])
    with pytest.raises(FileNotFoundError):
        policy.export_onnx(tmp_path / "absent" / "m.onnx")
    with pytest.raises(tsd.ConfigError, match="must name a file"):
        policy.export_onnx(tmp_path)
    with pytest.raises(FileNotFoundError):
        tsd.export_onnx(tmp_path / "missing.safetensors", tmp_path / "m.onnx")
    assert not (tmp_path / "m.onnx").exists()


def test_the_file_passes_the_onnx_checker(tmp_path: Path) -> None:
    onnx = pytest.importorskip("onnx", reason="the onnx package is not installed")
    out = tmp_path / "m.onnx"
    tsd.export_onnx(SHIPPED[0] if SHIPPED else "sle6", out)
    model = onnx.load(str(out))
    onnx.checker.check_model(model, full_check=True)
    assert model.ir_version == 8
    assert [(o.domain, o.version) for o in model.opset_import] == [("", 13)]
    assert {n.op_type for n in model.graph.node} == {"Gemm", "Relu"}


def deploy_lidar(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    beams: np.ndarray,
    r_min: float,
    r_max: float,
    tol_rad: float,
) -> np.ndarray:
    """docs/deploy.md's resampling of a scan (laser frame = the robot's centre here): the
    minimum range within ``tol_rad`` of each model beam, no return as the maximum range."""
    a = angle_min + angle_increment * np.arange(len(ranges))
    ok = np.isfinite(ranges)
    rb, ab = ranges[ok], a[ok]
    out = np.full(len(beams), r_max)
    for i, th in enumerate(beams):
        d = np.abs((ab - th + np.pi) % (2 * np.pi) - np.pi)
        hits = rb[d <= tol_rad]
        if hits.size:
            out[i] = hits.min()
    return np.clip(out, r_min, r_max) / r_max


def deploy_tail(info: dict[str, Any], d_scale: float) -> list[float]:
    """docs/deploy.md's box, goal and yaw elements from the poses."""
    (rx, ry), ryaw = info["robot_pos"], info["robot_heading_rad"]
    (bx, by), byaw = info["box_pos"], info["box_yaw_rad"]
    gx, gy = info["goal"]

    def polar(vx: float, vy: float) -> list[float]:
        n = math.hypot(vx, vy)
        if n < 1e-9:
            return [n / d_scale, 1.0, 0.0]
        ux, uy = vx / n, vy / n
        c, s = math.cos(ryaw), math.sin(ryaw)
        return [n / d_scale, ux * c + uy * s, -ux * s + uy * c]

    psi4 = 4.0 * (byaw - ryaw)
    return polar(bx - rx, by - ry) + polar(gx - bx, gy - by) + [math.cos(psi4), math.sin(psi4)]


def test_the_deploy_recipe_rebuilds_the_observation() -> None:
    """The observation of docs/deploy.md, built from the poses and a dense 360-sample scan (a
    second environment with 360 beams set to the same state, as a LaserScan of 1 deg from the
    robot's centre), is the environment's."""
    policy = tsd.Policy.load(SHIPPED[0])
    # The empty SLE: the two environments share their walls (a building layout is drawn per
    # reset).
    cfg = {**json.loads(policy.env_config), "sle_regime": "empty"}
    env = tsd.PushEnv(sle_size=policy.sle_size, config=json.dumps(cfg))
    dense = tsd.PushEnv(sle_size=policy.sle_size, config=json.dumps({**cfg, "n_rays": 360}))
    beams = 2 * np.pi * np.arange(cfg["n_rays"]) / cfg["n_rays"]
    rng = np.random.default_rng(0)
    checked = skipped = 0
    obs = env.reset(7)
    for _ in range(300):
        info = env.info()
        try:
            dense.set_state(
                tuple(info["box_pos"]),
                info["box_yaw_rad"],
                tuple(info["robot_pos"]),
                info["robot_heading_rad"],
                tuple(info["goal"]),
            )
        except tsd.SimError:
            # The robot in contact with the box: set_state refuses overlapping placements.
            skipped += 1
        else:
            check_deploy_observation(dense, info, obs, cfg, beams)
            checked += 1
        action = policy.act(obs) if rng.random() > 0.3 else int(rng.integers(policy.n_actions))
        obs, _, terminated, truncated = env.step(action)
        if terminated or truncated:
            obs = env.reset(int(rng.integers(1 << 30)))
    assert checked >= 200, f"only {checked} states checked ({skipped} refused by set_state)"


def check_deploy_observation(
    dense: tsd.PushEnv,
    info: dict[str, Any],
    obs: np.ndarray,
    cfg: dict[str, Any],
    beams: np.ndarray,
) -> None:
    """The recipe's observation for the state of ``info`` (``dense`` set to it) is ``obs``."""
    r_min, r_max = cfg["lidar_min_range_m"], cfg["lidar_range_m"]
    scan = np.asarray(dense.lidar_ranges, dtype=np.float64)
    n = cfg["n_rays"]
    nearest = deploy_lidar(scan, 0.0, np.deg2rad(1.0), beams, r_min, r_max, np.deg2rad(0.5))
    window = deploy_lidar(scan, 0.0, np.deg2rad(1.0), beams, r_min, r_max, np.deg2rad(1.5))
    np.testing.assert_allclose(nearest, obs[:n], atol=1e-5)
    assert (window <= obs[:n] + 1e-6).all(), "the window minimum is never farther"
    np.testing.assert_allclose(deploy_tail(info, cfg["distance_scale_m"]), obs[n:], atol=1e-5)
