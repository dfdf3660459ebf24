"""The native vector environment :class:`PushBoxVectorEnv`: ``num_envs`` SLEs stepped together
in Rust (the GIL released), with Gymnasium 1.x next-step autoreset."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from tsd import _tsd
from tsd._tsd import ActionError, ConfigError
from tsd.env import (
    _check_render_mode,
    _pair_config,
    check_int,
    check_seed,
    native_seed,
    observation_space,
)

__all__ = ["PushBoxVectorEnv"]


class PushBoxVectorEnv(gym.vector.VectorEnv[NDArray[np.float32], NDArray[np.int64], NDArray[Any]]):
    """``num_envs`` copies of ``tsd/PushBox-v0`` stepped together in Rust.

    The same environment as :class:`tsd.PushBoxEnv` (see its docstring for the spaces, the
    rewards and the episode rules), batched: observations ``(num_envs, n_rays + 8)`` float32,
    actions ``MultiDiscrete([5] * num_envs)``, rewards float64, ``terminated`` and ``truncated``
    bool arrays; every call returns new arrays.

    Autoreset is Gymnasium's ``NEXT_STEP`` mode: the step after a sub-environment's episode
    ends resets it, ignores its action and returns its first observation with reward 0 (and
    ``info["autoreset"][i]`` True). Seeding follows ``SyncVectorEnv``: ``reset(seed=s)`` seeds
    sub-environment ``i`` with ``s + i`` (or ``seed[i]`` for a list), and a sub-environment run
    from seed ``s + i`` is step for step the ``PushBoxEnv`` reset with ``seed=s + i``.

    ``info`` holds arrays over the sub-environments (each key ``k`` with its mask ``_k``):
    ``robot_pos``, ``box_pos``, ``goal`` ``(N, 2)``; ``robot_heading_rad``, ``box_yaw_rad``,
    ``box_goal_distance_m``, ``robot_box_distance_m``, ``box_travel_m``, ``robot_travel_m``,
    ``steps``, ``end_reason``, ``is_success``, ``autoreset`` ``(N,)``;
    ``json.dumps(tsd.jsonable(info))`` serialises it.

    ``np_random_seed`` is the tuple of the sub-environments' seeds, as ``SyncVectorEnv``'s
    (``(5, 6, 7)`` after ``reset(seed=5)`` with three). A copy (``pickle``,
    ``copy.deepcopy``) keeps the seed generators and seeds but not the episodes in progress:
    its ``step`` raises ``ResetNeeded`` until it is ``reset``.

    Arguments: ``num_envs``; ``sle_size``, ``n_rays``, ``max_steps``, ``lidar_noise_std``,
    ``config``, ``object``, ``robot``, ``perturb``, ``sle_regime`` as in ``PushBoxEnv``;
    ``render_mode`` None or ``"rgb_array"`` (``render()`` returns a tuple of frames, one per
    sub-environment); ``render_width``.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 5,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 8,
        *,
        sle_size: float = 6.0,
        n_rays: int | None = None,
        max_steps: int | None = None,
        lidar_noise_std: float | None = None,
        config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        render_width: int = 480,
        object: str | None = None,
        robot: str | None = None,
        perturb: str | None = None,
        sle_regime: str | None = None,
    ) -> None:
        self._init_args: dict[str, Any] = dict(
            num_envs=num_envs,
            sle_size=sle_size,
            n_rays=n_rays,
            max_steps=max_steps,
            lidar_noise_std=lidar_noise_std,
            config=config,
            render_mode=render_mode,
            render_width=render_width,
            object=object,
            robot=robot,
            perturb=perturb,
            sle_regime=sle_regime,
        )
        num_envs = check_int("num_envs", num_envs)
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
        self._native = _tsd.VectorPushEnv(num_envs, sle_size=sle_size, config=cfg)
        self.num_envs = num_envs
        self.sle_size = float(sle_size)
        bounds = _tsd.Map.square(float(sle_size)).bounds
        self.single_observation_space = observation_space(cfg, bounds)
        self.single_action_space = spaces.Discrete(self._native.n_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._n_actions = self._native.n_actions
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._seeds: list[int | None] = [None] * self.num_envs
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._reset_called = False
        self._copy = False

    @property
    def native(self) -> _tsd.VectorPushEnv:
        """The native vector environment."""
        return self._native

    @property
    def np_random(self) -> np.random.Generator:
        """The generator of sub-environment 0 (``VectorEnv`` API)."""
        return self._rng(0)

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self._rngs[0] = value
        self._seeds[0] = -1  # unknown, as Gymnasium's Env.np_random setter says

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """The seed of each sub-environment's generator, as ``SyncVectorEnv`` gives them: ``s +
        i`` after ``reset(seed=s)``, ``seed[i]`` after a list; a generator never seeded is
        created from a random seed, as Gymnasium's ``Env.np_random_seed`` does; -1 when it was
        set directly."""
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(int(cast(int, s)) for s in self._seeds)

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, seed = seeding.np_random()
            self._rngs[i], self._seeds[i] = rng, seed
        return rng

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if options:
            raise ConfigError(f"invalid options: unknown keys {sorted(options)} (none known)")
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (list, tuple, np.ndarray)):
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError(
                    f"invalid seed: expected {self.num_envs} seeds (one per sub-environment), "
                    f"got {len(seeds)}"
                )
        else:
            seeds = [check_seed(seed) + i for i in range(self.num_envs)]
        seeds = [None if s is None else check_seed(s) for s in seeds]
        for i, s in enumerate(seeds):
            if s is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(s)
        native = np.array([native_seed(s, self._rng(i)) for i, s in enumerate(seeds)], np.uint64)
        obs, info = self._native.reset(native)
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._reset_called = True
        self._copy = False
        return obs, info

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        if self._copy:
            raise gym.error.ResetNeeded(
                "this PushBoxVectorEnv is a copy (pickle or deepcopy), and a copy does not "
                "continue the episodes in progress: call reset()"
            )
        if not self._reset_called:
            raise gym.error.ResetNeeded("cannot call step() before reset(): call reset()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ActionError(
                f"actions have shape {a.shape}, expected ({self.num_envs},) for "
                f"{self.num_envs} sub-environments"
            )
        if a.dtype.kind not in "iu":
            raise ActionError(
                f"actions have dtype {a.dtype}, expected integers of Discrete({self._n_actions})"
            )
        a = np.ascontiguousarray(a, dtype=np.int64)
        reset_seeds = None
        if self._done.any():
            reset_seeds = np.zeros(self.num_envs, np.uint64)
            for i in np.flatnonzero(self._done):
                reset_seeds[i] = native_seed(None, self._rng(int(i)))
        obs, rewards, terminated, truncated, info = self._native.step(a, reset_seeds)
        self._done = terminated | truncated
        return obs, rewards, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode="rgb_array" when making the environment.'
            )
            return None
        return tuple(self._native.render(i, self.render_width) for i in range(self.num_envs))

    def __getstate__(self) -> dict[str, Any]:
        return {
            "init_args": self._init_args,
            "rngs": self._rngs,
            "seeds": self._seeds,
            "mid_episode": self._reset_called,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["init_args"])  # type: ignore[misc]
        self._rngs = state["rngs"]
        self._seeds = state.get("seeds", [None] * self.num_envs)
        self._copy = bool(state.get("mid_episode", False))
