"""Ray for tsd (``pip install 'tsd[ray]'``; ``import tsd`` never imports this module).

- :func:`tune_sweep`: a Ray Tune sweep of native training runs (:func:`tsd.train`) over SLE
  sizes × seeds × presets × DQN config dicts; every trial reports its evaluations as Tune
  metrics and its run folder (with ``model.safetensors``) as the trial's checkpoint;
  :func:`best_policy` loads the best one. :func:`train_trainable` is the trainable itself, for
  your own ``tune.Tuner``.
- :func:`evaluate_remote`: evaluation cells (keyword arguments of :func:`tsd.evaluate`) fanned
  out as Ray tasks; each result is exactly what ``tsd.evaluate(**cell)`` returns locally.
  :func:`grid_cells` builds the map × L × d_max grid.

One machine: ``ray.init()`` (or nothing: both functions start a local Ray when none is
running). A cluster: ``ray start --head`` on one machine, ``ray start --address=HEAD:6379`` on
the others, then ``ray.init(address="auto")`` in the driver. Throughput per machine comes from
the native code: a training run steps its environments on rayon threads and an evaluation cell
runs its trials in parallel, so give each trial/task several CPUs (``num_cpus``) rather than
many one-CPU tasks; ``RAYON_NUM_THREADS`` is set to that number in each worker.

Tested with Ray 2.61 (``tune.report``, ``tune.get_context``, ``tune.RunConfig`` and
``tune.Checkpoint`` are the ``ray.tune`` APIs of Ray 2.41 and later).
"""

from __future__ import annotations

import itertools
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

try:
    import ray
    from ray import tune
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError("tsd.ray needs Ray: pip install 'tsd[ray]'") from e

import tsd

__all__ = [
    "best_policy",
    "evaluate_remote",
    "grid_cells",
    "train_trainable",
    "tune_sweep",
]

#: The keys of a trial's config that go to :func:`tsd.train` as they are.
_TRAIN_KEYS = (
    "sle_size",
    "preset",
    "seed",
    "total_timesteps",
    "max_episodes",
    "sle_regime",
    "init_model",
)


def _set_threads(num_cpus: int | None) -> None:
    """Size the native thread pool of this worker (before its first native call)."""
    # `import tsd` pins RAYON_NUM_THREADS to its default and marks it as such; a worker
    # inherits both, and the pinned default gives way to num_cpus. A user's own setting stays.
    current = os.environ.get("RAYON_NUM_THREADS")
    pinned = current is not None and current == os.environ.get("TSD_PINNED_RAYON_NUM_THREADS")
    if num_cpus and (current is None or pinned):
        os.environ["RAYON_NUM_THREADS"] = str(int(num_cpus))
        os.environ["TSD_PINNED_RAYON_NUM_THREADS"] = ""


def _eval_metrics(event: Mapping[str, Any]) -> dict[str, Any]:
    r = event["result"]
    return {
        "kind": event["kind"],
        "round": event["round"],
        "success_rate": r["success_rate"],
        "successes": r["successes"],
        "eval_episodes": r["episodes"],
        "mean_return": r["mean_return"],
        "episodes": event["episodes"],
        "env_steps": event["env_steps"],
        "gradient_steps": event["gradient_steps"],
    }


def train_trainable(config: dict[str, Any], num_cpus: int | None = None) -> None:
    """A Ray Tune function trainable: one native training run per trial.

    ``config`` holds the arguments of :func:`tsd.train` (``sle_size``, optional with
    ``init_model``; ``preset``, ``seed``, ``total_timesteps``, ``max_episodes``, ``sle_regime``,
    ``init_model``) and
    ``dqn``, a dict of DQN settings over the preset (``tsd.train``'s ``config``). Every
    evaluation is reported (``success_rate``, ``episodes``, ``env_steps``, …); the last report
    carries the final figures (``success_rate`` is the final test's, else the last
    evaluation's; ``eval_success_rate``, ``test_success_rate``, ``stop_reason``, ``wall_s``) and
    the run folder as the trial's checkpoint (``model.safetensors``, ``metrics.jsonl``, …).
    """
    _set_threads(num_cpus)
    kwargs = {k: config[k] for k in _TRAIN_KEYS if config.get(k) is not None}

    def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "eval" and event["kind"] == "eval":
            tune.report(_eval_metrics(event))

    with tempfile.TemporaryDirectory(prefix="tsd-trial-") as tmp:
        out = Path(tmp) / "run"
        _, report = tsd.train(config=config.get("dqn"), out=out, progress=on_event, **kwargs)
        final = report.test or report.final_eval
        tune.report(
            {
                "kind": "final",
                "success_rate": final.success_rate if final else 0.0,
                "eval_success_rate": report.final_eval.success_rate if report.final_eval else None,
                "test_success_rate": report.test.success_rate if report.test else None,
                "episodes": report.episodes,
                "env_steps": report.env_steps,
                "gradient_steps": report.gradient_steps,
                "stop_reason": report.stop_reason,
                "wall_s": report.wall_s,
            },
            checkpoint=tune.Checkpoint.from_directory(str(out)),
        )


def tune_sweep(
    sle_sizes: Sequence[float] = (6.0,),
    seeds: Sequence[int] = (0,),
    presets: Sequence[str] = ("fast",),
    configs: Sequence[Mapping[str, Any] | None] = (None,),
    *,
    total_timesteps: int | None = None,
    max_episodes: int | None = None,
    num_cpus: int = 1,
    metric: str = "success_rate",
    mode: str = "max",
    storage_path: str | None = None,
    name: str | None = None,
    max_concurrent_trials: int | None = None,
) -> tune.ResultGrid:
    """Run a grid of training runs (every SLE size × seed × preset × DQN config dict) as Ray
    Tune trials of :func:`train_trainable`, ``num_cpus`` CPUs each, and return the
    ``ResultGrid`` (``results.get_best_result(metric, mode)``, or :func:`best_policy`).

    Trials land in ``storage_path/name`` (Ray's default: ``~/ray_results``); on a cluster give a
    storage path every node can reach (shared file system or cloud storage)."""
    if not ray.is_initialized():
        ray.init()
    param_space: dict[str, Any] = {
        "sle_size": tune.grid_search([float(s) for s in sle_sizes]),
        "seed": tune.grid_search([int(s) for s in seeds]),
        "preset": tune.grid_search(list(presets)),
        "dqn": tune.grid_search([dict(c) if c is not None else None for c in configs]),
        "total_timesteps": total_timesteps,
        "max_episodes": max_episodes,
    }
    trainable = tune.with_resources(
        tune.with_parameters(train_trainable, num_cpus=num_cpus), {"cpu": num_cpus}
    )
    tuner = tune.Tuner(
        trainable,
        param_space=param_space,
        tune_config=tune.TuneConfig(
            metric=metric, mode=mode, max_concurrent_trials=max_concurrent_trials
        ),
        run_config=tune.RunConfig(name=name, storage_path=storage_path, verbose=0),
    )
    return tuner.fit()


def best_policy(
    results: tune.ResultGrid, metric: str = "success_rate", mode: str = "max"
) -> tuple[tsd.Policy, tune.Result]:
    """The policy of the best trial (its checkpoint's ``model.safetensors``) and its result."""
    best = results.get_best_result(metric=metric, mode=mode)
    if best.checkpoint is None:
        raise tsd.ConfigError(f"the best trial ({best.path}) has no checkpoint")
    with best.checkpoint.as_directory() as d:
        return tsd.Policy.load(Path(d) / "model.safetensors"), best


def _evaluate_cell(cell: Mapping[str, Any], num_cpus: int | None) -> dict[str, Any]:
    _set_threads(num_cpus)
    return tsd.evaluate(**cell)


def grid_cells(
    maps: Iterable[Any],
    sle_sizes: Iterable[float | None] = (None,),
    max_subgoal_distances: Iterable[float | None] = (None,),
    **common: Any,
) -> list[dict[str, Any]]:
    """Evaluation cells: every map × L × d_max (``None`` keeps ``tsd.evaluate``'s default), each
    with the keyword arguments ``common`` (``trials``, ``seed``, ``model``, ``runner``, …)."""
    cells = []
    for m, sle, d in itertools.product(maps, sle_sizes, max_subgoal_distances):
        cell = dict(common, map=m)
        if sle is not None:
            cell["sle_size"] = sle
        if d is not None:
            cell["max_subgoal_distance"] = d
        cells.append(cell)
    return cells


def evaluate_remote(
    cells: Sequence[Mapping[str, Any]], *, num_cpus: int = 1
) -> list[dict[str, Any]]:
    """``[tsd.evaluate(**cell) for cell in cells]``, each cell a Ray task of ``num_cpus`` CPUs.

    A cell is a dict of :func:`tsd.evaluate`'s keyword arguments; maps (``tsd.Map``) and
    policies (``tsd.Policy``) in it are pickled to the workers, names and paths are resolved
    there (so a path must exist on every node; a ``Policy`` travels with its weights). The
    results come back in the order of ``cells``; an error in a cell is raised here
    (``ray.exceptions.RayTaskError`` wrapping the tsd exception)."""
    if not ray.is_initialized():
        ray.init()
    task = ray.remote(num_cpus=num_cpus)(_evaluate_cell)
    return list(ray.get([task.remote(dict(c), num_cpus) for c in cells]))
