"""``python -m tsd.ros.push``: the ROS 1 node that pushes the box to a goal.

    python -m tsd.ros.push _model:=NAME _map:=MAP _goal:=X,Y [_robot:=NAME|FILE] [_object:=SPEC]

It subscribes to ``/scan`` (sensor_msgs/LaserScan), ``/odom`` (nav_msgs/Odometry) and
``/box_pose`` (geometry_msgs/PoseStamped, from a tag or motion-capture node), and publishes
``/cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``_twist_stamped:=true``), the plan
``/tsd/plan`` (nav_msgs/Path, latched, for RViz), its sub-goals ``/tsd/subgoals``
(visualization_msgs/MarkerArray) and ``/tsd/status`` (std_msgs/String, JSON: ``state``,
``subgoal_index``, ``replans``, ``steps``, and at the end ``outcome``: ``"success"`` or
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
import math
import sys
import threading
import time
from typing import Any

from tsd.ros import _rospath  # noqa: F401  (makes Debian's rospy importable)
from tsd.ros.params import ParamError, flag, number, point
from tsd.ros.safety import Watchdog
from tsd.ros.scan import LaserMount, ScanMessage, beams_from_scan


def yaw_of(q: Any) -> float:
    """The yaw of a geometry_msgs/Quaternion, rad."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def stamp_s(header: Any) -> float:
    return header.stamp.to_sec()


class PushNode:
    """The node's state and callbacks (rospy is imported by :func:`main`)."""

    def __init__(self, rospy: Any, msgs: dict[str, Any], args: dict[str, Any]) -> None:
        import tsd

        self.rospy = rospy
        self.msgs = msgs
        self.args = args
        self.tsd = tsd
        self.lock = threading.Lock()
        self.controller: Any = None
        self.outcome: str | None = None
        self.state = "waiting for the box's start"
        self.scan: ScanMessage | None = None
        self.scan_acted: float | None = None
        self.odom: tuple[float, tuple[float, float, float]] | None = None
        self.box: tuple[float, tuple[float, float, float]] | None = None
        self.start: tuple[float, float] | None = None
        self.latencies: list[float] = []
        self.scan_arrival = 0.0
        period = 0.2
        self.watchdog = Watchdog(control_period_s=period, max_box_jump_m=args["max_box_jump"])
        twist = msgs["TwistStamped"] if args["twist_stamped"] else msgs["Twist"]
        self.cmd_pub = rospy.Publisher("cmd_vel", twist, queue_size=1)
        self.status_pub = rospy.Publisher("tsd/status", msgs["String"], queue_size=10, latch=True)
        self.plan_pub = rospy.Publisher("tsd/plan", msgs["Path"], queue_size=1, latch=True)
        self.marker_pub = rospy.Publisher(
            "tsd/subgoals", msgs["MarkerArray"], queue_size=1, latch=True
        )
        rospy.Subscriber("tsd/start", msgs["PointStamped"], self.on_start, queue_size=1)
        rospy.Subscriber("odom", msgs["Odometry"], self.on_odom, queue_size=1)
        rospy.Subscriber("box_pose", msgs["PoseStamped"], self.on_box, queue_size=1)
        rospy.Subscriber("scan", msgs["LaserScan"], self.on_scan, queue_size=1)
        self.publish_status()

    # --- inputs ---------------------------------------------------------------------------
    def on_start(self, msg: Any) -> None:
        with self.lock:
            if self.start is None:
                self.start = (msg.point.x, msg.point.y)
                self.make_controller()

    def on_odom(self, msg: Any) -> None:
        p = msg.pose.pose
        with self.lock:
            self.odom = (stamp_s(msg.header), (p.position.x, p.position.y, yaw_of(p.orientation)))
            self.watchdog.pose(time.monotonic())
            self.try_act()

    def on_box(self, msg: Any) -> None:
        p = msg.pose
        with self.lock:
            self.box = (stamp_s(msg.header), (p.position.x, p.position.y, yaw_of(p.orientation)))
            self.watchdog.box(time.monotonic(), p.position.x, p.position.y)
            if self.start is None and self.args["start"] is None:
                self.start = (p.position.x, p.position.y)
                self.make_controller()
            self.try_act()

    def on_scan(self, msg: Any) -> None:
        with self.lock:
            self.scan_arrival = time.monotonic()
            self.scan = ScanMessage(
                msg.ranges,
                msg.angle_min,
                msg.angle_increment,
                msg.range_min,
                msg.range_max,
                stamp_s(msg.header),
            )
            self.watchdog.scan(self.scan_arrival)
            self.try_act()

    # --- planning -------------------------------------------------------------------------
    def make_controller(self) -> None:
        a = self.args
        start = a["start"] or self.start
        try:
            self.controller = self.tsd._tsd.Controller(
                a["map"],
                start,
                a["goal"],
                model=a["model"],
                robot=a["robot"],
                object=a["object"],
                runner=a["runner"],
            )
        except self.tsd.TsdError as e:
            self.finish(f"failed: {e}")
            return
        c = self.controller
        self.watchdog = Watchdog(
            control_period_s=c.control_period, max_box_jump_m=a["max_box_jump"]
        )
        self.mount = LaserMount(*a["laser_mount"])
        self.state = "running"
        self.publish_plan()
        self.publish_status()

    def publish_plan(self) -> None:
        m, c = self.msgs, self.controller
        now = self.rospy.Time.now()
        path = m["Path"]()
        path.header.frame_id = "map"
        path.header.stamp = now
        pts = [tuple(self.start or self.args["start"])] + [tuple(p) for p in c.subgoals]
        for x, y in pts:
            ps = m["PoseStamped"]()
            ps.header.frame_id = "map"
            ps.header.stamp = now
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            ps.pose.orientation.w = 1.0
            path.poses.append(ps)
        self.plan_pub.publish(path)
        arr = m["MarkerArray"]()
        for i, (x, y) in enumerate(c.subgoals):
            mk = m["Marker"]()
            mk.header.frame_id = "map"
            mk.header.stamp = now
            mk.ns, mk.id, mk.type, mk.action = "tsd_subgoals", i, mk.SPHERE, mk.ADD
            mk.pose.position.x, mk.pose.position.y = float(x), float(y)
            mk.pose.orientation.w = 1.0
            mk.scale.x = mk.scale.y = mk.scale.z = 0.25
            mk.color.r, mk.color.g, mk.color.b, mk.color.a = 1.0, 0.5, 0.0, 0.9
            arr.markers.append(mk)
        self.marker_pub.publish(arr)

    # --- control --------------------------------------------------------------------------
    def try_act(self) -> None:
        """Act on the newest scan once the odometry and the box pose of its time are in (a
        simulated robot stamps all three alike), or at once on a real robot's older ones."""
        if self.controller is None or self.outcome is not None or self.scan is None:
            return
        if self.scan_acted == self.scan.stamp or self.odom is None or self.box is None:
            return
        t = self.scan.stamp
        if self.odom[0] < t - 1e-6 or self.box[0] < t - 1e-6:
            if time.monotonic() - self.scan_arrival < self.args["sync_wait"]:
                return
        self.scan_acted = t
        stop = self.watchdog.check(time.monotonic())
        if stop is not None:
            self.publish_cmd(0.0, 0.0)
            self.state = f"stopped: {stop.value}"
            self.publish_status()
            return
        c = self.controller
        lo, hi = c.lidar_range
        beams = beams_from_scan(self.scan, c.n_beams, lo, hi, self.mount)
        try:
            cmd = c.act(self.odom[1], self.box[1], beams.tolist())
        except self.tsd.TsdError as e:
            self.finish(f"failed: {e}")
            return
        self.publish_cmd(cmd["v"], cmd["omega"])
        self.latencies.append(time.monotonic() - self.scan_arrival)
        self.state = "running"
        self.last = cmd
        if cmd["outcome"] is not None:
            self.finish(cmd["outcome"])
        else:
            if cmd["replanned"]:
                self.publish_plan()
            self.publish_status()

    def watch(self, _event: Any) -> None:
        """The timer's check between scans: stop within one period of an input going stale."""
        with self.lock:
            if self.controller is None or self.outcome is not None:
                return
            stop = self.watchdog.check(time.monotonic())
            if stop is not None:
                self.publish_cmd(0.0, 0.0)
                if self.state != f"stopped: {stop.value}":
                    self.state = f"stopped: {stop.value}"
                    self.publish_status()

    def publish_cmd(self, v: float, omega: float) -> None:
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

    def finish(self, outcome: str) -> None:
        self.outcome = outcome
        self.state = "done"
        self.publish_cmd(0.0, 0.0)
        self.publish_status()

    def status(self) -> dict[str, Any]:
        last = getattr(self, "last", None) or {}
        out: dict[str, Any] = {
            "state": self.state,
            "subgoal_index": last.get("subgoal_index", 0),
            "replans": last.get("replans", 0),
            "steps": last.get("steps", 0),
        }
        if self.outcome is not None:
            out["outcome"] = self.outcome
            lat = sorted(self.latencies)
            if lat:
                out["latency_ms"] = {
                    "median": 1000 * lat[len(lat) // 2],
                    "p99": 1000 * lat[min(len(lat) - 1, int(0.99 * len(lat)))],
                    "n": len(lat),
                }
        return out

    def publish_status(self) -> None:
        self.status_pub.publish(self.msgs["String"](data=json.dumps(self.status())))


def read_args(rospy: Any) -> dict[str, Any]:
    def get(name: str, default: Any = None) -> Any:
        return rospy.get_param("~" + name, default)

    m = get("map")
    if m is None:
        raise ParamError("_map is required: a bundled map name, a map TOML or a ROS map YAML")
    g = get("goal")
    if g is None:
        raise ParamError("_goal is required: the goal as X,Y in metres, e.g. _goal:=7.0,2.0")
    start = get("start")
    mount = get("laser_mount", "0,0,0")
    parts = str(mount).split(",")
    if len(parts) != 3:
        raise ParamError(f"_laser_mount:={mount!r}: expected X,Y,YAW (m, m, rad)")
    return {
        "map": str(m),
        "goal": point("goal", g),
        "start": None if start is None else point("start", start),
        "model": get("model"),
        "robot": get("robot"),
        "object": get("object"),
        "runner": get("runner", "buildings"),
        "twist_stamped": flag("twist_stamped", get("twist_stamped", False)),
        "max_box_jump": number("max_box_jump", get("max_box_jump", 0.3), lo=0.01),
        "sync_wait": number("sync_wait", get("sync_wait", 0.05), lo=0.0),
        "laser_mount": tuple(number("laser_mount", p) for p in parts),
    }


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
    rospy.on_shutdown(lambda: node.publish_cmd(0.0, 0.0))
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
