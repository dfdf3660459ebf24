"""Type stubs of the native module ``tsd._tsd`` (hand-written; checked by
``python -m mypy.stubtest tsd._tsd``)."""

import os
import pathlib
from collections.abc import Callable, Sequence
from typing import Any, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str
MAX_SUBGOAL_BUDGET: int
_THREAD_ENV: list[tuple[str, str]]
DEFAULT_SLE_SIZE_M: float
SUBGOAL_RADIUS_M: float
SUBGOAL_BUDGET: int
__all__ = [
    "ActionError",
    "ConfigError",
    "Controller",
    "Map",
    "MapError",
    "ModelError",
    "Plan",
    "PlanError",
    "Policy",
    "PushEnv",
    "ResetNeeded",
    "SimError",
    "TsdError",
    "VectorPushEnv",
    "__version__",
    "MAX_SUBGOAL_BUDGET",
    "DEFAULT_SLE_SIZE_M",
    "SUBGOAL_BUDGET",
    "SUBGOAL_RADIUS_M",
    "builtin_models",
    "default_model",
    "decompose",
    "default_max_subgoal_distance",
    "evaluate",
    "evaluate_sle",
    "export_onnx",
    "interpolate",
    "soup",
    "load_map",
    "maps",
    "observation_elements",
    "resolve_env_config",
    "robot_profile",
    "robots",
    "train",
    "train_config",
]

_Path = str | os.PathLike[str]
_MapArg = Union[Map, str, os.PathLike[str]]  # noqa: UP007 (Map is defined below)
_F32 = NDArray[np.float32]

class TsdError(Exception):
    """Base class of every error raised by tsd."""

class MapError(TsdError):
    """A map that cannot be used: bad TOML, an invalid polygon, an unknown bundled name."""

class PlanError(TsdError):
    """A task that cannot be decomposed."""

class ModelError(TsdError):
    """A model that cannot be loaded or does not match the environment."""

class ConfigError(TsdError):
    """An argument or configuration value out of its range (NaN included)."""

class SimError(TsdError):
    """A failure of the simulator."""

class ActionError(SimError):
    """An action outside the action space."""

class ResetNeeded(SimError):
    """A step before the first reset or after the episode ended."""

@final
class Map:
    """A map: an outer boundary polygon, obstacle polygons and an optional default task."""

    @staticmethod
    def load(path: _Path) -> Map: ...
    @staticmethod
    def square(size: float) -> Map: ...
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> Map: ...
    def to_toml(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def origin(self) -> str: ...
    @property
    def boundary(self) -> _F32: ...
    @property
    def obstacles(self) -> list[_F32]: ...
    @property
    def obstacle_names(self) -> list[str]: ...
    @property
    def box_start(self) -> _F32 | None: ...
    @property
    def goal(self) -> _F32 | None: ...
    @property
    def bounds(self) -> tuple[_F32, _F32]: ...
    @property
    def free_area(self) -> float: ...
    def is_free(self, x: float, y: float) -> bool: ...
    def distance_to_walls(self, x: float, y: float) -> float: ...
    def __reduce__(self) -> tuple[Any, tuple[str, str]]: ...

def maps() -> list[str]:
    """The names of the bundled maps."""

def load_map(path: _Path) -> Map:
    """Load a map: a bundled name or a path to a map file (TOML or ROS YAML)."""

@final
class Plan:
    """The result of task space decomposition."""

    @staticmethod
    def from_json(text: str) -> Plan: ...
    def to_json(self, indent: int | None = None) -> str: ...
    @property
    def map(self) -> str: ...
    @property
    def sle_size(self) -> float: ...
    @property
    def max_subgoal_distance(self) -> float: ...
    @property
    def clearance(self) -> float: ...
    @property
    def start(self) -> _F32: ...
    @property
    def goal(self) -> _F32: ...
    @property
    def midpoints(self) -> _F32: ...
    @property
    def midpoint_clearance(self) -> _F32: ...
    @property
    def subgoals(self) -> _F32: ...
    @property
    def squares(self) -> _F32: ...
    @property
    def square_centers(self) -> _F32: ...
    @property
    def subtask_polygons(self) -> list[list[_F32]]: ...
    @property
    def path_length(self) -> float: ...
    @property
    def subgoal_roles(self) -> list[str]: ...
    @property
    def passages(self) -> list[dict[str, Any]]: ...
    def __reduce__(self) -> tuple[Any, tuple[str]]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: None  # type: ignore[assignment]

def decompose(
    map: _MapArg,
    start: tuple[float, float] | None = None,
    goal: tuple[float, float] | None = None,
    sle_size: float | None = None,
    max_subgoal_distance: float | None = None,
    clearance: float | None = None,
    cell: float | None = None,
    object: str | None = None,
    robot: str | None = None,
) -> Plan:
    """Decompose the task start → goal of a map (paper Algorithms 2–4); by default with
    ``sle_size = DEFAULT_SLE_SIZE_M`` and ``default_max_subgoal_distance(sle_size)``, as
    ``tsd decompose``. ``object`` (``"box:0.55"``, ``"rect:0.6x0.3"``, ``"cylinder:0.4"``,
    optionally ``",mass=KG,friction=MU"``) and ``robot`` (a profile's name or TOML file) set
    the clearances, as ``tsd decompose --object --robot``."""

def default_max_subgoal_distance(sle_size: float) -> float:
    """The default d_max for an SLE side, m: ``min(sle_size / 2, 4)``."""

@final
class PushEnv:
    """The native pushing environment."""

    def __new__(
        cls,
        sle_size: float = 6.0,
        map: _MapArg | None = None,
        config: str | None = None,
    ) -> PushEnv: ...
    def reset(self, seed: int) -> _F32: ...
    def step(self, action: int) -> tuple[_F32, float, bool, bool]: ...
    def step_info(self, action: int) -> tuple[_F32, float, bool, bool, dict[str, Any]]: ...
    def step_command(
        self, v: float, omega: float
    ) -> tuple[_F32, float, bool, bool, dict[str, Any]]: ...
    def scan_beams(self, n: int) -> _F32: ...
    def info(self) -> dict[str, Any]: ...
    def observation(self) -> _F32: ...
    def set_goal(self, x: float, y: float) -> None: ...
    def set_state(
        self,
        box_pos: tuple[float, float],
        box_yaw_rad: float,
        robot_pos: tuple[float, float],
        robot_heading_rad: float,
        goal: tuple[float, float],
    ) -> None: ...
    def place_for_transport(
        self, box_start: tuple[float, float], first_subgoal: tuple[float, float], seed: int
    ) -> None: ...
    def set_step_limit(self, limit: int | None) -> None: ...
    def transport_setup(
        self,
        plan: Plan | None = None,
        start: tuple[float, float] | None = None,
        goal: tuple[float, float] | None = None,
        runner: str = "paper",
        subgoal_radius: float | None = None,
        subgoal_budget: int | None = None,
    ) -> None: ...
    def transport_start(self, seed: int) -> None: ...
    def transport_step(self, action: int) -> tuple[_F32, float, bool, bool, dict[str, Any]]: ...
    def transport_info(self) -> dict[str, Any]: ...
    def transport_allowed_actions(self) -> list[bool]: ...
    def transport_subgoals(self) -> list[tuple[float, float]]: ...
    def render(self, width: int = 480, plan: Plan | None = None) -> NDArray[np.uint8]: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def obs_layout(self) -> str: ...
    @property
    def config(self) -> str: ...
    @property
    def map(self) -> Map: ...
    @property
    def needs_reset(self) -> bool: ...
    @property
    def lidar_ranges(self) -> _F32: ...
    @property
    def actions(self) -> list[tuple[float, float]]: ...

@final
class VectorPushEnv:
    """``num_envs`` native pushing environments stepped together."""

    def __new__(
        cls,
        num_envs: int,
        sle_size: float = 6.0,
        map: _MapArg | None = None,
        config: str | None = None,
    ) -> VectorPushEnv: ...
    def reset(self, seeds: NDArray[np.uint64]) -> tuple[_F32, dict[str, Any]]: ...
    def step(
        self, actions: NDArray[np.int64], reset_seeds: NDArray[np.uint64] | None = None
    ) -> tuple[_F32, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]: ...
    def needs_reset(self) -> NDArray[np.bool_]: ...
    def render(self, index: int, width: int = 480) -> NDArray[np.uint8]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def n_actions(self) -> int: ...

@final
class Controller:
    """The transport controller of the ROS nodes: the buildings runner on observed poses."""

    def __new__(
        cls,
        map: _MapArg,
        start: tuple[float, float],
        goal: tuple[float, float],
        model: Policy | _Path | None = None,
        robot: str | None = None,
        object: str | None = None,
        sle_size: float | None = None,
        max_subgoal_distance: float | None = None,
        runner: str | None = None,
        box_filter: tuple[float, float] | None = None,
    ) -> Controller: ...
    def act(
        self,
        robot: tuple[float, float, float],
        box: tuple[float, float, float],
        lidar: Sequence[float] | None = None,
    ) -> dict[str, Any]: ...
    @property
    def plan(self) -> Plan: ...
    @property
    def subgoals(self) -> list[tuple[float, float]]: ...
    @property
    def n_beams(self) -> int: ...
    @property
    def lidar_range(self) -> tuple[float, float]: ...
    @property
    def control_period(self) -> float: ...
    @property
    def robot(self) -> str: ...
    @property
    def actions(self) -> list[tuple[float, float]]: ...
    @property
    def outcome(self) -> str | None: ...
    @property
    def obs(self) -> list[float]: ...

def robot_profile(spec: str | None = None) -> dict[str, Any]:
    """A robot profile by name or TOML file, as a dict of its fields."""

@final
class Policy:
    """A trained Q-network acting greedily."""

    @staticmethod
    def load(path: _Path) -> Policy: ...
    def act(self, obs: ArrayLike) -> int | NDArray[np.int64]:
        """An ``int`` for one observation, an int64 array for a batch ``(n, obs_dim)``."""
    def q_values(self, obs: ArrayLike) -> _F32: ...
    def check_compatible(self, env: Any) -> None: ...
    def export_onnx(self, path: _Path) -> None:
        """Write the Q-network as an ONNX file (input ``obs`` float32 ``[N, obs_dim]``, output
        ``q`` float32 ``[N, n_actions]``, opset 13) with the observation layout, the action
        table and the training facts in its ``metadata_props``; see docs/deploy.md."""
    @property
    def obs_dim(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def obs_layout(self) -> str: ...
    @property
    def actions(self) -> list[tuple[float, float]]: ...
    @property
    def sle_size(self) -> float: ...
    @property
    def path(self) -> pathlib.Path | None: ...
    @property
    def metadata(self) -> str: ...
    @property
    def env_config(self) -> str: ...
    def __reduce__(self) -> tuple[Any, tuple[str, bytes, str | None]]: ...
    @staticmethod
    def _from_state(metadata: str, params: bytes, path: _Path | None) -> Policy: ...

def export_onnx(model: Policy | _Path, path: _Path) -> None:
    """Write a model's Q-network (a ``Policy``, a model name or a path) as an ONNX file."""

def soup(models: Sequence[Policy | _Path], path: _Path) -> Policy:
    """The weight average of models fine-tuned from one model (``tsd soup``), written to
    ``path``."""

def interpolate(
    base: Policy | _Path, fine_tune: Policy | _Path, alpha: float, path: _Path
) -> Policy:
    """A fine-tune's weights interpolated with those of the model it started from
    (WiSE-FT, ``tsd interpolate``): ``alpha * fine_tune + (1 - alpha) * base``, written to
    ``path``."""

def builtin_models() -> list[str]:
    """The names of the models built into the extension (``models/`` at build time)."""

def default_model(
    sle_size: float | None = None,
    robot: str | None = None,
    models: str | None = None,
    paper: bool = False,
) -> str:
    """The shipped model ``evaluate`` and ``tsd eval`` use when none is given (e.g.
    ``buildings12``, ``buildings_tb3_waffle_pi12`` for the Waffle Pi at 12 m)."""

def evaluate(
    map: _MapArg,
    model: Policy | _Path | None = None,
    sle_size: float | None = None,
    max_subgoal_distance: float | None = None,
    trials: int = 200,
    seed: int = 0,
    start: tuple[float, float] | None = None,
    goal: tuple[float, float] | None = None,
    subgoal_radius: float = ...,  # SUBGOAL_RADIUS_M
    subgoal_budget: int = ...,  # SUBGOAL_BUDGET
    keep_trials: bool = False,
    runner: str | None = None,
    models: str | None = None,
    paper: bool = False,
    tsd: bool = True,
    gif: _Path | None = None,
    gif_trial: int = 0,
    gif_every: int | None = None,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    mcap: _Path | None = None,
    substeps: int | None = None,
) -> dict[str, Any]:
    """Run the map evaluation protocol of ``tsd eval`` with its defaults (L: the model's own,
    12 m without a model; d_max = min(L/2, 4 m); the ``buildings`` runner and models);
    ``tsd=False`` is the "without TSD" baseline, ``paper=True`` the paper's pipeline exactly.
    ``object``, ``robot`` and ``perturb`` are ``--object``, ``--robot`` and ``--perturb``
    (default: the model's object and robot, no perturbation). The report has the fields of
    ``tsd eval --json`` (``model``, ``model_sle_size``, ``object``, ``robot``, ``perturb``,
    ``warning``, ``picture``); an object or robot other than the model's is also a
    ``UserWarning``. With ``gif``, trial ``gif_trial`` is replayed and written there
    as an animated GIF (``tsd eval --gif``). With ``mcap``, the first trial (trial 0) is
    replayed and written there as MCAP (``tsd eval --mcap``), described by the report's
    ``mcap`` entry."""

def evaluate_sle(
    model: Policy | _Path | None = None,
    sle_size: float | None = None,
    trials: int = 100,
    seed: int = 0,
    runner: str | None = None,
    runner_config: dict[str, Any] | None = None,
    models: str | None = None,
    sle_regime: str | None = None,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    substeps: int | None = None,
    gif: _Path | None = None,
    gif_trial: int = 0,
    gif_every: int | None = None,
) -> dict[str, Any]:
    """Evaluate a model in its SLE as ``tsd eval`` without ``--map`` (the paper's Table 3
    protocol on fresh episodes: episode ``j`` seeded ``2_000_000_000 + seed + j``): the plain
    greedy policy, or with ``runner`` / ``runner_config`` (a dict of ``RunnerConfig`` fields
    over ``runner``, default ``buildings``) each episode through the runner's step rules (the
    safety mask and the recovery bursts; ``tsd eval --runner``). With ``gif``, episode
    ``gif_trial`` is replayed (through the runner, if any) and written there as an animated GIF
    (``tsd eval --gif``). The report has the fields of ``tsd eval --json``; an object or robot
    other than the model's is also a ``UserWarning``."""

def resolve_env_config(
    config: str | None = None,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    sle_regime: str | None = None,
) -> str:
    """The environment configuration (JSON) of ``config`` with the object, the robot, the
    sensing conditions and the SLE regime given laid over it (None keeps ``config``'s)."""

def robots() -> list[dict[str, Any]]:
    """The built-in robot profiles (``tsd robots --json``), each a dict of its fields with
    the five ``actions`` as ``[v, ω]`` pairs."""

def observation_elements(config: str | None = None) -> str:
    """The observation of an environment of configuration ``config`` (JSON of ``EnvConfig``
    fields), element by element, as JSON text: objects with ``index``, ``name``, ``meaning``,
    ``scale_m``, ``min`` and ``max`` (``null``: unbounded)."""

def train(
    sle_size: float | None = None,
    preset: str = "fast",
    config: None | dict[str, Any] | str | os.PathLike[str] = None,
    seed: int | None = None,
    total_timesteps: int | None = None,
    max_episodes: int | None = None,
    out: _Path | None = None,
    resume: bool = False,
    init_model: Policy | _Path | None = None,
    sle_regime: str | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    obs_layout: str | None = None,
    object_draw: str | None = None,
    lidar_sector_samples: int | None = None,
    reward_turn_in_place: float | None = None,
    reward_box_align: float | None = None,
    substeps: int | None = None,
) -> tuple[Policy, dict[str, Any]]:
    """Train a DQN in the SLE as ``tsd train`` (the GIL released); the report as a dict. See
    ``tsd.train`` for the arguments."""

def train_config(
    preset: str = "fast",
    config: None | dict[str, Any] | str | os.PathLike[str] = None,
    seed: int | None = None,
    total_timesteps: int | None = None,
    max_episodes: int | None = None,
) -> dict[str, Any]:
    """The resolved, validated DQN configuration ``train`` would run with."""
