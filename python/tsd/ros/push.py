"""``python -m tsd.ros.push``: the ROS 1 node that pushes the box to a goal.

    python -m tsd.ros.push _model:=NAME _map:=MAP _goal:=X,Y [_robot:=NAME|FILE] [_object:=SPEC]

It subscribes to ``/scan`` (sensor_msgs/LaserScan), ``/odom`` (nav_msgs/Odometry) and
``/box_pose`` (geometry_msgs/PoseStamped, from a tag or motion-capture node), and publishes
``/cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``_twist_stamped:=true``), the plan
``/tsd/plan`` (nav_msgs/Path, latched, for RViz), its sub-goals ``/tsd/subgoals``
(visualization_msgs/MarkerArray) and ``/tsd/status`` (std_msgs/String, JSON: ``state``,
``subgoal_index``, ``replans``, ``burst`` (the command is a recovery burst's random allowed
action, not the policy's), ``steps``, and at the end ``outcome``: ``"success"`` or
``"failed: <reason>"``).

It plans once, from the box's start (the latched ``/tsd/start`` a simulated robot publishes,
else the first ``/box_pose``) to ``_goal``, as ``tsd eval`` plans; then, for each scan, it
bins the scan into the model's beams (:mod:`tsd.ros.scan`), and the transport controller
(``tsd._tsd.Controller``: the same Rust runner as ``tsd eval``, on the observed poses) picks
the action. It publishes zero velocity on success or failure, when the scan or the odometry is
older than two control periods, when the box pose is lost or jumps (:mod:`tsd.ros.safety`),
and on shutdown.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from typing import Any

from tsd.ros import _rospath  # noqa: F401  (makes Debian's rospy importable)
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
from tsd.ros.params import ParamError, flag

__all__ = ["PushNode", "main", "read_args", "stamp_s", "yaw_of"]


class PushNode:
    """The ROS 1 side of the node: rospy's publishers and subscribers around a
    :class:`tsd.ros.core.PushCore` (rospy is imported by :func:`main`)."""

    def __init__(self, rospy: Any, msgs: dict[str, Any], args: dict[str, Any]) -> None:
        self.rospy = rospy
        self.msgs = msgs
        self.args = args
        twist = msgs["TwistStamped"] if args["twist_stamped"] else msgs["Twist"]
        self.cmd_pub = rospy.Publisher("cmd_vel", twist, queue_size=1)
        self.status_pub = rospy.Publisher("tsd/status", msgs["String"], queue_size=10, latch=True)
        self.plan_pub = rospy.Publisher("tsd/plan", msgs["Path"], queue_size=1, latch=True)
        self.marker_pub = rospy.Publisher(
            "tsd/subgoals", msgs["MarkerArray"], queue_size=1, latch=True
        )
        self.core = PushCore(args, self)
        self.lock = self.core.lock
        rospy.Subscriber("tsd/start", msgs["PointStamped"], self.on_start, queue_size=1)
        rospy.Subscriber("odom", msgs["Odometry"], self.on_odom, queue_size=1)
        rospy.Subscriber("box_pose", msgs["PoseStamped"], self.on_box, queue_size=1)
        rospy.Subscriber("scan", msgs["LaserScan"], self.on_scan, queue_size=1)
        self.status(self.core.status())

    # --- inputs ---------------------------------------------------------------------------
    def on_start(self, msg: Any) -> None:
        with self.lock:
            self.core.on_start(msg.point.x, msg.point.y)

    def on_odom(self, msg: Any) -> None:
        with self.lock:
            self.core.on_odom(odom_of(msg))

    def on_box(self, msg: Any) -> None:
        with self.lock:
            self.core.on_box(box_of(msg))

    def on_scan(self, msg: Any) -> None:
        with self.lock:
            self.core.on_scan(scan_of(msg))

    def make_controller(self) -> None:
        self.core.make_controller()

    def watch(self, _event: Any) -> None:
        self.core.watch()

    # --- outputs (tsd.ros.core.Outputs) ----------------------------------------------------
    def plan(self, points: list[tuple[float, float]], subgoals: list[tuple[float, float]]) -> None:
        m = self.msgs
        now = self.rospy.Time.now()
        path = m["Path"]()
        path.header.frame_id = "map"
        path.header.stamp = now
        for x, y in points:
            ps = m["PoseStamped"]()
            ps.header.frame_id = "map"
            ps.header.stamp = now
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            ps.pose.orientation.w = 1.0
            path.poses.append(ps)
        self.plan_pub.publish(path)
        self.marker_pub.publish(subgoal_markers(m["MarkerArray"], m["Marker"], subgoals, now))

    def cmd(self, v: float, omega: float) -> None:
        m = self.msgs
        if self.args["twist_stamped"]:
            msg = m["TwistStamped"]()
            msg.header.stamp = self.rospy.Time.now()
            msg.header.frame_id = "base_footprint"
            tw = msg.twist
        else:
            msg = m["Twist"]()
            tw = msg
        tw.linear.x = float(v)
        tw.angular.z = float(omega)
        self.cmd_pub.publish(msg)

    def status(self, status: dict[str, Any]) -> None:
        self.status_pub.publish(self.msgs["String"](data=json.dumps(status)))


def read_args(rospy: Any) -> dict[str, Any]:
    """The node's private params (``_map``, ``_goal``, ...), checked."""

    def get(name: str, default: Any = None) -> Any:
        return rospy.get_param("~" + name, default)

    args = common_args(get, prefix="_")
    args["twist_stamped"] = flag("twist_stamped", get("twist_stamped", False))
    return args


def main() -> int:
    import rospy
    from geometry_msgs.msg import PointStamped, PoseStamped, Twist, TwistStamped
    from nav_msgs.msg import Odometry, Path
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker, MarkerArray

    rospy.init_node("tsd_push")
    try:
        args = read_args(rospy)
    except ParamError as e:
        rospy.logfatal(str(e))
        return 2
    msgs = {
        "PointStamped": PointStamped,
        "PoseStamped": PoseStamped,
        "Twist": Twist,
        "TwistStamped": TwistStamped,
        "Odometry": Odometry,
        "Path": Path,
        "LaserScan": LaserScan,
        "String": String,
        "Marker": Marker,
        "MarkerArray": MarkerArray,
    }
    node = PushNode(rospy, msgs, args)
    if args["start"] is not None:
        with node.lock:
            node.make_controller()

    # A wall-clock watch (a rospy.Timer follows /clock, which stops when the robot does).
    def watch_loop() -> None:
        while not rospy.is_shutdown():
            time.sleep(0.05)
            node.watch(None)

    threading.Thread(target=watch_loop, daemon=True).start()
    rospy.on_shutdown(lambda: node.cmd(0.0, 0.0))
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
