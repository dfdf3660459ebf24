"""tsd: box pushing by deep RL and task space decomposition (Eoh 2023).

The native core (``tsd._tsd``, Rust) simulates the robot, the box and the lidar, decomposes
maps into sub-task spaces and runs trained policies; this package adds the Gymnasium classes:

- ``tsd/PushBox-v0`` (:class:`tsd.PushBoxEnv`): the standard learning environment (SLE), an
  empty walled square in which a policy learns to push the box to a goal;
- ``tsd/Transport-v0`` (:class:`tsd.TransportEnv`): a whole map, the goal replaced by the
  sub-goals of a decomposition, advanced as the paper's Algorithm 5;
- :class:`tsd.PushBoxVectorEnv`: ``num_envs`` SLEs stepped together in Rust;
- :func:`tsd.train`: the native DQN trainer of ``tsd train`` (run folder, resume, Ctrl-C).

``tsd.ray`` (``pip install tsd[ray]``, never imported here) runs Ray Tune sweeps of training
runs and fans evaluation cells out as Ray tasks.
"""

from __future__ import annotations

import os as _os

import gymnasium as _gym

from tsd._tsd import _THREAD_ENV as _thread_env
from tsd._tsd import (
    ActionError,
    ConfigError,
    Map,
    MapError,
    ModelError,
    Plan,
    PlanError,
    Policy,
    PushEnv,
    ResetNeeded,
    SimError,
    TsdError,
    VectorPushEnv,
    __version__,
    builtin_models,
    decompose,
    default_model,
    evaluate,
    evaluate_sle,
    export_onnx,
    interpolate,
    load_map,
    maps,
    robots,
    soup,
)
from tsd.env import PushBoxEnv, TransportEnv, jsonable
from tsd.training import EvalRecord, EvalResult, TrainReport, train, train_config
from tsd.vector import PushBoxVectorEnv

__all__ = [
    "ActionError",
    "ConfigError",
    "EvalRecord",
    "EvalResult",
    "Map",
    "MapError",
    "ModelError",
    "Plan",
    "PlanError",
    "Policy",
    "PushBoxEnv",
    "PushBoxVectorEnv",
    "PushEnv",
    "ResetNeeded",
    "SimError",
    "TrainReport",
    "TransportEnv",
    "TsdError",
    "VectorPushEnv",
    "__version__",
    "builtin_models",
    "decompose",
    "default_model",
    "evaluate",
    "evaluate_sle",
    "export_onnx",
    "interpolate",
    "jsonable",
    "load_map",
    "maps",
    "robots",
    "soup",
    "train",
    "train_config",
]


def _register() -> None:
    """Register the Gymnasium ids (idempotent: re-importing does not warn)."""
    registry = _gym.envs.registration.registry
    if "tsd/PushBox-v0" not in registry:
        _gym.register(
            id="tsd/PushBox-v0",
            entry_point="tsd.env:PushBoxEnv",
            vector_entry_point="tsd.vector:PushBoxVectorEnv",
        )
    if "tsd/Transport-v0" not in registry:
        _gym.register(id="tsd/Transport-v0", entry_point="tsd.env:TransportEnv")


_register()

# The extension pinned RAYON_NUM_THREADS (and TSD_PINNED_RAYON_NUM_THREADS) in the C
# environment when it was loaded; Python's `os.environ`, read at start-up, shows them too.
for _key, _value in _thread_env:
    _os.environ.setdefault(_key, _value)
