"""The robot's alpha-beta filter on the box's estimated position: in the ROS nodes' controller
(``Controller(box_filter=...)``, ``_box_filter``) as in the simulator's ``realistic`` set."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tsd
from tsd.ros.params import BOX_FILTER_ON, ParamError, box_filter

ROOT = Path(__file__).resolve().parent.parent
DOOR_TURN = str(ROOT / "maps" / "buildings" / "door_turn.yaml")
ROBOT = (1.45, 1.38, 0.3)
BOX = np.array([2.0, 1.5])


def seen_box_errors(flt):
    """The controller's view of a standing box whose pose estimate has sigma 2 cm a period:
    the error of the position its observation shows, per period (m)."""
    m = tsd.load_map(DOOR_TURN)
    c = tsd._tsd.Controller(
        DOOR_TURN, tuple(m.box_start), tuple(m.goal), model="buildings12", box_filter=flt
    )
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(60):
        z = BOX + 0.02 * rng.standard_normal(2)
        c.act(ROBOT, (float(z[0]), float(z[1]), 0.7), [1.0] * c.n_beams)
        o = np.asarray(c.obs)
        d, cs, sn = o[24] * 10.0, o[25], o[26]
        a = ROBOT[2] + np.arctan2(sn, cs)
        est = np.array(ROBOT[:2]) + d * np.array([np.cos(a), np.sin(a)])
        errs.append(est - BOX)
    return np.array(errs[10:])  # after the filter settles


def test_the_controllers_box_filter_smooths_the_observed_box():
    raw = seen_box_errors(None)
    flt = seen_box_errors(BOX_FILTER_ON)
    s_raw, s_flt = raw.std(axis=0).mean(), flt.std(axis=0).mean()
    assert 0.015 < s_raw < 0.025, s_raw  # the observation shows each estimate as it comes
    assert s_flt < 0.65 * s_raw, (s_flt, s_raw)
    assert np.abs(flt.mean(axis=0)).max() < 0.01


def test_a_bad_box_filter_is_refused_with_the_field():
    m = tsd.load_map(DOOR_TURN)
    for flt, field in [((0.0, 0.1), "box_filter_beta"), ((1.5, 0.0), "box_filter_alpha")]:
        with pytest.raises(tsd.TsdError, match=field):
            tsd._tsd.Controller(
                DOOR_TURN, tuple(m.box_start), tuple(m.goal), model="buildings12", box_filter=flt
            )


def test_the_box_filter_parameter():
    assert box_filter("box_filter", "off") is None
    assert box_filter("box_filter", None) is None
    assert box_filter("box_filter", "on") == BOX_FILTER_ON == (0.3, 0.05)
    assert box_filter("box_filter", True) == BOX_FILTER_ON
    assert box_filter("box_filter", "0.5,0.1") == (0.5, 0.1)
    assert box_filter("box_filter", [0.4, 0.08], prefix="") == (0.4, 0.08)
    for bad, what in [
        ("2,0", "ALPHA"),
        ("0.3,-1", "BETA"),
        ("x,1", "numbers"),
        ("0.3", "ALPHA,BETA"),
    ]:
        with pytest.raises(ParamError, match=r"^_box_filter:=.*" + what):
            box_filter("box_filter", bad)


def test_both_nodes_read_the_box_filter_parameter():
    from tsd.ros import push as ros1
    from tsd.ros2 import push as ros2

    given = {"map": "maze", "goal": "7,2", "box_filter": "on"}
    r1 = ros1.read_args(type("R", (), {"get_param": lambda n, d: given.get(n[1:], d)}))
    assert r1["box_filter"] == BOX_FILTER_ON
    assert ros2.read_params(dict(given, box_filter="0.4,0.1").get)["box_filter"] == (0.4, 0.1)
    assert ros2.read_params({"map": "maze", "goal": "7,2"}.get)["box_filter"] is None
    bad = dict(given, box_filter="0.3,2")
    with pytest.raises(ParamError, match=r"^_box_filter:='0.3,2': BETA"):
        ros1.read_args(type("R", (), {"get_param": lambda n, d: bad.get(n[1:], d)}))
