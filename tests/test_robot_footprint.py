"""A rectangular robot's footprint in the buildings runner and the planner, through both front
ends: the safety mask judges the TurtleBot3 Waffle Pi's rectangle, not its circumscribed disc,
so it follows a 0.3 m box through the 0.45 m gap of ``maps/buildings/too_narrow.yaml`` (the
disc needs 0.50 m); a robot wider than the object sets the planner's least gap, and the
refusal names the robot's width, alike in ``tsd eval``, ``tsd.evaluate``, ``tsd.decompose``
and ``tsd/Transport-v0``."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import tsd

ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "target" / "release" / "tsd"
GAP = str(ROOT / "maps" / "buildings" / "too_narrow.yaml")

WIDE = """
name = "wide_base"
description = "a 0.40 m wide rectangular base"
mass_kg = 3.0
max_v_mps = 0.25
max_omega_radps = 1.5
control_period_s = 0.2
[footprint]
kind = "rect"
length_m = 0.35
width_m = 0.40
[lidar]
model = "generic 360"
beams = 24
samples_per_scan = 360
min_range_m = 0.15
max_range_m = 6.0
rate_hz = 10.0
noise_floor_m = 0.01
noise_fraction = 0.01
no_return = "max_range"
mount_xy_m = [0.0, 0.0]
mount_yaw_rad = 0.0
"""

NEED = (
    "it needs a gap of at least 0.48 m (the robot's width 0.40 m, wider than the object's "
    "0.30 m, plus 0.040 m on each side: min_clearance_m 0.240 m); the widest way passes about "
    "0.44 m"
)


def test_the_waffle_pi_follows_a_box_through_a_gap_narrower_than_its_circumscribed_disc() -> None:
    # Trials 0-3 with the shipped Waffle Pi model: 0 of 200 passed with the disc mask.
    r = tsd.evaluate(map=GAP, object="box:0.3", robot="tb3_waffle_pi", trials=4, keep_trials=True)
    assert r["successes"] >= 2, r
    assert all(t["failure"] != "collision" for t in r["trial_results"]), r["trial_results"]


def test_a_robot_wider_than_the_object_is_refused_naming_its_width(tmp_path: Path) -> None:
    robot = tmp_path / "wide.toml"
    robot.write_text(WIDE)
    with pytest.raises(tsd.PlanError) as e:
        tsd.evaluate(map=GAP, object="box:0.3", robot=str(robot), trials=1)
    assert NEED in str(e.value), e.value
    with pytest.raises(tsd.PlanError) as d:
        tsd.decompose(GAP, object="box:0.3", robot=str(robot))
    assert str(d.value) == str(e.value)
    with pytest.raises(tsd.PlanError) as t:
        tsd.TransportEnv(map=GAP, object="box:0.3", robot=str(robot), runner="buildings")
    assert NEED in str(t.value), t.value
    # The same box with the Waffle Pi (0.306 m wide, 0.386 m with its margins) plans.
    assert len(tsd.decompose(GAP, object="box:0.3", robot="tb3_waffle_pi").subgoals) >= 2
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    out = subprocess.run(
        [
            str(CLI),
            "eval",
            "--map",
            GAP,
            "--object",
            "box:0.3",
            "--robot",
            str(robot),
            "--trials",
            "1",
            "--no-picture",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode != 0
    assert str(e.value) in out.stderr, out.stderr
