"""The native vector environment: N sub-environments step for step equal to N single
environments under the same seeds, Gymnasium's next-step autoreset, fresh arrays each call."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import tsd
from gymnasium.vector import AutoresetMode


def test_spaces_are_the_single_spaces_batched() -> None:
    env = tsd.PushBoxVectorEnv(4, sle_size=6.0)
    single = tsd.PushBoxEnv(sle_size=6.0)
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space.shape == (4, 32)
    assert isinstance(env.action_space, gym.spaces.MultiDiscrete)
    assert list(env.action_space.nvec) == [5] * 4
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP


def test_vector_env_equals_single_envs_step_for_step() -> None:
    n = 4
    venv = tsd.PushBoxVectorEnv(n, sle_size=6.0)
    envs = [tsd.PushBoxEnv(sle_size=6.0) for _ in range(n)]
    vobs, _ = venv.reset(seed=100)
    sobs = np.stack([e.reset(seed=100 + i)[0] for i, e in enumerate(envs)])
    assert np.array_equal(vobs, sobs), "first observations differ"
    rng = np.random.default_rng(0)
    done = [False] * n
    episodes = 0
    for t in range(1500):
        actions = rng.integers(0, 5, size=n)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, e in enumerate(envs):
            if done[i]:
                obs, _ = e.reset()
                rew, term, trunc = 0.0, False, False
                assert vinfo["autoreset"][i], f"sub-env {i} was not flagged as reset at {t}"
            else:
                obs, rew, term, trunc, _ = e.step(int(actions[i]))
            assert np.array_equal(obs, vobs[i]), f"sub-env {i} observation differs at step {t}"
            assert rew == vrew[i], f"sub-env {i} reward differs at step {t}"
            assert (term, trunc) == (vterm[i], vtrunc[i]), f"sub-env {i} end differs at {t}"
            done[i] = term or trunc
            episodes += done[i]
    assert episodes > 3, "the test saw too few episode ends to check the autoreset"


def test_autoreset_step_ignores_the_action_and_gives_zero_reward() -> None:
    venv = tsd.PushBoxVectorEnv(2, sle_size=6.0, max_steps=3)
    venv.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, _ = venv.step(np.array([3, 4]))
    assert np.all(term | trunc), "max_steps=3 should end both episodes by step 3"
    obs, rew, term, trunc, info = venv.step(np.array([0, 0]))
    assert np.all(rew == 0.0) and not term.any() and not trunc.any()
    assert info["autoreset"].all() and np.all(info["steps"] == 0)


def test_every_call_returns_fresh_arrays() -> None:
    venv = tsd.PushBoxVectorEnv(3)
    o1, i1 = venv.reset(seed=1)
    o2, r2, *_ = venv.step(np.zeros(3, dtype=np.int64))
    o3, r3, *_ = venv.step(np.zeros(3, dtype=np.int64))
    assert not np.shares_memory(o1, o2) and not np.shares_memory(o2, o3)
    assert not np.shares_memory(r2, r3)
    before = o2.copy()
    venv.step(np.ones(3, dtype=np.int64))
    assert np.array_equal(o2, before), "a later step modified an earlier observation"


def test_vector_info_follows_gymnasium_conventions() -> None:
    venv = tsd.PushBoxVectorEnv(3)
    venv.reset(seed=0)
    *_, info = venv.step(np.zeros(3, dtype=np.int64))
    for key in ("box_pos", "box_goal_distance_m", "end_reason", "is_success", "steps"):
        assert key in info and f"_{key}" in info, f"info lacks {key} or its mask"
        assert len(info[key]) == 3
    assert info["box_pos"].shape == (3, 2)


def test_seed_list_seeds_each_sub_env() -> None:
    venv = tsd.PushBoxVectorEnv(2)
    obs, _ = venv.reset(seed=[7, 9])
    assert np.array_equal(obs[0], tsd.PushBoxEnv().reset(seed=7)[0])
    assert np.array_equal(obs[1], tsd.PushBoxEnv().reset(seed=9)[0])


def test_make_vec_uses_the_native_vector_env() -> None:
    venv = gym.make_vec("tsd/PushBox-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, tsd.PushBoxVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 32)
    venv.close()


def test_step_before_reset_raises_reset_needed() -> None:
    with pytest.raises(gym.error.ResetNeeded):
        tsd.PushBoxVectorEnv(2).step(np.zeros(2, dtype=np.int64))


@pytest.mark.parametrize(
    "actions",
    [np.array([0, 5]), np.array([-1, 0]), np.array([0.0, 1.0]), np.array([0, 1, 2])],
)
def test_bad_actions_raise_action_error(actions: np.ndarray) -> None:
    venv = tsd.PushBoxVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(tsd.ActionError):
        venv.step(actions)


def test_render_returns_one_frame_per_sub_env() -> None:
    venv = tsd.PushBoxVectorEnv(2, render_mode="rgb_array", render_width=120)
    venv.reset(seed=0)
    frames = venv.render()
    assert frames is not None and len(frames) == 2
    assert frames[0].dtype == np.uint8 and frames[0].shape[2] == 3


def test_vector_info_has_every_key_its_docstring_lists_equal_to_the_single_envs() -> None:
    n = 3
    venv = tsd.PushBoxVectorEnv(n)
    envs = [tsd.PushBoxEnv() for _ in range(n)]
    _, vinfo = venv.reset(seed=7)
    infos = [e.reset(seed=7 + i)[1] for i, e in enumerate(envs)]
    for _ in range(3):
        *_, vinfo = venv.step(np.array([0, 1, 3]))
        infos = [e.step(a)[4] for e, a in zip(envs, [0, 1, 3], strict=False)]
    keys = (
        "robot_pos",
        "robot_heading_rad",
        "box_pos",
        "box_yaw_rad",
        "goal",
        "box_goal_distance_m",
        "robot_box_distance_m",
        "box_travel_m",
        "robot_travel_m",
        "steps",
        "end_reason",
        "is_success",
    )
    for key in keys:
        assert key in vinfo and f"_{key}" in vinfo, f"info lacks {key}"
        assert key in (tsd.PushBoxVectorEnv.__doc__ or ""), f"the docstring omits {key}"
        for i in range(n):
            assert np.all(vinfo[key][i] == infos[i][key]), f"{key} of sub-env {i} differs"


def test_vector_info_serialises_with_jsonable() -> None:
    import json

    venv = tsd.PushBoxVectorEnv(2)
    _, info = venv.reset(seed=0)
    with pytest.raises(TypeError):
        json.dumps(info)
    back = json.loads(json.dumps(tsd.jsonable(info)))
    assert np.allclose(back["box_pos"], info["box_pos"])
    assert back["end_reason"] == ["none", "none"]
