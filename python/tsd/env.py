"""Gymnasium environments of tsd: ``tsd/PushBox-v0`` (:class:`PushBoxEnv`, the standard learning
environment) and ``tsd/Transport-v0`` (:class:`TransportEnv`, a whole map driven through the
sub-goals of a task space decomposition). Both own a native ``tsd._tsd.PushEnv``."""

from __future__ import annotations

import json
import math
import numbers
import operator
from typing import Any, SupportsFloat, cast

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces
from numpy.typing import NDArray

from tsd import _tsd
from tsd._tsd import ActionError, ConfigError, Map, Plan

__all__ = [
    "PushBoxEnv",
    "TransportEnv",
    "best_allowed_action",
    "jsonable",
    "observation_space",
    "native_seed",
]

#: Sub-goal tolerance ε_s of Algorithm 5, m (the Rust runner's default).
SUBGOAL_RADIUS_M: float = _tsd.SUBGOAL_RADIUS_M
#: Step budget per sub-goal of Algorithm 5 (the Rust runner's default).
SUBGOAL_BUDGET: int = _tsd.SUBGOAL_BUDGET

ObsType = NDArray[np.float32]
ActType = int | np.integer


def _is_bool(x: Any) -> bool:
    return isinstance(x, (bool, np.bool_))


def jsonable(value: Any) -> Any:
    """``value`` (an ``info`` dict, a report) with its numpy arrays and scalars as lists and
    Python numbers and a :class:`tsd.Plan` as the dict of its JSON, so that ``json.dumps``
    takes it: ``json.dumps(tsd.jsonable(info))``. The ``info`` of every environment holds
    float32 arrays (positions), which ``json.dumps`` refuses."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Plan):
        return json.loads(value.to_json())
    return value


def best_allowed_action(q_values: Any, allowed: Any) -> int:
    """The allowed action of the largest Q-value, ties to the lowest index: the choice of the
    Rust runner (``act_masked``, what ``tsd.evaluate`` and ``tsd eval`` use with the buildings
    runner's safety mask), with ``allowed`` from ``env.native.transport_allowed_actions()``.
    A NaN never wins (all allowed values NaN: the first allowed action); nothing allowed:
    the best of all, as ``Policy.act``. Unmasked, it is ``Policy.act`` and ``numpy.argmax``
    (the first of equal values)."""
    q = [float(v) for v in np.asarray(q_values, np.float32).reshape(-1)]
    ok = [bool(x) for x in allowed]
    if len(ok) != len(q):
        raise ConfigError(f"allowed has {len(ok)} entries for {len(q)} Q-values")
    best: int | None = None
    for a, v in enumerate(q):
        if ok[a] and (best is None or v > q[best] or (math.isnan(q[best]) and not math.isnan(v))):
            best = a
    if best is None:
        finite = [(-math.inf if math.isnan(v) else v) for v in q]
        best = int(np.argmax(finite))
    return best


def native_seed(seed: int | None, rng: np.random.Generator) -> int:
    """The seed of the next native episode: ``seed`` itself when given (so that
    ``reset(seed=i)`` is episode ``i`` of the Rust side, e.g. trial ``i`` of ``tsd eval``), else
    a draw from the Gymnasium ``np_random`` generator.

    Every environment of the package seeds its native episodes this way, so that one
    ``PushBoxEnv`` and one sub-environment of ``PushBoxVectorEnv`` seeded alike run alike.
    """
    if seed is not None:
        return check_seed(seed)
    return int(rng.integers(0, 2**63 - 1, dtype=np.int64))


def check_seed(seed: Any) -> int:
    """``seed`` as an ``int`` in [0, 2**64), or a ``ConfigError`` naming it: a float, a bool or
    a string is refused, not truncated."""
    if _is_bool(seed) or not isinstance(seed, numbers.Integral):
        raise ConfigError(f"invalid seed = {seed!r}: must be an integer, not {type(seed).__name__}")
    if not 0 <= seed < 2**64:
        raise ConfigError(f"invalid seed = {seed}: must be in [0, 2**64)")
    return int(seed)


def _merge_config(
    config: dict[str, Any] | None,
    n_rays: int | None,
    max_steps: int | None,
    lidar_noise_std: float | None,
) -> dict[str, Any]:
    """The native ``EnvConfig`` as a dict: ``config`` with the explicit arguments on top."""
    if config is not None and not isinstance(config, dict):
        raise ConfigError(f"invalid config = {config!r}: must be a dict of EnvConfig fields")
    cfg = dict(config or {})
    if n_rays is not None:
        cfg["n_rays"] = n_rays
    if max_steps is not None:
        cfg["max_steps"] = max_steps
    if lidar_noise_std is not None:
        cfg["lidar_noise_std_m"] = lidar_noise_std
    return cfg


def _config_json(cfg: dict[str, Any]) -> str:
    try:
        return json.dumps(cfg, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"invalid config = {cfg!r}: {e}") from None


def _pair_config(
    config: dict[str, Any] | None,
    n_rays: int | None,
    max_steps: int | None,
    lidar_noise_std: float | None,
    *,
    object: str | None = None,
    robot: str | None = None,
    perturb: str | None = None,
    sle_regime: str | None = None,
) -> str:
    """The native ``EnvConfig`` as JSON: ``config``, the object, robot and sensing conditions
    and the SLE regime laid over it by the native core (``_tsd.resolve_env_config``, the one
    reader of their text forms), then the explicit shortcuts on top."""
    if config is not None and not isinstance(config, dict):
        raise ConfigError(f"invalid config = {config!r}: must be a dict of EnvConfig fields")
    for name, value in (
        ("object", object),
        ("robot", robot),
        ("perturb", perturb),
        ("sle_regime", sle_regime),
    ):
        if value is not None and not isinstance(value, str):
            raise ConfigError(f"invalid {name} = {value!r}: must be a string or None")
    base = _config_json(dict(config or {}))
    if object is not None or robot is not None or perturb is not None or sle_regime is not None:
        base = _tsd.resolve_env_config(
            base, object=object, robot=robot, perturb=perturb, sle_regime=sle_regime
        )
    cfg = _merge_config(json.loads(base), n_rays, max_steps, lidar_noise_std)
    return _config_json(cfg)


def observation_space(config_json: str | None, map_bounds: tuple[Any, Any]) -> spaces.Box:
    """The observation space of an environment of configuration ``config_json`` (JSON of its
    native configuration) on a map with bounds ``(min, max)``.

    The bounds come from the native side's description of the observation
    (``_tsd.observation_elements``): each element's smallest and largest value; an unbounded
    length (the distances, which are not clipped) is bounded by the map's diagonal over its
    scale (the robot, the box and the goal are all inside the map).
    """
    elements = json.loads(_tsd.observation_elements(config_json))
    lo, hi = np.asarray(map_bounds[0], np.float64), np.asarray(map_bounds[1], np.float64)
    diagonal = float(np.linalg.norm(hi - lo))
    low, high = [], []
    for e in elements:
        low.append(e["min"])
        if e["max"] is not None:
            high.append(e["max"])
        else:
            high.append(math.ceil(diagonal / e["scale_m"] * 1000.0 + 1.0) / 1000.0)
    return spaces.Box(np.asarray(low, np.float32), np.asarray(high, np.float32), dtype=np.float32)


def check_int(name: str, value: Any, lo: int = 1, hi: int | None = None) -> int:
    """``value`` as an ``int`` in [lo, hi] (a Python or numpy integer; a bool, a float or a
    string is refused, not truncated), or a ``ConfigError`` naming ``name``."""
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"invalid {name} = {value!r}: must be an integer")
    if value < lo or (hi is not None and value > hi):
        top = "" if hi is None else f" and at most {hi}"
        raise ConfigError(f"invalid {name} = {value}: must be at least {lo}{top}")
    return int(value)


def _action(action: Any, n: int) -> int:
    if _is_bool(action):  # True is an int to Python, not an action
        raise ActionError(f"action {action!r} is a bool, not an action of Discrete({n})")
    try:
        a = operator.index(action)
    except TypeError:
        raise ActionError(
            f"action {action!r} is not an integer of the action space Discrete({n})"
        ) from None
    if not 0 <= a < n:
        raise ActionError(f"action {a} is outside the action space Discrete({n})")
    return a


def _check_render_mode(render_mode: str | None, modes: list[str]) -> str | None:
    if render_mode is not None and render_mode not in modes:
        raise ConfigError(f"invalid render_mode = {render_mode!r}: must be None or one of {modes}")
    return render_mode


class PushBoxEnv(gym.Env[ObsType, ActType]):
    """Push a box to a goal in the standard learning environment (SLE).

    ## Description

    A differential-drive robot (a disc of radius 0.105 m, TurtleBot3-like) with a 360° lidar
    pushes a 0.4 m square box, without gripping it, to a goal in an empty walled square of side
    ``sle_size`` (the SLE of Eoh, Sensors 2023). The physics is rapier2d, in Rust; one step holds
    a command for 0.2 s.

    ## Action Space

    ``Discrete(5)``, the commands (v, ω) of the paper's Eq. 4 (v = 0.3 m/s, ω = 1 rad/s):

    | action | command |
    |---|---|
    | 0 | forward (v, 0) |
    | 1 | forward, turn left (v, +ω) |
    | 2 | forward, turn right (v, −ω) |
    | 3 | turn left on the spot (0, +ω) |
    | 4 | turn right on the spot (0, −ω) |

    ## Observation Space

    ``Box(low, high, (n_rays + 8,), float32)``, everything in the robot's frame
    (D = 10 m, ``n_rays`` = 24 by default):

    | index | observation | min | max |
    |---|---|---|---|
    | 0 … n−1 | lidar range of beam i (at heading + 2πi/n) / 3.5 m | 0 | 1 |
    | n | distance robot → box centre / D | 0 | map diagonal / D |
    | n+1, n+2 | cos, sin of the direction robot → box | −1 | 1 |
    | n+3 | distance box centre → goal / D | 0 | map diagonal / D |
    | n+4, n+5 | cos, sin of the direction box → goal | −1 | 1 |
    | n+6, n+7 | cos 4ψ, sin 4ψ of the box's yaw ψ relative to the robot | −1 | 1 |

    Distances are not clipped.

    ## Rewards

    +1.0 when the box's centre comes within 0.25 m of the goal (terminal); −0.05 when the robot
    touches a wall (terminal; the box touching a wall is allowed); otherwise the progress
    ``1.0 · (d_og(t−1) − d_og(t)) + 0.1 · (d_ro(t−1) − d_ro(t))`` of the box toward the goal and
    of the robot toward the box (paper Eq. 5).

    ## Starting State

    From the episode's seed: the box's centre uniform in the square at least 0.6 m from the
    walls, its yaw uniform; the robot 0.4–1.0 m from the box in a uniform direction, heading
    uniform; the goal uniform at least 0.5 m from the walls and 1.0 m from the box. Pass
    ``options={"goal": (x, y)}`` to ``reset`` to put the goal somewhere else.

    ## Episode End

    Terminated on success or collision; truncated after ``max_steps`` steps (1000). ``info``
    holds the poses (``robot_pos``, ``robot_heading_rad``, ``box_pos``, ``box_yaw_rad``,
    ``goal``), the distances (``box_goal_distance_m``, ``robot_box_distance_m``), the travel
    (``box_travel_m``, ``robot_travel_m``), ``steps``, ``end_reason`` (``"none"``,
    ``"success"``, ``"collision"``, ``"truncated"``) and ``is_success``;
    ``json.dumps(tsd.jsonable(info))`` serialises it (the positions are float32 arrays).

    ``reset(seed=s)`` gives the same episode whatever ran before. A copy (``pickle``,
    ``copy.deepcopy``) keeps the seed generator and ``np_random_seed`` and continues the
    episode in progress: it replays the episode's seed, goal and actions (calls on ``native``
    are not recorded).

    ## Arguments

    ```python
    gymnasium.make("tsd/PushBox-v0", sle_size=6.0, render_mode="rgb_array")
    ```

    - ``sle_size``: side of the square, m (≥ 3; the paper trains at 6, 8 and 12).
    - ``n_rays``, ``max_steps``, ``lidar_noise_std``: shortcuts for the native configuration.
    - ``config``: a dict of native ``EnvConfig`` fields (e.g. ``{"actions": [[0.3, 0.0], ...]}``).
    - ``object``: the pushed object, ``"box:0.55"``, ``"rect:0.6x0.3"`` or ``"cylinder:0.4"``
      (metres), each with an optional ``",mass=KG,friction=MU"``; ``robot``: a built-in robot
      profile (``"paper"``, ``"tb3_burger"``, ``"tb3_waffle_pi"``; :func:`tsd.robots`) or a
      TOML profile file, which sets the actions' speeds, the footprint, the mass, the beams
      and the control period; ``perturb``: sensing conditions, ``"none"``, ``"realistic"`` or
      a TOML file. None keeps ``config``'s (by default the paper's box and robot, ideal
      sensing); ``tsd eval --object --robot --perturb`` read the same forms.
    - ``sle_regime``: what the resets draw, ``"empty"`` (the paper's square, the default) or
      ``"buildings"`` (doors, corridors, turns, pillars, walls close to the box; the regime of
      the ``buildings`` models), so that any trainer (e.g. Stable-Baselines3) can train in it.
    - ``render_mode``: ``None`` or ``"rgb_array"`` (``(H, W, 3)`` uint8 frames drawn in Rust).
    - ``render_width``: width of the frames, px.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        sle_size: float = 6.0,
        n_rays: int | None = None,
        max_steps: int | None = None,
        lidar_noise_std: float | None = None,
        config: dict[str, Any] | None = None,
        render_width: int = 480,
        object: str | None = None,
        robot: str | None = None,
        perturb: str | None = None,
        sle_regime: str | None = None,
    ) -> None:
        self._init_args: dict[str, Any] = dict(
            render_mode=render_mode,
            sle_size=sle_size,
            n_rays=n_rays,
            max_steps=max_steps,
            lidar_noise_std=lidar_noise_std,
            config=config,
            render_width=render_width,
            object=object,
            robot=robot,
            perturb=perturb,
            sle_regime=sle_regime,
        )
        self.render_mode = _check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_width = check_int("render_width", render_width)
        cfg = _pair_config(
            config,
            n_rays,
            max_steps,
            lidar_noise_std,
            object=object,
            robot=robot,
            perturb=perturb,
            sle_regime=sle_regime,
        )
        self._env = _tsd.PushEnv(sle_size=sle_size, config=cfg)
        self.sle_size = float(sle_size)
        self.observation_space = cast(
            "spaces.Space[ObsType]", observation_space(self._env.config, self._env.map.bounds)
        )
        self.action_space = spaces.Discrete(self._env.n_actions)
        self._n_actions = self._env.n_actions
        self._needs_reset = True
        self._episode: _Episode | None = None

    @property
    def native(self) -> _tsd.PushEnv:
        """The native environment (read its ``config``, ``obs_layout``, ``lidar_ranges``)."""
        return self._env

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        goal = options.pop("goal", None)
        if options:
            raise ConfigError(f"invalid options: unknown keys {sorted(options)} (known: goal)")
        s = native_seed(seed, self.np_random)
        self._episode = None
        obs = self._env.reset(s)
        g: tuple[float, float] | None = None
        if goal is not None:
            x, y = goal
            g = (float(x), float(y))
            self._env.set_goal(*g)
            obs = self._env.observation()
        self._episode = _Episode(s, g)
        self._needs_reset = False
        return obs, self._env.info()

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise gym.error.ResetNeeded(
                "cannot call step() before reset() or after the episode ended: call reset()"
            )
        a = _action(action, self._n_actions)
        obs, reward, terminated, truncated, info = self._env.step_info(a)
        if self._episode is not None:
            self._episode.actions.append(a)
        if terminated or truncated:
            self._needs_reset = True
        return obs, reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        if self.render_mode is None:
            logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode="rgb_array" when making the environment.'
            )
            return None
        return self._env.render(self.render_width)

    def __getstate__(self) -> dict[str, Any]:
        return _state(self)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["init_args"])  # type: ignore[misc]
        _restore_rng(self, state)
        ep: _Episode | None = state.get("episode")
        if ep is not None:
            self._env.reset(ep.seed)
            if ep.goal is not None:
                self._env.set_goal(*ep.goal)
            self._needs_reset = _replay(self._env.step, ep)
            self._episode = ep


class TransportEnv(gym.Env[ObsType, ActType]):
    """Transport the box through a whole map, sub-goal after sub-goal (paper Algorithm 5).

    ## Description

    The same robot, box and lidar as ``tsd/PushBox-v0``, on a large map (``corridor``,
    ``simple_polygon``, ``complex_polygon``, ``maze`` or a map file). The task (box start → goal)
    is decomposed once into sub-task spaces of side ``sle_size`` with sub-goals at most
    ``max_subgoal_distance`` apart; the observation shows the **current sub-goal** as the goal,
    so a policy trained in the SLE drives the whole map. The current sub-goal advances when the
    box's centre comes within ``subgoal_radius`` (ε_s, 0.5 m) of it; the final goal needs 0.25 m
    (ε_g). ``max_subgoal_distance=None`` skips the decomposition: the goal alone (the paper's
    "without TSD" baseline).

    ## Action Space

    ``Discrete(5)``, as in ``tsd/PushBox-v0``.

    ## Observation Space

    As in ``tsd/PushBox-v0`` with the goal replaced by the current sub-goal; the distance bounds
    are the map's diagonal / 10 m.

    ## Rewards

    Paid by the native runner: +1.0 once for each sub-goal the box reaches in the step (the
    runner moves past it: within ``subgoal_radius`` of an intermediate sub-goal, 0.3 m of a
    passage entry with the buildings runner, 0.25 m of the final goal), else the progress terms
    of the SLE reward toward the current sub-goal (paper Eq. 5); −0.05 on collision. Sub-goals
    of a re-plan that the box already stands within are passed without pay.

    ## Starting State

    The evaluation protocol's placement, from the episode's seed: the box at the task's start
    jittered by ±0.25 m in x and y, yaw uniform; the robot 0.4–0.8 m behind the box (away from
    the first sub-goal, ±45°), heading uniform.

    ## Episode End

    Terminated on success (the box within 0.25 m of the final goal) or collision; truncated
    (``end_reason`` ``"truncated"``) when ``subgoal_budget`` (1000) steps pass without reaching
    the current sub-goal (the buildings runner first re-plans, within the plan's total budget).
    ``info``, from ``reset`` and ``step`` alike, has the keys of ``tsd/PushBox-v0`` plus
    ``subgoal_index``, ``num_subgoals``, ``subgoal`` (the current one), ``replans`` (plans made
    after the first, this episode), ``replanned`` (during this step), ``bursts`` (recovery
    bursts started, this episode), ``in_burst`` (the next step's action is the runner's: see
    ``runner``) and ``plan`` (the :class:`tsd.Plan`, or None without decomposition).
    ``json.dumps(tsd.jsonable(info))`` serialises it (the positions are float32 arrays).

    Every ``reset`` starts from the plan made at construction: a re-plan lasts until the end of
    its episode, and ``reset(seed=s)`` gives the same episode whatever ran before.
    A copy (``pickle``, ``copy.deepcopy``) continues the episode in progress: it replays the
    episode's seed and actions (calls on ``native`` are not recorded).

    ## Arguments

    ```python
    gymnasium.make("tsd/Transport-v0", map="maze", sle_size=8.0, max_subgoal_distance=2.0)
    ```

    - ``map``: a bundled name, a path to a map file, or a :class:`tsd.Map`.
    - ``sle_size``, ``max_subgoal_distance``: the decomposition, by default that of
      ``tsd decompose``, ``tsd eval`` and ``tsd.decompose``: ``sle_size`` 12 m
      (``_tsd.DEFAULT_SLE_SIZE_M``) and ``max_subgoal_distance="auto"``, min(``sle_size`` / 2,
      4 m) (``_tsd.default_max_subgoal_distance``); a distance at most ``sle_size / 2``; None
      for no decomposition.
    - ``start``, ``goal``: the task, default the map's own.
    - ``subgoal_radius``, ``subgoal_budget``: ε_s and the step budget per sub-goal.
    - ``runner``: ``"paper"`` (Algorithm 5, the default) or ``"buildings"`` (doorway entries
      within 0.3 m, re-planning from the box when it stalls with the plan's own L, d_max and
      clearance, after 60 steps without progress a burst of 15 actions the runner draws
      (uniformly among the allowed ones, seeded by the episode's start; during a burst
      ``info["in_burst"]`` is True, the one allowed action is the drawn one and any other
      action given is replaced by it), and actions that would touch a wall replaced by the
      first allowed one, with or without decomposition;
      ``native.transport_allowed_actions()`` lists them, and
      :func:`tsd.env.best_allowed_action` picks a policy's best of them as ``tsd.evaluate``
      does). Both are the native runner, ``tsd_sim::Transport``.
    - ``n_rays``, ``lidar_noise_std``, ``config``: the native configuration, as in PushBox.
      The physics is this configuration's, not a policy's: a model trained with other
      substeps (``tsd train --substeps``) is run as ``tsd.evaluate`` runs it with
      ``config={"substeps": json.loads(policy.env_config)["substeps"]}``.
    - ``object``, ``robot``, ``perturb``: the object, the robot and the sensing conditions, as
      in PushBox; the plan keeps the clearances of the object and the robot (as
      ``tsd.decompose(object=, robot=)``).
    - ``render_mode``: ``None`` or ``"rgb_array"``; ``render_width``: frame width, px.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        map: str | Map | Any = "corridor",
        sle_size: float = _tsd.DEFAULT_SLE_SIZE_M,
        max_subgoal_distance: float | None | str = "auto",
        start: tuple[float, float] | None = None,
        goal: tuple[float, float] | None = None,
        subgoal_radius: float = SUBGOAL_RADIUS_M,
        subgoal_budget: int = SUBGOAL_BUDGET,
        n_rays: int | None = None,
        lidar_noise_std: float | None = None,
        config: dict[str, Any] | None = None,
        render_width: int = 640,
        runner: str = "paper",
        object: str | None = None,
        robot: str | None = None,
        perturb: str | None = None,
    ) -> None:
        self._init_args: dict[str, Any] = dict(
            render_mode=render_mode,
            map=map,
            sle_size=sle_size,
            max_subgoal_distance=max_subgoal_distance,
            start=start,
            goal=goal,
            subgoal_radius=subgoal_radius,
            subgoal_budget=subgoal_budget,
            n_rays=n_rays,
            lidar_noise_std=lidar_noise_std,
            config=config,
            render_width=render_width,
            runner=runner,
            object=object,
            robot=robot,
            perturb=perturb,
        )
        if runner not in ("paper", "buildings"):
            raise ConfigError(f"invalid runner = {runner!r}: expected 'paper' or 'buildings'")
        self.runner = runner
        self.render_mode = _check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_width = check_int("render_width", render_width)
        if not (
            isinstance(subgoal_radius, numbers.Real)
            and not _is_bool(subgoal_radius)
            and 0 < subgoal_radius < math.inf
        ):
            raise ConfigError(
                f"invalid subgoal_radius = {subgoal_radius!r}: must be a positive finite number"
            )
        self.subgoal_radius = float(subgoal_radius)
        self.subgoal_budget = check_int(
            "subgoal_budget", subgoal_budget, 1, _tsd.MAX_SUBGOAL_BUDGET
        )
        the_map = map if isinstance(map, Map) else _tsd.load_map(map)
        self.map = the_map
        cfg = _pair_config(
            config, n_rays, None, lidar_noise_std, object=object, robot=robot, perturb=perturb
        )
        self._env = _tsd.PushEnv(map=the_map, config=cfg)
        self.plan: Plan | None
        if isinstance(max_subgoal_distance, str) and max_subgoal_distance != "auto":
            raise ConfigError(
                f"invalid max_subgoal_distance = {max_subgoal_distance!r}: expected a distance, "
                "'auto' (min(sle_size / 2, 4 m)) or None (no decomposition)"
            )
        if max_subgoal_distance is None:
            s, g = _task(the_map, start, goal)
            self.plan = None
            self.start = np.asarray(s, np.float32)
            self._env.transport_setup(
                start=s,
                goal=g,
                runner=runner,
                subgoal_radius=self.subgoal_radius,
                subgoal_budget=self.subgoal_budget,
            )
        else:
            self.plan = _tsd.decompose(
                the_map,
                start=start,
                goal=goal,
                sle_size=sle_size,
                max_subgoal_distance=(
                    None if max_subgoal_distance == "auto" else max_subgoal_distance
                ),
                object=object,
                robot=robot,
            )
            self.start = self.plan.start
            # The native runner keeps the plan; every reset starts from it (a re-plan lasts
            # until the end of its episode), and re-plans use the plan's own decomposition.
            self._env.transport_setup(
                plan=self.plan,
                runner=runner,
                subgoal_radius=self.subgoal_radius,
                subgoal_budget=self.subgoal_budget,
            )
        self.observation_space = cast(
            "spaces.Space[ObsType]", observation_space(self._env.config, the_map.bounds)
        )
        self.action_space = spaces.Discrete(self._env.n_actions)
        self._n_actions = self._env.n_actions
        self._k = 0
        self._needs_reset = True
        self._episode: _Episode | None = None

    @property
    def native(self) -> _tsd.PushEnv:
        """The native environment."""
        return self._env

    @property
    def subgoals(self) -> NDArray[np.float32]:
        """The sub-goals in force, ``(k, 2)`` float32: the plan's (the goal alone without
        decomposition), or during an episode of the buildings runner its latest re-plan's."""
        return np.asarray(self._env.transport_subgoals(), np.float32).reshape(-1, 2)

    @property
    def subgoal_index(self) -> int:
        """Index of the current sub-goal in ``subgoals``."""
        return self._k

    def _info(self, info: dict[str, Any]) -> dict[str, Any]:
        self._k = int(info["subgoal_index"])
        info["plan"] = self.plan
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ConfigError(f"invalid options: unknown keys {sorted(options)} (none known)")
        # Placement and Algorithm 5's bookkeeping are the native runner's (tsd_sim::Transport),
        # from the setup made once in __init__: nothing of an earlier episode is kept.
        s = native_seed(seed, self.np_random)
        self._episode = None
        self._env.transport_start(s)
        self._episode = _Episode(s)
        self._needs_reset = False
        return self._env.observation(), self._info(self._env.transport_info())

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise gym.error.ResetNeeded(
                "cannot call step() before reset() or after the episode ended: call reset()"
            )
        a = _action(action, self._n_actions)
        obs, reward, terminated, truncated, info = self._env.transport_step(a)
        if self._episode is not None:
            self._episode.actions.append(a)
        if terminated or truncated:
            self._needs_reset = True
        return obs, reward, terminated, truncated, self._info(info)

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        if self.render_mode is None:
            logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode="rgb_array" when making the environment.'
            )
            return None
        return self._env.render(self.render_width, self.plan)

    def __getstate__(self) -> dict[str, Any]:
        return _state(self)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["init_args"])  # type: ignore[misc]
        _restore_rng(self, state)
        ep: _Episode | None = state.get("episode")
        if ep is not None:
            self._env.transport_start(ep.seed)
            self._needs_reset = _replay(self._env.transport_step, ep)
            self._k = int(self._env.transport_info()["subgoal_index"])
            self._episode = ep


class _Episode:
    """What a copy of an environment needs to continue its episode: the native seed, the goal
    set by ``reset`` options and the actions taken (a native episode is a function of them)."""

    __slots__ = ("seed", "goal", "actions")

    def __init__(self, seed: int, goal: tuple[float, float] | None = None) -> None:
        self.seed = seed
        self.goal = goal
        self.actions: list[int] = []

    def __getstate__(self) -> tuple[int, tuple[float, float] | None, list[int]]:
        return (self.seed, self.goal, self.actions)

    def __setstate__(self, state: tuple[int, tuple[float, float] | None, list[int]]) -> None:
        self.seed, self.goal, self.actions = state[0], state[1], list(state[2])


def _state(env: PushBoxEnv | TransportEnv) -> dict[str, Any]:
    """The pickled state of an environment: its arguments, its seed generator and seed, and
    the episode in progress (replayed by the copy)."""
    return {
        "init_args": env._init_args,
        "np_random": env._np_random,
        "np_random_seed": env._np_random_seed,
        "episode": env._episode,
    }


def _restore_rng(env: gym.Env[Any, Any], state: dict[str, Any]) -> None:
    env._np_random = state["np_random"]
    env._np_random_seed = state.get("np_random_seed")


def _replay(step: Any, ep: _Episode) -> bool:
    """Take the episode's actions again with the native ``step`` (which returns ``(obs,
    reward, terminated, truncated, ...)``); whether the episode has ended."""
    ended = False
    for a in ep.actions:
        _, _, terminated, truncated, *_ = step(a)
        ended = bool(terminated or truncated)
    return ended


def _task(
    the_map: Map,
    start: tuple[float, float] | None,
    goal: tuple[float, float] | None,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The task's start and goal: the given points, else the map's default task."""
    s = start if start is not None else the_map.box_start
    g = goal if goal is not None else the_map.goal
    if s is None or g is None:
        raise _tsd.PlanError(f"map {the_map.name!r} has no default task: pass start and goal")
    sx, sy = (float(v) for v in s)
    gx, gy = (float(v) for v in g)
    for name, v in (("start", (sx, sy)), ("goal", (gx, gy))):
        if not all(math.isfinite(c) for c in v):
            raise ConfigError(f"invalid {name} = {v}: coordinates must be finite")
    return (sx, sy), (gx, gy)
