"""The ROS 2 adapter's message handling (``tsd.ros2.push``) against ROS 2's message definitions.

rclpy cannot be installed from the package registries, so the messages are built and parsed
with ``rosbags`` (pure Python; its type stores hold Humble's and Jazzy's definitions): each
incoming message is serialized to CDR (ROS 2's wire format) and deserialized, then fed
through the adapter's conversions; the same data as a ROS 1 message (ROS 1's wire format,
parsed by Debian's genpy classes when rospy is installed, else by rosbags) goes through the
ROS 1 node's conversions; beams, poses, observations and commands must be equal. The
adapter's outgoing messages are serialized to CDR and parsed back. What this does not test
(rclpy's spin, QoS matching, parameter handling by rclpy, ...) is listed in docs/deploy.md.
"""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rosbags_typesys = pytest.importorskip(
    "rosbags.typesys", reason="rosbags (PyPI) missing: pip install 'tsd[ros2-test]'"
)
import tsd  # noqa: E402
from tsd.ros import push as ros1  # noqa: E402
from tsd.ros.params import ParamError  # noqa: E402
from tsd.ros.scan import LaserMount, beams_from_scan  # noqa: E402
from tsd.ros2 import push as ros2  # noqa: E402

Stores, get_typestore = rosbags_typesys.Stores, rosbags_typesys.get_typestore
ROS2_STORES = [Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY]
ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROOT = Path(__file__).resolve().parent.parent
DOOR_TURN = str(ROOT / "maps" / "buildings" / "door_turn.yaml")
STAMP = (12, 345_000_000)


def genpy_classes():
    """Debian's ROS 1 message classes (genpy), or None."""
    from tsd.ros import _rospath  # noqa: F401

    try:
        from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
    except ImportError:
        return None
    return {
        "sensor_msgs/msg/LaserScan": LaserScan,
        "nav_msgs/msg/Odometry": Odometry,
        "geometry_msgs/msg/PoseStamped": PoseStamped,
        "geometry_msgs/msg/Twist": Twist,
        "geometry_msgs/msg/TwistStamped": TwistStamped,
    }


GENPY = genpy_classes()


def cdr_round_trip(store, msg):
    raw = bytes(store.serialize_cdr(msg, msg.__msgtype__))
    return store.deserialize_cdr(raw, msg.__msgtype__)


def ros1_round_trip(msg):
    """``msg`` on ROS 1's wire, parsed by genpy's class when there is one, else by rosbags."""
    raw = bytes(ROS1.serialize_ros1(msg, msg.__msgtype__))
    if GENPY is not None:
        return GENPY[msg.__msgtype__]().deserialize(raw)
    return ROS1.deserialize_ros1(raw, msg.__msgtype__)


def header(store, frame, ros1=False):
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=STAMP[0], nanosec=STAMP[1])
    if ros1:
        return t["std_msgs/msg/Header"](seq=7, stamp=stamp, frame_id=frame)
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def lds02_ranges(n=250, seed=3):
    """An LDS-02-like scan: ranges of a room, some NaN / inf / 0 / beyond range_max."""
    rng = np.random.default_rng(seed)
    r = (0.3 + 3.0 * np.abs(np.sin(np.linspace(0, 7, n)))).astype(np.float32)
    for bad in (np.nan, np.inf, 0.0, 9.0):
        r[rng.choice(n, 12, replace=False)] = bad
    return r


def laser_scan(store, ranges, ros1=False):
    t = store.types
    n = ranges.size
    inc = 2 * math.pi / n
    return t["sensor_msgs/msg/LaserScan"](
        header=header(store, "base_scan", ros1),
        angle_min=-math.pi + 0.01,
        angle_max=-math.pi + 0.01 + inc * (n - 1),
        angle_increment=inc,
        time_increment=0.0,
        scan_time=0.2,
        range_min=0.12,
        range_max=8.0,
        ranges=ranges,
        intensities=np.zeros(n, dtype=np.float32),
    )


def pose(store, x, y, yaw):
    t = store.types
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
        ),
    )


def odometry(store, x, y, yaw, ros1=False):
    t = store.types
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return t["nav_msgs/msg/Odometry"](
        header=header(store, "odom", ros1),
        child_frame_id="base_footprint",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose(store, x, y, yaw), covariance=np.zeros(36)
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
            covariance=np.zeros(36),
        ),
    )


def pose_stamped(store, x, y, yaw, ros1=False):
    return store.types["geometry_msgs/msg/PoseStamped"](
        header=header(store, "map", ros1), pose=pose(store, x, y, yaw)
    )


def types_of(store) -> ros2.Types:
    t = store.types
    return ros2.Types(
        Time=t["builtin_interfaces/msg/Time"],
        Header=t["std_msgs/msg/Header"],
        Vector3=t["geometry_msgs/msg/Vector3"],
        Twist=t["geometry_msgs/msg/Twist"],
        TwistStamped=t["geometry_msgs/msg/TwistStamped"],
        Point=t["geometry_msgs/msg/Point"],
        Quaternion=t["geometry_msgs/msg/Quaternion"],
        Pose=t["geometry_msgs/msg/Pose"],
        PoseStamped=t["geometry_msgs/msg/PoseStamped"],
        Path=t["nav_msgs/msg/Path"],
        String=t["std_msgs/msg/String"],
    )


# --- incoming ----------------------------------------------------------------------------------
@pytest.mark.parametrize("store", ROS2_STORES, ids=lambda s: s.value)
def test_a_cdr_laser_scan_gives_the_ros1_nodes_beams(store):
    ts = get_typestore(store)
    ranges = lds02_ranges()
    got2 = ros2.scan_of(cdr_round_trip(ts, laser_scan(ts, ranges)))
    got1 = ros1.scan_of(ros1_round_trip(laser_scan(ROS1, ranges, ros1=True)))
    assert got2.stamp == pytest.approx(12.345, abs=1e-9)
    assert got1.stamp == pytest.approx(12.345, abs=1e-9)
    assert len(got2.ranges) == len(got1.ranges) == 250
    for mount in (LaserMount(), LaserMount(-0.05, 0.0, math.pi)):
        b2 = beams_from_scan(got2, 24, 0.12, 3.5, mount)
        b1 = beams_from_scan(got1, 24, 0.12, 3.5, mount)
        assert np.array_equal(b1, b2)
        # Not vacuous: the beams see the room at many ranges.
        assert len(set(b2.tolist())) > 12 and float(b2.min()) < 0.5
    # The ranges survive CDR bit for bit (float32), NaN and inf included.
    assert np.array_equal(np.asarray(got2.ranges), ranges, equal_nan=True)


@pytest.mark.parametrize("store", ROS2_STORES, ids=lambda s: s.value)
def test_cdr_odometry_and_box_pose_give_the_ros1_nodes_observation(store):
    ts = get_typestore(store)
    m = tsd.load_map(DOOR_TURN)
    start, goal = tuple(float(v) for v in m.box_start), tuple(float(v) for v in m.goal)
    robot, box = (1.45, 1.38, 0.3), (2.0, 1.5, 0.7)
    odom2 = ros2.odom_of(cdr_round_trip(ts, odometry(ts, *robot)))
    box2 = ros2.box_of(cdr_round_trip(ts, pose_stamped(ts, *box)))
    odom1 = ros1.odom_of(ros1_round_trip(odometry(ROS1, *robot, ros1=True)))
    box1 = ros1.box_of(ros1_round_trip(pose_stamped(ROS1, *box, ros1=True)))
    assert odom2 == odom1 and box2 == box1
    assert odom2[0] == pytest.approx(12.345, abs=1e-9)
    assert odom2[1] == pytest.approx(robot, abs=1e-12)
    assert box2[1] == pytest.approx(box, abs=1e-12)
    beams = beams_from_scan(ros2.scan_of(cdr_round_trip(ts, laser_scan(ts, lds02_ranges()))))
    outs = []
    for odom, bx in ((odom2, box2), (odom1, box1)):
        c = tsd._tsd.Controller(DOOR_TURN, start, goal, model="buildings12")
        cmd = c.act(odom[1], bx[1], beams.tolist())
        outs.append((list(c.obs), cmd["v"], cmd["omega"], cmd["action"]))
    assert outs[0] == outs[1]
    assert len(outs[0][0]) > 24  # beams and poses


# --- outgoing ----------------------------------------------------------------------------------
@pytest.mark.parametrize("store", ROS2_STORES, ids=lambda s: s.value)
@pytest.mark.parametrize("stamped", [False, True], ids=["Twist", "TwistStamped"])
def test_the_adapters_cmd_vel_parses_back_from_cdr(store, stamped):
    ts = get_typestore(store)
    t = types_of(ts)
    stamp = ros2.time_message(t, 12_345_000_000)
    msg = ros2.twist_message(t, 0.3, -1.0, stamped, stamp)
    kind = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
    assert msg.__msgtype__ == kind
    raw = bytes(ts.serialize_cdr(msg, kind))
    back = ts.deserialize_cdr(raw, kind)
    tw = back.twist if stamped else back
    assert (tw.linear.x, tw.linear.y, tw.linear.z) == (0.3, 0.0, 0.0)
    assert (tw.angular.x, tw.angular.y, tw.angular.z) == (0.0, 0.0, -1.0)
    if stamped:
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == STAMP
        assert back.header.frame_id == "base_footprint"
    else:
        # CDR by hand: the little-endian encapsulation header, then six float64.
        assert raw[:4] == b"\x00\x01\x00\x00"
        assert struct.unpack("<6d", raw[4:]) == (0.3, 0.0, 0.0, 0.0, 0.0, -1.0)


@pytest.mark.skipif(GENPY is None, reason="ROS 1 (Debian's python3-geometry-msgs) missing")
@pytest.mark.parametrize("stamped", [False, True], ids=["Twist", "TwistStamped"])
def test_the_adapters_cmd_vel_carries_what_the_ros1_node_publishes(stamped):
    """The ROS 1 node's ``cmd`` (genpy's classes) and the adapter's, for the controller's
    command: the same velocities."""
    m = tsd.load_map(DOOR_TURN)
    c = tsd._tsd.Controller(DOOR_TURN, tuple(m.box_start), tuple(m.goal), model="buildings12")
    cmd = c.act((1.45, 1.38, 0.3), (2.0, 1.5, 0.7), [1.0] * c.n_beams)
    sent = []

    class Pub:
        publish = sent.append

    class Clock:
        @staticmethod
        def now():
            import rospy

            return rospy.Time(*STAMP)

    node = ros1.PushNode.__new__(ros1.PushNode)
    node.msgs = {"Twist": GENPY["geometry_msgs/msg/Twist"]}
    node.msgs["TwistStamped"] = GENPY["geometry_msgs/msg/TwistStamped"]
    node.args, node.cmd_pub = {"twist_stamped": stamped}, Pub()
    node.rospy = type("R", (), {"Time": Clock})
    node.cmd(cmd["v"], cmd["omega"])
    one = sent[0].twist if stamped else sent[0]
    ts = get_typestore(Stores.ROS2_JAZZY)
    msg = ros2.twist_message(types_of(ts), cmd["v"], cmd["omega"], stamped, None)
    back = cdr_round_trip(ts, msg) if not stamped else None
    two = back if back is not None else msg.twist
    assert (one.linear.x, one.angular.z) == (two.linear.x, two.angular.z)
    assert (one.linear.x, one.angular.z) == (cmd["v"], cmd["omega"])
    assert cmd["v"] != 0.0 or cmd["omega"] != 0.0


@pytest.mark.parametrize("store", ROS2_STORES, ids=lambda s: s.value)
def test_the_adapters_plan_and_status_parse_back_from_cdr(store):
    ts = get_typestore(store)
    t = types_of(ts)
    pts = [(2.0, 1.5), (2.0, 3.5), (10.5, 5.05)]
    path = cdr_round_trip(ts, ros2.path_message(t, pts, ros2.time_message(t, 5)))
    assert path.header.frame_id == "map" and path.header.stamp.nanosec == 5
    assert [(p.pose.position.x, p.pose.position.y) for p in path.poses] == pts
    assert all(p.pose.orientation.w == 1.0 for p in path.poses)
    status = {"state": "done", "outcome": "success", "steps": 12}
    back = cdr_round_trip(ts, ros2.string_message(t, status))
    import json

    assert json.loads(back.data) == status


# --- parameters and imports ----------------------------------------------------------------------
def test_the_parameters_are_read_and_checked():
    given = {"map": "maze", "goal": [7.0, 2.0], "cmd_vel_type": "Twist", "laser_mount": "0,0,3.14"}
    args = ros2.read_params(given.get)
    assert args["goal"] == (7.0, 2.0) and args["map"] == "maze"
    assert args["twist_stamped"] is False and args["laser_mount"] == (0.0, 0.0, 3.14)
    assert args["max_box_jump"] == 0.3 and args["runner"] == "buildings"
    assert args["box_filter"] is None  # the pose as observed unless asked
    assert ros2.read_params(dict(given, box_filter="on").get)["box_filter"] == (0.3, 0.05)
    assert "box_filter" in ros2.PARAMS
    assert ros2.read_params({"map": "maze", "goal": "7,2"}.get)["goal"] == (7.0, 2.0)
    assert ros2.default_cmd_vel_type("humble") == "Twist"
    assert ros2.default_cmd_vel_type("jazzy") == "TwistStamped"
    with pytest.raises(ParamError, match="goal is required"):
        ros2.read_params({"map": "maze"}.get)
    with pytest.raises(ParamError, match=r"^goal:='7,x': X and Y must be numbers"):
        ros2.read_params({"map": "maze", "goal": "7,x"}.get)
    # The ROS 1 node names its private params with the underscore.
    ros1_given = {"map": "maze", "goal": "7,x"}
    with pytest.raises(ParamError, match=r"^_goal:='7,x'"):
        ros1.read_args(type("R", (), {"get_param": lambda n, d: ros1_given.get(n[1:], d)}))
    with pytest.raises(ParamError, match="^cmd_vel_type:='Twisty'"):
        ros2.read_params({"map": "maze", "goal": "7,2", "cmd_vel_type": "Twisty"}.get)


def test_the_adapter_imports_without_rclpy():
    code = "import sys, tsd.ros2.push; assert 'rclpy' not in sys.modules; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
