"""Ties between Q-values: one rule everywhere, the lowest index (``Policy.act``, numpy's
``argmax``, the Rust runner's masked choice and ``tsd.env.best_allowed_action``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tsd
from conftest import write_model
from tsd.env import best_allowed_action


def _constant_policy(tmp_path: Path, bias: list[float]) -> tsd.Policy:
    w = np.zeros((32, len(bias)), np.float32)
    return tsd.Policy.load(
        write_model(tmp_path / "tie.safetensors", [(w, np.asarray(bias, np.float32))])
    )


def test_policy_act_and_numpy_argmax_take_the_first_of_equal_q_values(tmp_path: Path) -> None:
    policy = _constant_policy(tmp_path, [1.0, 3.0, 3.0, 2.0, 3.0])
    obs, _ = tsd.PushBoxEnv().reset(seed=0)
    q = policy.q_values(obs)
    assert q[1] == q[2] == q[4], "the Q-values are not exactly tied"
    assert policy.act(obs) == int(np.argmax(q)) == 1
    assert list(policy.act(np.stack([obs, obs]))) == [1, 1]
    assert best_allowed_action(q, [True] * 5) == 1


def test_best_allowed_action_takes_the_lowest_allowed_index_of_equal_values() -> None:
    q = np.array([1.0, 3.0, 3.0, 2.0, 3.0], np.float32)
    assert best_allowed_action(q, [True, False, True, True, True]) == 2
    assert best_allowed_action(q, [True, False, False, True, True]) == 4
    assert best_allowed_action(q, [True, False, False, True, False]) == 3
    assert best_allowed_action(np.full(5, 0.5, np.float32), [False, True, True, True, True]) == 1
    nan = [math.nan, 1.0, 1.0, math.nan, 0.0]
    assert best_allowed_action(nan, [True] * 5) == 1, "NaN never wins"
    assert best_allowed_action(nan, [True, False, False, True, False]) == 0
    assert best_allowed_action(q, [False] * 5) == 1, "nothing allowed: the unmasked choice"
    with pytest.raises(tsd.ConfigError, match="allowed"):
        best_allowed_action(q, [True] * 4)
