"""``render_mode="rgb_array"`` returns ``(H, W, 3)`` uint8 frames drawn in Rust."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import tsd


def test_pushbox_frame_is_rgb_uint8_of_the_requested_width() -> None:
    env = gym.make("tsd/PushBox-v0", render_mode="rgb_array", render_width=200)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[1] == 200
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3, "the frame has almost no content"


def test_frames_change_as_the_robot_moves() -> None:
    env = tsd.PushBoxEnv(render_mode="rgb_array", render_width=160)
    env.reset(seed=1)
    a = env.render()
    for _ in range(5):
        env.step(0)
    b = env.render()
    assert a is not None and b is not None
    assert not np.array_equal(a, b), "five steps forward left the frame unchanged"


def test_transport_frame_draws_the_whole_map() -> None:
    env = tsd.TransportEnv(map="corridor", render_mode="rgb_array", render_width=400)
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.shape[1] == 400
    assert frame.shape[0] < frame.shape[1], "a 22 x 2 m corridor should render wide"


def test_render_without_a_mode_warns_and_returns_none() -> None:
    env = tsd.PushBoxEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_render_mode_is_fixed_at_construction() -> None:
    env = tsd.PushBoxEnv(render_mode="rgb_array")
    assert env.render_mode == "rgb_array"
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 5


def test_building_regime_frames_keep_one_size_over_layouts() -> None:
    """A corridor layout is narrower than its square; its frame must not be (a video needs
    one frame size)."""
    empty = tsd.PushBoxEnv(render_mode="rgb_array", render_width=240)
    empty.reset(seed=0)
    want = empty.render().shape
    env = tsd.PushBoxEnv(
        render_mode="rgb_array", render_width=240, config={"sle_regime": "buildings"}
    )
    shapes, narrow = set(), 0
    for seed in range(24):
        env.reset(seed=seed)
        lo, hi = env._env.map.bounds
        narrow += min(hi[0] - lo[0], hi[1] - lo[1]) < 5.9
        shapes.add(env.render().shape)
    assert narrow > 0, "no seed drew a layout narrower than its square: the test tests nothing"
    assert shapes == {want}, f"frame sizes {shapes}, the empty SLE's {want}"
