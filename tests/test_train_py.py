"""``tsd.train``: a tiny run learns (beats a random policy), resumes from its run folder, stops
cleanly on Ctrl-C, refuses bad input with Python exceptions, and gives the CLI's report for the
same seed and configuration."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tsd

ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "target" / "release" / "tsd"

#: A toy-sized run: the `fast` recipe with a small network and frequent updates. Measured with
#: this very configuration, 100k steps (7.5–9.6 s on two cores), run seeds 0–4, greedy on
#: the SLE seeds 5000–5019 of the test: success 0.2–0.85 (mean return 1.70–3.61), against 0/20
#: successes (mean return −0.26) for uniform random actions.
TINY: dict[str, Any] = {
    "hidden": [64, 64],
    "learning_starts": 1000,
    "train_frequency": 1,
    "batch_size": 64,
    "target_network_frequency": 100,
    "exploration_fraction": 0.5,
    "learning_rate": 0.001,
    "eval_every_episodes": 200,
    "eval_episodes": 10,
    "test_episodes": 20,
    "checkpoint_every_episodes": 0,
}
TINY_STEPS = 100_000
RUN_FILES = ("config.toml", "metrics.jsonl", "checkpoint.safetensors", "model.safetensors")


def rollouts(policy: tsd.Policy | None, seeds: range, rng_seed: int = 0) -> tuple[float, float]:
    """(mean return, success rate) of `policy` (None: uniform random actions) in the 6 m SLE."""
    env = tsd.PushBoxEnv(sle_size=6.0)
    rng = np.random.default_rng(rng_seed)
    returns, successes = [], 0
    for s in seeds:
        obs, _ = env.reset(seed=s)
        done, total = False, 0.0
        info: dict[str, Any] = {}
        while not done:
            a = int(rng.integers(env.action_space.n)) if policy is None else int(policy.act(obs))
            obs, r, term, trunc, info = env.step(a)
            total += float(r)
            done = term or trunc
        returns.append(total)
        successes += bool(info.get("is_success"))
    return float(np.mean(returns)), successes / len(seeds)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[tsd.Policy, tsd.TrainReport, Path]:
    out = tmp_path_factory.mktemp("tiny") / "run"
    policy, report = tsd.train(
        6.0, "fast", TINY, seed=0, total_timesteps=TINY_STEPS, out=out, progress=False
    )
    return policy, report, out


def test_tiny_run_beats_a_random_policy(tiny_run: tuple[tsd.Policy, tsd.TrainReport, Path]) -> None:
    policy, report, out = tiny_run
    assert report.stop_reason in ("budget", "solved")
    assert report.env_steps >= TINY_STEPS or report.stop_reason == "solved"
    assert report.test is not None and report.test.episodes == 20
    assert [e.kind for e in report.evals][-1] == "test"
    for f in RUN_FILES + ("summary.json",):
        assert (out / f).is_file(), f"{f} is missing from the run folder"
    assert report.model_path == out / "model.safetensors"
    seeds = range(5000, 5020)
    trained = rollouts(policy, seeds)
    random = rollouts(None, seeds)
    assert trained[1] >= 0.15 and trained[1] > random[1], (trained, random)
    assert trained[0] > random[0] + 1.0, (trained, random)
    # The returned policy is the saved model.
    saved = tsd.Policy.load(out / "model.safetensors")
    obs, _ = tsd.PushBoxEnv(sle_size=6.0).reset(seed=1)
    assert np.array_equal(saved.q_values(obs), policy.q_values(obs))
    meta = json.loads(policy.metadata)
    assert meta["env_steps"] == report.env_steps and meta["config"]["hidden"] == [64, 64]
    # Where the time went: every part measured, none negative, together at most the wall time.
    t = report.timings
    parts = (
        "env_step_s",
        "act_s",
        "replay_push_s",
        "replay_sample_s",
        "update_s",
        "eval_s",
        "checkpoint_s",
        "other_s",
    )
    assert set(parts) <= set(t) and all(t[k] >= 0.0 for k in parts), t
    assert t["env_step_s"] > 0 and t["update_s"] > 0 and t["eval_s"] > 0, t
    # Overlapped rounds (async_actor) count the actor's and the learner's parts once.
    serial = sum(t[k] for k in parts) - t["actor_busy_s"] - t["learner_busy_s"] + t["overlapped_s"]
    assert serial == pytest.approx(t["wall_s"], rel=1e-6), t
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert lines[-1]["type"] == "timings" and lines[-1]["env_steps"] == report.env_steps
    assert json.loads((out / "summary.json").read_text())["timings"]["wall_s"] == t["wall_s"]


def test_policy_pickles(tiny_run: tuple[tsd.Policy, tsd.TrainReport, Path]) -> None:
    policy = tiny_run[0]
    clone = pickle.loads(pickle.dumps(policy))
    obs = np.random.default_rng(0).normal(size=(8, policy.obs_dim)).astype(np.float32)
    assert np.array_equal(clone.act(obs), policy.act(obs))
    assert np.array_equal(clone.q_values(obs[0]), policy.q_values(obs[0]))
    assert clone.path == policy.path
    # serde_json (without its `float_roundtrip` feature) may parse a float of the metadata to a
    # neighbouring double, as `Policy.load` does: the metadata agree up to that.
    assert _close(json.loads(clone.metadata), json.loads(policy.metadata))


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=False))
    if isinstance(a, float) or isinstance(b, float):
        return bool(np.isclose(a, b, rtol=1e-12, atol=0.0))
    return bool(a == b)


def test_resume_continues_the_counters(
    tiny_run: tuple[tsd.Policy, tsd.TrainReport, Path], tmp_path: Path
) -> None:
    _, first, out = tiny_run
    lines_before = (out / "metrics.jsonl").read_text().count("\n")
    # A run with a summary.json and a checkpoint is refused without resume=True.
    with pytest.raises(FileExistsError, match="resume=True"):
        tsd.train(6.0, "fast", TINY, seed=0, total_timesteps=TINY_STEPS, out=out, progress=False)
    _, second = tsd.train(
        6.0,
        "fast",
        TINY,
        seed=0,
        total_timesteps=TINY_STEPS + 5000,
        out=out,
        resume=True,
        progress=False,
    )
    assert second.env_steps >= TINY_STEPS + 5000
    assert second.episodes > first.episodes
    assert second.gradient_steps > first.gradient_steps
    # The earlier evaluations are kept; the metrics file is appended to.
    evals_before = [e for e in first.evals if e.kind == "eval"]
    assert second.evals[: len(evals_before)] == evals_before
    assert (out / "metrics.jsonl").read_text().count("\n") > lines_before
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.train(8.0, "fast", TINY, out=out, resume=True, progress=False)


@pytest.fixture
def default_sigint() -> Iterator[None]:
    """Python's own SIGINT handler (KeyboardInterrupt) for the test: another library in the
    process (Ray Tune's `Tuner.fit`, tests/test_ray.py) may have installed its own."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.usefixtures("default_sigint")
def test_ctrl_c_stops_with_a_checkpoint_and_resumes(tmp_path: Path) -> None:
    """SIGINT from another thread (as Ctrl-C): the hooks' `check_signals` turns it into the
    trainer's stop flag; the call returns with stop reason `interrupted`."""
    out = tmp_path / "run"
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        _, report = tsd.train(
            6.0, "fast", TINY, seed=1, total_timesteps=400_000, out=out, progress=False
        )
    finally:
        timer.cancel()
    assert report.stop_reason == "interrupted"
    assert report.test is None and 0 < report.env_steps < 400_000
    assert (out / "checkpoint.safetensors").is_file() and (out / "model.safetensors").is_file()
    assert json.loads((out / "summary.json").read_text())["stop_reason"] == "interrupted"
    _, resumed = tsd.train(
        6.0,
        "fast",
        TINY,
        seed=1,
        total_timesteps=report.env_steps + 2000,
        out=out,
        resume=True,
        progress=False,
    )
    assert resumed.stop_reason == "budget" and resumed.env_steps >= report.env_steps + 2000


@pytest.mark.usefixtures("default_sigint")
def test_callback_gets_progress_and_can_interrupt(tmp_path: Path) -> None:
    events: list[dict[str, Any]] = []

    def callback(event: dict[str, Any]) -> None:
        events.append(event)
        if event["type"] == "episode" and event["episodes"] >= 30:
            signal.raise_signal(signal.SIGINT)

    _, report = tsd.train(
        6.0,
        "fast",
        {**TINY, "eval_every_episodes": 10},
        seed=2,
        total_timesteps=1_000_000,
        out=tmp_path / "run",
        progress=callback,
    )
    assert report.stop_reason == "interrupted"
    assert (tmp_path / "run" / "checkpoint.safetensors").is_file()
    episodes = [e for e in events if e["type"] == "episode"]
    evals = [e for e in events if e["type"] == "eval"]
    assert [e["episodes"] for e in episodes][:3] == [1, 2, 3]
    for key in ("env_steps", "gradient_steps", "epsilon", "recent_success", "loss", "steps_per_s"):
        assert key in episodes[-1]
    assert evals and evals[0]["kind"] == "eval" and "success_rate" in evals[0]["result"]
    # Nothing is called once the run is stopping.
    assert episodes[-1]["episodes"] == 30


def test_callback_exception_is_raised_after_the_checkpoint(tmp_path: Path) -> None:
    def callback(event: dict[str, Any]) -> None:
        if event["type"] == "episode" and event["episodes"] == 5:
            raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here"):
        tsd.train(
            6.0,
            "fast",
            TINY,
            seed=3,
            total_timesteps=1_000_000,
            out=tmp_path / "r",
            progress=callback,
        )
    assert (tmp_path / "r" / "checkpoint.safetensors").is_file()


def test_gil_is_released_while_training() -> None:
    ticks = 0
    stop = threading.Event()

    def count() -> None:
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.monotonic()
    tsd.train(6.0, "fast", {**TINY, "test_episodes": 0}, total_timesteps=20_000, progress=False)
    wall = time.monotonic() - t0
    stop.set()
    t.join()
    # The counter ticks about every millisecond when it can run; with the GIL held by the
    # trainer it would barely run at all.
    assert ticks >= 20 * wall, (ticks, wall)


def test_text_progress_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    tsd.train(6.0, "fast", {**TINY, "test_episodes": 2}, total_timesteps=3000)
    err = capsys.readouterr().err
    assert "ep " in err and "steps/s" in err and "test round 0" in err


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"sle_size": 2.0}, tsd.ConfigError, "sle_size"),
        ({"sle_size": float("nan")}, tsd.ConfigError, "sle_size"),
        ({"preset": "slow"}, tsd.ConfigError, "preset"),
        ({"config": {"no_such_key": 1}}, tsd.ConfigError, "no_such_key"),
        ({"config": {"hidden": []}}, tsd.ConfigError, "hidden"),
        ({"config": "learning_rate = "}, tsd.ConfigError, "config"),
        ({"config": "missing.toml"}, FileNotFoundError, "missing.toml"),
        ({"config": 3}, tsd.ConfigError, "config"),
        ({"sle_regime": "forest"}, tsd.ConfigError, "sle_regime"),
        ({"resume": True}, tsd.ConfigError, "resume=True needs out"),
        ({"progress": 3}, tsd.ConfigError, "callback"),
        ({"init_model": "no_such_model"}, FileNotFoundError, "no_such_model"),
        ({"seed": -1}, OverflowError, "negative"),
        ({"lidar_sector_samples": 0}, tsd.ConfigError, "lidar_sector_samples"),
        ({"reward_turn_in_place": float("nan")}, tsd.ConfigError, "reward_turn_in_place"),
        ({"reward_box_align": float("inf")}, tsd.ConfigError, "reward_box_align"),
        ({"substeps": 0}, tsd.ConfigError, "substeps"),
        ({"substeps": 101}, tsd.ConfigError, "substeps"),
    ],
)
def test_bad_input_is_a_python_exception(kwargs: dict[str, Any], exc: type, match: str) -> None:
    args: dict[str, Any] = {"sle_size": 6.0, "total_timesteps": 100, "progress": False}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        tsd.train(**args)


def test_resume_without_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        tsd.train(6.0, out=tmp_path, resume=True, progress=False)


def test_toml_config_equals_the_dict(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("hidden = [64, 64]\nlearning_rate = 0.001\nmax_grad_norm = 5.0\n")
    a = tsd.train_config("fast", path)
    b = tsd.train_config("fast", path.read_text())
    c = tsd.train_config("fast", {"hidden": [64, 64], "learning_rate": 0.001, "max_grad_norm": 5})
    assert a == b == c and a["preset"] == "fast" and a["num_envs"] == 16


#: A toy-sized fine-tuning of the shipped 6 m model (its network, the `buildings` preset).
TINY_FT: dict[str, Any] = {
    "num_envs": 2,
    "learning_starts": 100,
    "batch_size": 32,
    "buffer_size": 2000,
    "max_episode_steps": 50,
    "eval_every_episodes": 5,
    "eval_episodes": 1,
    "test_episodes": 1,
}


def test_the_sle_side_comes_from_the_init_model_and_from_the_resumed_run(tmp_path: Path) -> None:
    """`tsd.train(preset="buildings", init_model="sle12")` once needed `sle_size` as well."""
    out = tmp_path / "run"
    policy, first = tsd.train(
        preset="buildings",
        init_model="sle6",
        config=TINY_FT,
        seed=1,
        total_timesteps=300,
        out=out,
        progress=False,
    )
    assert json.loads(policy.metadata)["sle_size_m"] == 6.0
    config = (out / "config.toml").read_text()
    assert "sle_size_m = 6.0" in config and 'init_model = "sle6"' in config, config
    _, resumed = tsd.train(
        preset="buildings",
        config=TINY_FT,
        seed=1,
        total_timesteps=600,
        out=out,
        resume=True,
        progress=False,
    )
    assert resumed.env_steps >= 600 and resumed.episodes > first.episodes


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            {"sle_size": 8.0, "init_model": "sle6"},
            "sle_size 8 does not match init_model sle6, trained in an SLE of 6 m",
        ),
        (
            {"sle_size": 6.0, "init_model": "sle6", "config": {"hidden": [8]}},
            "hidden.*initial model",
        ),
        ({"sle_size": 6.0, "config": {"batch_size": -3}}, "`batch_size` = -3"),
        ({"sle_size": 6.0, "config": {"learning_rate": float("nan")}}, "`learning_rate` = nan"),
        ({}, "sle_size is needed"),
    ],
)
def test_a_refused_run_leaves_no_folder(tmp_path: Path, kwargs: dict[str, Any], match: str) -> None:
    out = tmp_path / "run"
    with pytest.raises(tsd.ConfigError, match=match):
        tsd.train(out=out, total_timesteps=100, progress=False, **kwargs)
    assert not out.exists(), "a refused run left its folder behind"


@pytest.mark.parametrize(
    "config, match",
    [
        ({"batch_size": -3}, r"`batch_size` = -3: expected a non-negative integer"),
        ({"learning_rate": float("nan")}, r"`learning_rate` = nan: must be a finite number"),
        ({"max_grad_norm": float("inf")}, r"`max_grad_norm` = inf: must be a finite number"),
        ({"learning_rate": "fast"}, r'`learning_rate` = "fast": expected a number'),
        ({"hidden": [64, -1]}, r"`hidden` = \[64,-1\]: expected a non-negative integer"),
        ({"hidden": 64}, r"`hidden` = 64: expected a list"),
        ({"double_dqn": None}, r"`double_dqn` = null: expected true or false"),
        ({"buffer_size": 2**70}, r"`buffer_size` = 1180591620717411303424: an integer out"),
        ({"hidden": [64, object()]}, r"`hidden` = <object object at .*>: expected a number"),
        ("batch_size = -3", r"`batch_size` = -3: expected a non-negative integer"),
        ("learning_rate = nan", r"`learning_rate` = NaN: must be a finite number"),
        ("learning_rate = ", r"<string>: not a valid TOML configuration: line 1"),
    ],
)
def test_a_value_of_the_wrong_type_names_its_field_and_type(config: Any, match: str) -> None:
    """Range errors named their field; type errors gave serde's words about `config`."""
    with pytest.raises(tsd.ConfigError, match=match):
        tsd.train_config("fast", config)


def test_a_toml_file_of_the_wrong_type_names_its_field(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("hidden = [64, 64]\nbatch_size = 2.5\n")
    with pytest.raises(
        tsd.ConfigError, match=r"`batch_size` = 2.5: expected a non-negative integer"
    ):
        tsd.train_config("fast", path)


def test_numpy_numbers_are_settings() -> None:
    cfg = tsd.train_config(
        "fast",
        {"batch_size": np.int64(64), "learning_rate": np.float32(1e-3), "hidden": (np.int32(8), 8)},
    )
    assert cfg["batch_size"] == 64 and cfg["hidden"] == [8, 8]
    assert cfg["learning_rate"] == pytest.approx(1e-3)


# --- the CLI gives the same report -----------------------------------------------------------

PARITY = {**TINY, "eval_every_episodes": 40, "eval_episodes": 10, "test_episodes": 10}


def test_report_matches_the_cli(tmp_path: Path) -> None:
    """Same seed and configuration (a TOML file for both), same machine and thread count (the
    rayon default of both processes): the same counters, evaluations and weights."""
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    cfg = tmp_path / "tiny.toml"
    lines = []
    for k, v in PARITY.items():
        lines.append(f"{k} = {json.dumps(v)}")
    cfg.write_text("\n".join(lines) + "\n")
    steps = 30_000
    cli_out, py_out = tmp_path / "cli", tmp_path / "py"
    # The CLI inherits this process's environment, RAYON_NUM_THREADS included: the same
    # thread count on both sides (rayon's default, one per core, when it is unset).
    subprocess.run(
        [
            str(CLI),
            "train",
            "--sle-size",
            "6",
            "--config",
            str(cfg),
            "--seed",
            "7",
            "--total-timesteps",
            str(steps),
            "--out",
            str(cli_out),
            "--quiet",
        ],
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    _, report = tsd.train(
        6.0, "fast", cfg, seed=7, total_timesteps=steps, out=py_out, progress=False
    )
    cli = json.loads((cli_out / "summary.json").read_text())
    py = json.loads((py_out / "summary.json").read_text())
    for key in ("stop_reason", "episodes", "env_steps", "gradient_steps", "final_eval", "test"):
        assert cli[key] == py[key], f"{key}: CLI {cli[key]!r}, Python {py[key]!r}"
    assert report.episodes == cli["episodes"] and report.env_steps == cli["env_steps"]
    assert (
        report.gradient_steps == cli["gradient_steps"] and report.stop_reason == cli["stop_reason"]
    )

    def evals(folder: Path) -> list[dict[str, Any]]:
        rows = [json.loads(x) for x in (folder / "metrics.jsonl").read_text().splitlines()]
        return [r for r in rows if r["type"] == "eval"]

    cli_evals = evals(cli_out)
    assert cli_evals == evals(py_out) and len(cli_evals) >= 2
    assert [
        {
            "kind": e.kind,
            "round": e.round,
            "episodes": e.episodes,
            "env_steps": e.env_steps,
            "gradient_steps": e.gradient_steps,
            "result": e.result.__dict__,
            "type": "eval",
        }
        for e in report.evals
    ] == cli_evals
    assert (cli_out / "config.toml").read_text() == (py_out / "config.toml").read_text()
    assert (cli_out / "model.safetensors").read_bytes() == (
        py_out / "model.safetensors"
    ).read_bytes()


def test_the_env_options_reach_the_model_alike_from_python_and_the_cli(tmp_path: Path) -> None:
    """`lidar_sector_samples=` / `--lidar-sector-samples`, `reward_turn_in_place=` /
    `--reward-turn-in-place`, `reward_box_align=` / `--reward-box-align` and `substeps=` /
    `--substeps`: the same environment in both models' metadata, and a reward that differs
    from the paper's only on in-place turns."""
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    cli_out, py_out = tmp_path / "cli", tmp_path / "py"
    subprocess.run(
        [str(CLI), "train", "--sle-size", "6", "--total-timesteps", "300", "--seed", "1",
         "--lidar-sector-samples", "15", "--reward-turn-in-place", "-0.03", "--substeps", "4",
         "--reward-box-align", "0.5",
         "--out", str(cli_out), "--quiet"],
        check=True, capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    policy, _ = tsd.train(
        6.0,
        total_timesteps=300,
        seed=1,
        out=py_out,
        progress=False,
        lidar_sector_samples=15,
        reward_turn_in_place=-0.03,
        reward_box_align=0.5,
        substeps=4,
    )
    py_env = json.loads(policy.env_config)
    cli_env = json.loads(tsd.Policy.load(cli_out / "model.safetensors").env_config)
    assert py_env == cli_env
    assert py_env["lidar_sector_samples"] == 15
    assert py_env["reward_turn_in_place"] == pytest.approx(-0.03)
    assert py_env["substeps"] == 4
    assert py_env["reward_box_align"] == pytest.approx(0.5)
    # The option's env against the paper's, from one state: only turning in place differs.
    for action, extra in ((0, 0.0), (3, -0.03), (4, -0.03)):
        rewards = []
        for cfg in ({}, {"reward_turn_in_place": -0.03}):
            env = tsd.PushBoxEnv(sle_size=6.0, config=cfg)
            env.reset(seed=3)
            rewards.append(env.step(action)[1])
        assert rewards[1] - rewards[0] == pytest.approx(extra, abs=1e-6), action
