"""``tsd.ray`` on a real local Ray (two CPUs): a two-trial Tune sweep of very short native runs
reports its metrics and checkpoints its models; evaluation cells as Ray tasks equal the local
``tsd.evaluate`` results exactly."""

from __future__ import annotations

import json
import pickle
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import tsd

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'tsd[ray]')")
pytest.importorskip("ray.tune", reason="Ray Tune is not installed (pip install 'tsd[ray]')")

import tsd.ray as tsd_ray  # noqa: E402

#: Very short runs: a small network, 4 environments, 4000 steps, an evaluation every 10 episodes.
SHORT: dict[str, Any] = {
    "hidden": [32, 32],
    "num_envs": 4,
    "learning_starts": 500,
    "train_frequency": 1,
    "batch_size": 32,
    "eval_every_episodes": 10,
    "eval_episodes": 4,
    "test_episodes": 4,
    "max_episode_steps": 200,
}


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        configure_logging=False,
        ignore_reinit_error=True,
    )
    try:
        yield
    finally:
        ray.shutdown()


def test_import_tsd_does_not_import_ray() -> None:
    import subprocess
    import sys

    code = "import sys, tsd; print('ray' in sys.modules, 'tsd.ray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_tune_sweep_reports_metrics_and_keeps_the_models(local_ray: None, tmp_path: Path) -> None:
    results = tsd_ray.tune_sweep(
        sle_sizes=[6.0],
        seeds=[0, 1],
        configs=[SHORT],
        total_timesteps=4000,
        num_cpus=1,
        storage_path=str(tmp_path / "ray_results"),
        name="tiny",
    )
    assert len(results) == 2 and not results.errors
    seeds = set()
    for r in results:
        m = r.metrics
        assert m["kind"] == "final" and m["env_steps"] >= 4000 and m["episodes"] > 0
        assert 0.0 <= m["success_rate"] <= 1.0 and m["stop_reason"] in ("budget", "solved")
        assert m["test_success_rate"] is not None
        history = r.metrics_dataframe
        evals = history[history["kind"] == "eval"]
        assert len(evals) >= 1, "no evaluation was reported"
        assert r.checkpoint is not None
        with r.checkpoint.as_directory() as d:
            files = {p.name for p in Path(d).iterdir()}
            assert {"model.safetensors", "metrics.jsonl", "summary.json"} <= files
            summary = json.loads((Path(d) / "summary.json").read_text())
            assert summary["env_steps"] == m["env_steps"]
        seeds.add(r.config["seed"])
    assert seeds == {0, 1}
    policy, best = tsd_ray.best_policy(results)
    assert best.metrics["success_rate"] == max(r.metrics["success_rate"] for r in results)
    assert policy.obs_dim == 32 and json.loads(policy.metadata)["config"]["hidden"] == [32, 32]


def test_evaluate_remote_equals_local(local_ray: None, tmp_path: Path) -> None:
    policy = tsd.Policy.load("sle6")
    cells = tsd_ray.grid_cells(
        [tsd.load_map("corridor"), "simple_polygon"],
        sle_sizes=[6.0],
        max_subgoal_distances=[2.0, 3.0],
        trials=3,
        seed=5,
        model=policy,
    )
    assert len(cells) == 4
    remote = tsd_ray.evaluate_remote(cells, num_cpus=1)
    local = [tsd.evaluate(**c) for c in cells]
    # Everything but the wall time (a measurement, not a result) is equal.
    for r, loc in zip(remote, local, strict=True):
        assert r.pop("wall_time_s") > 0 and loc.pop("wall_time_s") > 0
    assert remote == local
    assert {r["map"] for r in remote} == {"corridor", "simple_polygon"}


def test_policies_maps_plans_and_envs_pickle() -> None:
    policy = tsd.Policy.load("sle6")
    assert pickle.loads(pickle.dumps(policy)).act([0.0] * policy.obs_dim) == policy.act(
        [0.0] * policy.obs_dim
    )
    m = tsd.load_map("corridor")
    assert pickle.loads(pickle.dumps(m)).name == m.name
    plan = tsd.decompose(m, sle_size=6.0, max_subgoal_distance=2.0)
    assert pickle.loads(pickle.dumps(plan)) == plan
    env = tsd.PushBoxEnv(sle_size=6.0)
    assert pickle.loads(pickle.dumps(env)).sle_size == 6.0
