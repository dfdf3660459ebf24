"""Task space decomposition from Python: maps and plans as numpy arrays, JSON round trips."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import tsd
from tsd import _tsd


def test_load_map_gives_float32_polygons() -> None:
    m = tsd.load_map("maze")
    assert m.name == "maze"
    assert m.boundary.dtype == np.float32 and m.boundary.shape[1] == 2
    assert m.box_start is not None and m.goal is not None
    assert m.is_free(*m.box_start) and not m.is_free(-1.0, -1.0)
    lo, hi = m.bounds
    assert np.all(lo <= hi)


def test_map_round_trips_through_toml(tmp_path) -> None:
    m = tsd.load_map("simple_polygon")
    path = tmp_path / "copy.toml"
    path.write_text(m.to_toml())
    m2 = tsd.load_map(path)
    assert np.array_equal(m.boundary, m2.boundary)
    assert len(m.obstacles) == len(m2.obstacles)


@pytest.mark.parametrize(("sle", "d"), [(6.0, 2.0), (8.0, 4.0), (12.0, 6.0)])
def test_corridor_plan_ends_at_the_goal_with_short_hops(sle: float, d: float) -> None:
    m = tsd.load_map("corridor")
    plan = tsd.decompose(m, sle_size=sle, max_subgoal_distance=d)
    assert plan.subgoals.dtype == np.float32 and plan.subgoals.shape[1] == 2
    assert np.allclose(plan.subgoals[-1], m.goal, atol=1e-4), "the last sub-goal is not the goal"
    assert np.allclose(plan.midpoints[0], m.box_start, atol=1e-4)
    pts = np.vstack([plan.start, plan.subgoals])
    hops = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert hops.max() <= d + 1e-3, f"a hop of {hops.max():.3f} m exceeds d_max {d}"
    assert plan.squares.shape == (len(plan.square_centers), 4, 2)
    side = np.linalg.norm(plan.squares[:, 1] - plan.squares[:, 0], axis=1)
    assert np.allclose(side, sle, atol=1e-3), "sub-task squares are not L wide"
    assert 19.0 < plan.path_length < 21.5, f"corridor path {plan.path_length} m, expected ~20"
    assert len(plan.midpoint_clearance) == len(plan.midpoints)
    assert len(plan.subtask_polygons) == len(plan.squares)


def test_plan_json_round_trips_and_has_the_documented_fields() -> None:
    plan = tsd.decompose("simple_polygon", sle_size=8.0, max_subgoal_distance=2.0)
    data = json.loads(plan.to_json())
    for key in (
        "map",
        "sle_size_m",
        "max_subgoal_distance_m",
        "midpoints",
        "subgoals",
        "subtask_spaces",
        "path_length_m",
    ):
        assert key in data, f"plan json lacks {key}"
    again = tsd.Plan.from_json(plan.to_json(indent=2))
    assert np.array_equal(again.subgoals, plan.subgoals)


def test_explicit_start_and_goal_override_the_task() -> None:
    plan = tsd.decompose(
        "corridor", start=(2.0, 1.0), goal=(10.0, 1.0), sle_size=8.0, max_subgoal_distance=2.0
    )
    assert np.allclose(plan.subgoals[-1], [10.0, 1.0], atol=1e-4)
    assert 7.5 < plan.path_length < 8.5


def test_decompose_accepts_a_map_object_or_a_path(tmp_path) -> None:
    m = tsd.load_map("corridor")
    path = tmp_path / "c.toml"
    path.write_text(m.to_toml())
    a = tsd.decompose(m, sle_size=8.0, max_subgoal_distance=2.0)
    b = tsd.decompose(path, sle_size=8.0, max_subgoal_distance=2.0)
    assert np.array_equal(a.subgoals, b.subgoals)


def test_plan_arrays_are_copies() -> None:
    plan = tsd.decompose("corridor", sle_size=8.0, max_subgoal_distance=2.0)
    s = plan.subgoals
    s[:] = 0
    assert not np.all(plan.subgoals == 0), "writing to an array changed the plan"


def test_a_doorway_plan_lists_its_passage_and_axis_subgoals() -> None:
    floor = Path(__file__).resolve().parent.parent / "maps" / "buildings" / "door080.yaml"
    m = tsd.load_map(str(floor))
    plan = tsd.decompose(m, sle_size=12.0, max_subgoal_distance=4.0)
    doors = [p for p in plan.passages if p["doorway"]]
    assert doors and doors[0]["aligned"], f"no aligned doorway in {plan.passages}"
    assert 0.6 < doors[0]["width_m"] < 0.9
    roles = plan.subgoal_roles
    assert len(roles) == len(plan.subgoals)
    assert "passage_entry" in roles and roles[roles.index("passage_entry") + 1] == "passage_exit"
    assert json.loads(plan.to_json())["passages"] == plan.passages


@pytest.mark.parametrize("obj", ["box:0.3", "box:0.4"])
def test_a_corridor_as_wide_as_the_narrow_limit_is_one_passage(obj: str) -> None:
    # The switchback's 1.2 m corridors with the 0.3 m box: its narrow limit (0.53 m) is about
    # the corridor's clearance, which wavers around it. The corridors are each one passage,
    # not a string of short doorways whose axis sub-goals turn the box back at the U-turns.
    floor = Path(__file__).resolve().parent.parent / "maps" / "buildings" / "switchback.yaml"
    plan = tsd.decompose(tsd.load_map(str(floor)), object=obj)
    pts = np.vstack([plan.start, plan.subgoals]).astype(np.float64)
    hops = np.diff(pts, axis=0)
    hops = hops[np.linalg.norm(hops, axis=1) > 1e-4]
    u = hops / np.linalg.norm(hops, axis=1, keepdims=True)
    turns = np.degrees(np.arccos(np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0)))
    assert turns.max() < 135.0, f"{obj}: the sub-goals turn {turns.max():.0f} deg"
    short = [p for p in plan.passages if p["doorway"] and p["width_m"] < 1.0]
    assert len(short) <= 4, f"{obj}: {len(short)} doorways in four corridors: {short}"


ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "target" / "release" / "tsd"


@pytest.mark.parametrize("name", ["maze", "corridor"])
def test_cli_and_python_decompose_give_the_same_plan_by_default(name: str) -> None:
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    out = subprocess.run(
        [str(CLI), "decompose", "--map", name, "--json"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    ).stdout
    cli = json.loads(out)
    py = json.loads(tsd.decompose(tsd.load_map(name)).to_json())
    assert (py["sle_size_m"], py["max_subgoal_distance_m"]) == (
        cli["sle_size_m"],
        cli["max_subgoal_distance_m"],
    ), "the default L and d_max differ"
    assert py == cli, "the default plans differ"


def test_default_decomposition_is_the_exported_one() -> None:
    assert _tsd.DEFAULT_SLE_SIZE_M == 12.0
    plan = tsd.decompose("maze")
    assert plan.sle_size == _tsd.DEFAULT_SLE_SIZE_M
    assert plan.max_subgoal_distance == _tsd.default_max_subgoal_distance(12.0) == 4.0
    # d_max alone defaults to that of the given L: min(L / 2, 4).
    assert tsd.decompose("corridor", sle_size=6.0).max_subgoal_distance == 3.0
    assert tsd.decompose("corridor", sle_size=8.0).max_subgoal_distance == 4.0
    assert _tsd.default_max_subgoal_distance(7.0) == 3.5
    assert _tsd.default_max_subgoal_distance(30.0) == 4.0
    explicit = tsd.decompose("maze", sle_size=12.0, max_subgoal_distance=4.0)
    assert explicit == plan


@pytest.mark.parametrize("bad", [2.0, float("nan"), float("inf"), -1.0])
def test_default_max_subgoal_distance_refuses_a_bad_sle_side(bad: float) -> None:
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        _tsd.default_max_subgoal_distance(bad)
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.decompose("corridor", sle_size=bad)
