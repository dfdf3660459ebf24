"""``tsd.train``: train a DQN in the standard learning environment from Python, as ``tsd train``.

The training itself is native (``tsd._tsd.train``, the trainer of ``tsd-dqn``) and runs with
the GIL released; this module adds the typed report and the progress display.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tsd import _tsd

__all__ = ["EvalRecord", "EvalResult", "TrainReport", "train", "train_config"]

train_config = _tsd.train_config


@dataclass(frozen=True)
class EvalResult:
    """The outcome of a batch of greedy episodes."""

    episodes: int
    successes: int
    success_rate: float
    mean_return: float
    mean_length: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EvalResult:
        return cls(
            episodes=int(d["episodes"]),
            successes=int(d["successes"]),
            success_rate=float(d["success_rate"]),
            mean_return=float(d["mean_return"]),
            mean_length=float(d["mean_length"]),
        )


@dataclass(frozen=True)
class EvalRecord:
    """One periodic evaluation (``kind == "eval"``) or the final test (``kind == "test"``), with
    the training counters at the time."""

    kind: str
    round: int
    episodes: int
    env_steps: int
    gradient_steps: int
    result: EvalResult

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EvalRecord:
        return cls(
            kind=str(d["kind"]),
            round=int(d["round"]),
            episodes=int(d["episodes"]),
            env_steps=int(d["env_steps"]),
            gradient_steps=int(d["gradient_steps"]),
            result=EvalResult.from_dict(d["result"]),
        )


@dataclass(frozen=True)
class TrainReport:
    """What a training run produced (the fields of the CLI's ``summary.json`` and more).

    ``stop_reason`` is ``"solved"`` (an evaluation reached ``success_threshold``), ``"budget"``
    (``total_timesteps`` or ``max_episodes`` spent) or ``"interrupted"`` (Ctrl-C, or a
    ``KeyboardInterrupt`` raised by the callback). Counters are those of the whole run (a
    resumed run continues them); ``wall_s`` is this call's wall time. ``evals`` holds every
    evaluation of the run (and of the runs it resumed), the final test last.
    """

    stop_reason: str
    episodes: int
    env_steps: int
    gradient_steps: int
    wall_s: float
    evals: list[EvalRecord]
    final_eval: EvalResult | None
    test: EvalResult | None
    config: dict[str, Any] = field(default_factory=dict)
    run_dir: Path | None = None
    model_path: Path | None = None
    #: Where the run's wall time went, in seconds (``env_step_s``, ``act_s``,
    #: ``replay_push_s``, ``replay_sample_s``, ``update_s``, ``eval_s``, ``checkpoint_s``,
    #: ``other_s``, ``wall_s``), as ``tsd train`` prints it.
    timings: dict[str, float] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainReport:
        return cls(
            stop_reason=str(d["stop_reason"]),
            episodes=int(d["episodes"]),
            env_steps=int(d["env_steps"]),
            gradient_steps=int(d["gradient_steps"]),
            wall_s=float(d["wall_s"]),
            evals=[EvalRecord.from_dict(e) for e in d.get("evals", [])],
            final_eval=EvalResult.from_dict(d["final_eval"]) if d.get("final_eval") else None,
            test=EvalResult.from_dict(d["test"]) if d.get("test") else None,
            config=dict(d.get("config") or {}),
            run_dir=Path(d["run_dir"]) if d.get("run_dir") else None,
            model_path=Path(d["model"]) if d.get("model") else None,
            timings={k: float(v) for k, v in (d.get("timings") or {}).items()},
        )


class _TextBar:
    """A one-line progress display on stderr: a bar in a terminal (redrawn at most ten times a
    second), else a log line every ten seconds (as ``tsd train --quiet``)."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.tty = sys.stderr.isatty()
        self.start = time.monotonic()
        self.last = 0.0
        self.period = 0.1 if self.tty else 10.0
        self.drawn = False

    def __call__(self, event: dict[str, Any]) -> None:
        if event.get("type") == "timings":
            return
        if event.get("type") == "eval":
            r = event["result"]
            self._line(
                f"{event['kind']} round {event['round']} after {event['episodes']} episodes / "
                f"{event['env_steps']} steps: {r['successes']}/{r['episodes']} successes "
                f"({r['success_rate']:.2f})"
            )
            return
        now = time.monotonic()
        if now - self.last < self.period:
            return
        self.last = now
        ev = event.get("last_eval_success")
        msg = (
            f"ep {event['episodes']} | steps {event['env_steps']} | ε {event['epsilon']:.3f} | "
            f"return {event['recent_return']:.3f} | succ {event['recent_success']:.2f} | "
            f"eval {'-' if ev is None else f'{ev:.2f}'} | {event['steps_per_s']:.0f} steps/s"
        )
        if not self.tty:
            print(msg, file=sys.stderr, flush=True)
            return
        frac = min(1.0, event["env_steps"] / self.total) if self.total > 0 else 0.0
        filled = int(frac * 30)
        bar = "=" * filled + (">" if filled < 30 else "") + " " * max(0, 29 - filled)
        el = int(now - self.start)
        sys.stderr.write(f"\r{el // 3600:02}:{el // 60 % 60:02}:{el % 60:02} [{bar}] {msg}\x1b[K")
        sys.stderr.flush()
        self.drawn = True

    def _line(self, text: str) -> None:
        if self.tty and self.drawn:
            sys.stderr.write("\r\x1b[K")
        print(text, file=sys.stderr, flush=True)
        self.last = 0.0

    def close(self) -> None:
        if self.tty and self.drawn:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def _budget_steps(config: Mapping[str, Any]) -> int:
    if config.get("total_timesteps"):
        return int(config["total_timesteps"])
    return int(config.get("max_episodes", 0)) * int(config.get("max_episode_steps", 0))


def train(
    sle_size: float | None = None,
    preset: str = "fast",
    config: None | Mapping[str, Any] | str | os.PathLike[str] = None,
    *,
    seed: int | None = None,
    total_timesteps: int | None = None,
    max_episodes: int | None = None,
    out: None | str | os.PathLike[str] = None,
    resume: bool = False,
    init_model: None | _tsd.Policy | str | os.PathLike[str] = None,
    sle_regime: str | None = None,
    progress: bool | Callable[[dict[str, Any]], Any] = True,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    obs_layout: str | None = None,
    object_draw: str | None = None,
    lidar_sector_samples: int | None = None,
    reward_turn_in_place: float | None = None,
    reward_box_align: float | None = None,
    substeps: int | None = None,
) -> tuple[_tsd.Policy, TrainReport]:
    """Train a DQN in the standard learning environment of side ``sle_size`` m, as
    ``tsd train``; returns ``(policy, report)``.

    - ``sle_size``: the SLE side in m (at least 3). ``None`` (the default) takes the side of
      ``init_model``, or of the run ``resume=True`` continues; one of the three is needed, and a
      side other than the model's or the run's is refused.

    - ``preset``: ``"fast"`` (default), ``"paper"`` or ``"buildings"``.
    - ``config``: DQN settings over the preset (cleanrl names, as the CLI's ``--config``): a
      dict, a path to a TOML file (a ``str`` or ``os.PathLike``), or TOML text (a ``str``
      holding ``=`` or a newline); unknown keys are refused. ``seed``, ``total_timesteps`` and
      ``max_episodes`` override it (0 = unlimited).
    - ``out``: the run folder (``config.toml``, ``metrics.jsonl``, ``checkpoint.safetensors``,
      ``model.safetensors``, ``summary.json``; the CLI's layout). ``None``: nothing is written
      (and no checkpoint is kept). ``resume=True`` continues the run in ``out`` from its
      checkpoint (its counters, networks, replay memory and RNG streams).
    - ``init_model``: start from a model's weights (a ``Policy``, a path or a shipped name).
    - ``sle_regime``: ``"empty"`` or ``"buildings"`` (default: ``buildings`` with the
      ``buildings`` preset, else ``empty``).
    - ``object``, ``robot``, ``perturb``: the object (``"box:0.55"``, ``"rect:0.6x0.3"``,
      ``"cylinder:0.4"``, optionally ``",mass=KG,friction=MU"``), the robot profile (a name,
      :func:`tsd.robots`, or a TOML file) and the sensing conditions (``"none"``,
      ``"realistic"`` or a TOML file) to train with, as ``tsd train --object --robot
      --perturb`` (default: the paper's box and robot, ideal sensing); recorded in the model's
      metadata. A resumed run keeps its own: they are refused with ``resume=True``.
    - ``obs_layout``: ``"v1"`` (the paper's observation) or ``"v2"`` (with the object's shape
      and extents); default ``"v2"`` with ``object_draw``, else ``"v1"``. A layout v1
      ``init_model`` is widened to v2 (its weights kept, the descriptor's zero).
    - ``object_draw``: draw each SLE episode's object from a distribution, ``"mixed"``
      (squares 0.3-0.6 m, rectangles up to 2:1 within that, cylinders 0.3-0.5 m, mass
      0.25-2 kg, friction 0.3-0.9) or a TOML file of its fields, as ``tsd train
      --object-draw``; needs layout v2, not with ``object``.
    - ``lidar_sector_samples``: rays cast per lidar beam, the beam reading their minimum over
      its sector, as the ROS nodes bin a real scan (15: a TurtleBot3's 360-sample LDS-01 as
      24 beams, which sees the table legs between two beams' centres); default 1, the
      paper's one ray per beam. Recorded in the model's metadata.
    - ``reward_turn_in_place``: a reward added to every step that turns in place (e.g.
      ``-0.01``, a cost against the greedy policy's turn cycle; models/README.md); default 0,
      the paper's reward. Recorded in the model's metadata.
    - ``reward_box_align``: the weight of a potential-based reward term for the box's
      alignment with its way to the goal (a square turned 45 degrees off it, or a rectangle
      broadside, costs the weight, earned back when straightened), as ``tsd train
      --reward-box-align``; default 0, the paper's reward. Recorded in the model's metadata.
    - ``substeps``: rapier steps per 0.2 s control period away from walls (1-100; near a wall
      the world takes its 6 wall substeps either way), as ``tsd train --substeps``; default 1,
      the paper's, where a box pushed straight with one long step travels 70-80 % as far as
      with 32 (docs/results.md, "part 4"). Recorded in the model's metadata,
      and the model's evaluations run with it.
    - ``progress``: ``True`` shows a bar on stderr (a log line every 10 s when stderr is not a
      terminal), ``False`` nothing; a callable is called with every metrics line as a dict:
      ``type == "episode"`` (the ``Progress`` fields: episodes, env_steps, gradient_steps,
      epsilon, episode_return, recent_success, loss, last_eval_success, steps_per_s, …) after
      each finished episode, ``type == "eval"`` (kind, round, episodes, env_steps,
      gradient_steps, result) after each evaluation and the final test, and one
      ``type == "timings"`` line at the end (where the wall time went, as ``report.timings``).

    The GIL is released while training. **Ctrl-C** (or a ``KeyboardInterrupt`` raised by the
    callback) stops the run at the next episode boundary: the checkpoint and the model are
    written, and the call *returns* normally with ``report.stop_reason == "interrupted"`` (no
    final test); ``resume=True`` continues it. Any other exception raised by the callback also
    stops the run (checkpoint written) and is then re-raised. (Ctrl-C is seen through Python's
    SIGINT handler: one installed by another library, e.g. Ray Tune's, acts instead.) Bad
    arguments raise
    ``tsd.ConfigError`` (or ``FileNotFoundError`` / ``FileExistsError`` for the run folder,
    ``tsd.ModelError`` for an unusable ``init_model``); a configuration value of the wrong type
    or out of range names its field. The run folder is made only once every check has passed:
    a refused run leaves none behind.
    """
    bar: _TextBar | None = None
    callback: Callable[[dict[str, Any]], Any] | None
    if callable(progress):
        callback = progress
    elif not isinstance(progress, bool):
        raise _tsd.ConfigError(
            f"invalid callback = {progress!r}: progress must be True, False or a callable"
        )
    elif progress:
        resolved = _tsd.train_config(preset, config, seed, total_timesteps, max_episodes)
        bar = _TextBar(_budget_steps(resolved))
        callback = bar
    else:
        callback = None
    try:
        policy, raw = _tsd.train(
            sle_size,
            preset,
            config,
            seed,
            total_timesteps,
            max_episodes,
            out,
            resume,
            init_model,
            sle_regime,
            callback,
            object,
            robot,
            perturb,
            obs_layout,
            object_draw,
            lidar_sector_samples,
            reward_turn_in_place,
            reward_box_align,
            substeps,
        )
    finally:
        if bar is not None:
            bar.close()
    report = TrainReport.from_dict(raw)
    return policy, report
