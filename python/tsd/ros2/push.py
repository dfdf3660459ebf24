"""``python -m tsd.ros2.push``: the push node on ROS 2 (Humble, Jazzy), an rclpy adapter.

    python -m tsd.ros2.push --ros-args -p model:=buildings12 -p map:=MAP -p goal:="7.0,2.0"
        [-p robot:=NAME|FILE] [-p object:=SPEC] [-p cmd_vel_type:=TwistStamped|Twist]

The same node as ROS 1's :mod:`tsd.ros.push`, over the same ROS-free core
(:class:`tsd.ros.core.PushCore`): it subscribes to ``scan`` (sensor_msgs/LaserScan), ``odom``
(nav_msgs/Odometry), ``box_pose`` (geometry_msgs/PoseStamped) and ``tsd/start``
(geometry_msgs/PointStamped, optional), and publishes ``cmd_vel``, ``tsd/plan``
(nav_msgs/Path), ``tsd/subgoals`` (visualization_msgs/MarkerArray) and ``tsd/status``
(std_msgs/String, JSON). It stops the robot as the ROS 1 node does.

Parameters (ROS 2 parameters, any type where a list or a string would do: ``goal`` may be
``"7.0,2.0"`` or ``[7.0, 2.0]``): ``map`` and ``goal`` (required), ``model``, ``robot``,
``object``, ``runner``, ``start``, ``laser_mount`` (X,Y,YAW), ``max_box_jump``, ``sync_wait``,
and ``cmd_vel_type``: ``TwistStamped`` (what Jazzy's TurtleBot3 bringup expects) or ``Twist``
(Humble's); the default is ``Twist`` when ``$ROS_DISTRO`` is ``humble``, else ``TwistStamped``.

The inputs are subscribed with the sensor-data QoS (best effort, depth 5: it also matches
reliable publishers); ``tsd/plan``, ``tsd/subgoals`` and ``tsd/status`` are published
transient-local (latched), ``cmd_vel`` reliable with depth 1.

Everything but :func:`main` is free of rclpy: the message builders take a namespace of
message classes (:class:`Types`), so they run on rclpy's classes in the node and on
``rosbags``' in the tests.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from tsd.ros.core import (
    PushCore,
    box_of,
    common_args,
    odom_of,
    scan_of,
    stamp_s,
    subgoal_markers,
    yaw_of,
)
from tsd.ros.params import ParamError, choice

__all__ = [
    "PARAMS",
    "Ros2PushNode",
    "Types",
    "box_of",
    "main",
    "odom_of",
    "path_message",
    "default_cmd_vel_type",
    "read_params",
    "scan_of",
    "stamp_s",
    "string_message",
    "time_message",
    "twist_message",
    "yaw_of",
]

#: The node's parameters.
PARAMS = (
    "map",
    "goal",
    "model",
    "robot",
    "object",
    "runner",
    "start",
    "laser_mount",
    "max_box_jump",
    "sync_wait",
    "box_filter",
    "cmd_vel_type",
)

CMD_VEL_TYPES = ("TwistStamped", "Twist")


@dataclass(frozen=True)
class Types:
    """The ROS 2 message classes the adapter builds (rclpy's in the node, any others with the
    same fields and keyword constructors in tests)."""

    Time: Any
    Header: Any
    Vector3: Any
    Twist: Any
    TwistStamped: Any
    Point: Any
    Quaternion: Any
    Pose: Any
    PoseStamped: Any
    Path: Any
    String: Any


def default_cmd_vel_type(distro: str | None = None) -> str:
    """``Twist`` on Humble, ``TwistStamped`` elsewhere (Jazzy's TurtleBot3 bringup)."""
    d = os.environ.get("ROS_DISTRO", "") if distro is None else distro
    return "Twist" if d.strip().lower() == "humble" else "TwistStamped"


def read_params(value: Any) -> dict[str, Any]:
    """The node's parameters, checked; ``value(name)`` is a parameter's value, ``None`` when
    it is not set (rclpy's ``node.get_parameter(name).value`` of a parameter declared with no
    default)."""

    def get(name: str, default: Any) -> Any:
        v = value(name)
        return default if v is None or v == "" else v

    args = common_args(get, prefix="")
    kind = get("cmd_vel_type", None) or default_cmd_vel_type()
    args["cmd_vel_type"] = choice("cmd_vel_type", kind, CMD_VEL_TYPES, prefix="")
    args["twist_stamped"] = args["cmd_vel_type"] == "TwistStamped"
    return args


def time_message(t: Types, stamp_ns: int) -> Any:
    """A builtin_interfaces/Time of ``stamp_ns`` nanoseconds."""
    return t.Time(sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))


def twist_message(
    t: Types, v: float, omega: float, stamped: bool, stamp: Any, frame_id: str = "base_footprint"
) -> Any:
    """The ``cmd_vel`` message: a Twist, or a TwistStamped (``stamp``, a Time, in its header)."""
    tw = t.Twist(
        linear=t.Vector3(x=float(v), y=0.0, z=0.0),
        angular=t.Vector3(x=0.0, y=0.0, z=float(omega)),
    )
    if not stamped:
        return tw
    return t.TwistStamped(header=t.Header(stamp=stamp, frame_id=frame_id), twist=tw)


def path_message(t: Types, points: list[tuple[float, float]], stamp: Any) -> Any:
    """The plan as a nav_msgs/Path in ``map``: a pose per point, heading +x."""
    poses = [
        t.PoseStamped(
            header=t.Header(stamp=stamp, frame_id="map"),
            pose=t.Pose(
                position=t.Point(x=float(x), y=float(y), z=0.0),
                orientation=t.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )
        for x, y in points
    ]
    return t.Path(header=t.Header(stamp=stamp, frame_id="map"), poses=poses)


def string_message(t: Types, status: dict[str, Any]) -> Any:
    """The status as std_msgs/String JSON."""
    return t.String(data=json.dumps(status))


class Ros2PushNode:
    """The ROS 2 side: an rclpy node's publishers and subscriptions around a
    :class:`tsd.ros.core.PushCore` (made by :func:`main`)."""

    def __init__(self, node: Any, rclpy_mods: dict[str, Any], args: dict[str, Any]) -> None:
        self.node = node
        self.m = rclpy_mods
        self.t: Types = rclpy_mods["types"]
        self.args = args
        qos = rclpy_mods["qos"]
        cmd_type = self.t.TwistStamped if args["twist_stamped"] else self.t.Twist
        self.cmd_pub = node.create_publisher(cmd_type, "cmd_vel", 1)
        self.status_pub = node.create_publisher(self.t.String, "tsd/status", qos["latched"])
        self.plan_pub = node.create_publisher(self.t.Path, "tsd/plan", qos["latched"])
        self.marker_pub = node.create_publisher(
            rclpy_mods["MarkerArray"], "tsd/subgoals", qos["latched"]
        )
        self.core = PushCore(args, self)
        sensor = qos["sensor"]
        sub = node.create_subscription
        sub(rclpy_mods["PointStamped"], "tsd/start", self.on_start, qos["latched"])
        sub(rclpy_mods["Odometry"], "odom", self.on_odom, sensor)
        sub(self.t.PoseStamped, "box_pose", self.on_box, sensor)
        sub(rclpy_mods["LaserScan"], "scan", self.on_scan, sensor)
        self.status(self.core.status())

    def now(self) -> Any:
        return self.node.get_clock().now().to_msg()

    def on_start(self, msg: Any) -> None:
        with self.core.lock:
            self.core.on_start(msg.point.x, msg.point.y)

    def on_odom(self, msg: Any) -> None:
        with self.core.lock:
            self.core.on_odom(odom_of(msg))

    def on_box(self, msg: Any) -> None:
        with self.core.lock:
            self.core.on_box(box_of(msg))

    def on_scan(self, msg: Any) -> None:
        with self.core.lock:
            self.core.on_scan(scan_of(msg))

    # --- outputs (tsd.ros.core.Outputs) ----------------------------------------------------
    def cmd(self, v: float, omega: float) -> None:
        self.cmd_pub.publish(
            twist_message(self.t, v, omega, self.args["twist_stamped"], self.now())
        )

    def status(self, status: dict[str, Any]) -> None:
        self.status_pub.publish(string_message(self.t, status))

    def plan(self, points: list[tuple[float, float]], subgoals: list[tuple[float, float]]) -> None:
        stamp = self.now()
        self.plan_pub.publish(path_message(self.t, points, stamp))
        markers = subgoal_markers(self.m["MarkerArray"], self.m["Marker"], subgoals, stamp)
        self.marker_pub.publish(markers)


def _rclpy_modules() -> dict[str, Any]:
    """rclpy's QoS profiles and the message classes (imported here only)."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import (
        Point,
        PointStamped,
        Pose,
        PoseStamped,
        Quaternion,
        Twist,
        TwistStamped,
        Vector3,
    )
    from nav_msgs.msg import Odometry, Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Header, String
    from visualization_msgs.msg import Marker, MarkerArray

    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    types = Types(
        Time,
        Header,
        Vector3,
        Twist,
        TwistStamped,
        Point,
        Quaternion,
        Pose,
        PoseStamped,
        Path,
        String,
    )
    return {
        "types": types,
        "qos": {"latched": latched, "sensor": qos_profile_sensor_data},
        "PointStamped": PointStamped,
        "Odometry": Odometry,
        "LaserScan": LaserScan,
        "Marker": Marker,
        "MarkerArray": MarkerArray,
    }


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rcl_interfaces.msg import ParameterDescriptor

    try:  # Ctrl-C as KeyboardInterrupt, with the context still up to publish the last zero.
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except ImportError:
        rclpy.init(args=argv)
    node = rclpy.create_node("tsd_push")
    any_type = ParameterDescriptor(dynamic_typing=True)
    for name in PARAMS:
        node.declare_parameter(name, None, any_type)
    try:
        args = read_params(lambda n: node.get_parameter(n).value)
    except ParamError as e:
        node.get_logger().fatal(str(e))
        node.destroy_node()
        rclpy.shutdown()
        return 2
    push = Ros2PushNode(node, _rclpy_modules(), args)
    node.get_logger().info(f"tsd push node: cmd_vel as {args['cmd_vel_type']}")
    if args["start"] is not None:
        with push.core.lock:
            push.core.make_controller()

    def watch_loop() -> None:  # wall-clock (a node timer follows /clock under use_sim_time)
        while rclpy.ok():
            time.sleep(0.05)
            push.core.watch()

    threading.Thread(target=watch_loop, daemon=True).start()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        if rclpy.ok():
            push.cmd(0.0, 0.0)
            node.destroy_node()
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
