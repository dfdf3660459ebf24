"""The push node's logic with no ROS import, shared by the ROS 1 node (:mod:`tsd.ros.push`) and
the ROS 2 adapter (:mod:`tsd.ros2.push`).

- The message conversions take any object with the fields of the ROS message (a rospy or
  rclpy message, a deserialized ``rosbags`` message): :func:`scan_of` (``sensor_msgs/LaserScan``),
  :func:`odom_of` (``nav_msgs/Odometry``), :func:`box_of` (``geometry_msgs/PoseStamped``).
  :func:`stamp_s` reads a ROS 1 stamp (``to_sec()``) and a ROS 2 one (``sec``, ``nanosec``).
- :class:`PushCore` is what the node does with them: it plans once from the box's start (the
  transport controller, ``tsd._tsd.Controller``: the same Rust runner as ``tsd eval``), acts on
  each scan once the poses of its time are in, and stops (zero velocity) on success, failure,
  stale inputs, a lost or jumping box pose (:class:`tsd.ros.safety.Watchdog`). What it
  publishes goes through an :class:`Outputs` the adapter provides.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from tsd.ros.safety import Watchdog
from tsd.ros.scan import LaserMount, ScanMessage, beams_from_scan

Pose2 = tuple[float, float, float]


def yaw_of(q: Any) -> float:
    """The yaw of a geometry_msgs/Quaternion, rad."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def stamp_s(header: Any) -> float:
    """A header's stamp, s: ROS 1's ``to_sec()``, or ROS 2's ``sec + nanosec / 1e9``."""
    st = header.stamp
    if hasattr(st, "to_sec"):
        return float(st.to_sec())
    return float(st.sec) + float(st.nanosec) * 1e-9


def pose2_of(pose: Any) -> Pose2:
    """``(x, y, yaw)`` of a geometry_msgs/Pose."""
    return (float(pose.position.x), float(pose.position.y), yaw_of(pose.orientation))


def scan_of(msg: Any) -> ScanMessage:
    """The fields of a sensor_msgs/LaserScan that the beams depend on."""
    return ScanMessage(
        msg.ranges,
        msg.angle_min,
        msg.angle_increment,
        msg.range_min,
        msg.range_max,
        stamp_s(msg.header),
    )


def odom_of(msg: Any) -> tuple[float, Pose2]:
    """A nav_msgs/Odometry's stamp and the robot's ``(x, y, yaw)``."""
    return (stamp_s(msg.header), pose2_of(msg.pose.pose))


def box_of(msg: Any) -> tuple[float, Pose2]:
    """A geometry_msgs/PoseStamped's stamp and the box's ``(x, y, yaw)``."""
    return (stamp_s(msg.header), pose2_of(msg.pose))


class Outputs(Protocol):
    """What a ROS adapter publishes for :class:`PushCore`."""

    def cmd(self, v: float, omega: float) -> None:
        """Publish a velocity on ``cmd_vel``."""

    def status(self, status: dict[str, Any]) -> None:
        """Publish the status (JSON on ``tsd/status``)."""

    def plan(self, points: list[tuple[float, float]], subgoals: list[tuple[float, float]]) -> None:
        """Publish the plan (the start, then the sub-goals) and the sub-goal markers."""


class PushCore:
    """The push node's state: inputs in (under :attr:`lock`), velocities and status out."""

    def __init__(
        self, args: dict[str, Any], out: Outputs, clock: Callable[[], float] = time.monotonic
    ) -> None:
        import tsd

        self.tsd = tsd
        self.args = args
        self.out = out
        self.clock = clock
        self.lock = threading.Lock()
        self.controller: Any = None
        self.outcome: str | None = None
        self.state = "waiting for the box's start"
        self.scan: ScanMessage | None = None
        self.scan_acted: float | None = None
        self.odom: tuple[float, Pose2] | None = None
        self.box: tuple[float, Pose2] | None = None
        self.start: tuple[float, float] | None = None
        self.latencies: list[float] = []
        self.scan_arrival = 0.0
        self.last: dict[str, Any] | None = None
        self.mount = LaserMount(*args["laser_mount"])
        self.watchdog = Watchdog(control_period_s=0.2, max_box_jump_m=args["max_box_jump"])

    # --- inputs (call under self.lock) ---------------------------------------------------
    def on_start(self, x: float, y: float) -> None:
        if self.start is None:
            self.start = (x, y)
            self.make_controller()

    def on_odom(self, odom: tuple[float, Pose2]) -> None:
        self.odom = odom
        self.watchdog.pose(self.clock())
        self.try_act()

    def on_box(self, box: tuple[float, Pose2]) -> None:
        self.box = box
        x, y = box[1][0], box[1][1]
        self.watchdog.box(self.clock(), x, y)
        if self.start is None and self.args["start"] is None:
            self.start = (x, y)
            self.make_controller()
        self.try_act()

    def on_scan(self, scan: ScanMessage) -> None:
        self.scan_arrival = self.clock()
        self.scan = scan
        self.watchdog.scan(self.scan_arrival)
        self.try_act()

    # --- planning --------------------------------------------------------------------------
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
                box_filter=a.get("box_filter"),
            )
        except self.tsd.TsdError as e:
            self.finish(f"failed: {e}")
            return
        c = self.controller
        self.watchdog = Watchdog(
            control_period_s=c.control_period, max_box_jump_m=a["max_box_jump"]
        )
        self.state = "running"
        self.publish_plan()
        self.out.status(self.status())

    def publish_plan(self) -> None:
        c = self.controller
        first = tuple(self.start or self.args["start"])
        subgoals = [(float(x), float(y)) for x, y in c.subgoals]
        self.out.plan([(float(first[0]), float(first[1]))] + subgoals, subgoals)

    # --- control ---------------------------------------------------------------------------
    def ready(self) -> bool:
        """Whether to act now: a new scan, and the odometry and box pose of its time (a
        simulated robot stamps all three alike), or at once on a real robot's older ones."""
        if self.controller is None or self.outcome is not None or self.scan is None:
            return False
        if self.scan_acted == self.scan.stamp or self.odom is None or self.box is None:
            return False
        t = self.scan.stamp
        if self.odom[0] < t - 1e-6 or self.box[0] < t - 1e-6:
            if self.clock() - self.scan_arrival < self.args["sync_wait"]:
                return False
        return True

    def try_act(self) -> None:
        """Act on the newest scan when :meth:`ready`: a stop, or the controller's command."""
        if not self.ready():
            return
        assert self.scan is not None and self.odom is not None and self.box is not None
        self.scan_acted = self.scan.stamp
        stop = self.watchdog.check(self.clock())
        if stop is not None:
            self.out.cmd(0.0, 0.0)
            self.state = f"stopped: {stop.value}"
            self.out.status(self.status())
            return
        c = self.controller
        lo, hi = c.lidar_range
        beams = beams_from_scan(self.scan, c.n_beams, lo, hi, self.mount)
        try:
            cmd = c.act(self.odom[1], self.box[1], beams.tolist())
        except self.tsd.TsdError as e:
            self.finish(f"failed: {e}")
            return
        self.out.cmd(cmd["v"], cmd["omega"])
        self.latencies.append(self.clock() - self.scan_arrival)
        self.state = "running"
        self.last = cmd
        if cmd["outcome"] is not None:
            self.finish(cmd["outcome"])
        else:
            if cmd["replanned"]:
                self.publish_plan()
            self.out.status(self.status())

    def watch(self) -> None:
        """The timer's check between scans: stop within one period of an input going stale."""
        with self.lock:
            if self.controller is None or self.outcome is not None:
                return
            stop = self.watchdog.check(self.clock())
            if stop is not None:
                self.out.cmd(0.0, 0.0)
                if self.state != f"stopped: {stop.value}":
                    self.state = f"stopped: {stop.value}"
                    self.out.status(self.status())

    def finish(self, outcome: str) -> None:
        self.outcome = outcome
        self.state = "done"
        self.out.cmd(0.0, 0.0)
        self.out.status(self.status())

    def status(self) -> dict[str, Any]:
        last = self.last or {}
        out: dict[str, Any] = {
            "state": self.state,
            "subgoal_index": last.get("subgoal_index", 0),
            "replans": last.get("replans", 0),
            "burst": last.get("burst", False),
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


def subgoal_markers(
    marker_array: Any, marker: Any, subgoals: list[tuple[float, float]], stamp: Any
) -> Any:
    """The sub-goals as a visualization_msgs/MarkerArray in ``map`` (an orange sphere each),
    built from the message classes given (ROS 1's genpy ones or rclpy's: both are
    default-constructible with settable fields); ``stamp`` is the message time of either."""
    arr = marker_array()
    for i, (x, y) in enumerate(subgoals):
        mk = marker()
        mk.header.frame_id = "map"
        mk.header.stamp = stamp
        mk.ns, mk.id, mk.type, mk.action = "tsd_subgoals", i, mk.SPHERE, mk.ADD
        mk.pose.position.x, mk.pose.position.y = float(x), float(y)
        mk.pose.orientation.w = 1.0
        mk.scale.x = mk.scale.y = mk.scale.z = 0.25
        mk.color.r, mk.color.g, mk.color.b, mk.color.a = 1.0, 0.5, 0.0, 0.9
        arr.markers.append(mk)
    return arr


def common_args(get: Callable[[str, Any], Any], prefix: str = "_") -> dict[str, Any]:
    """The push node's parameters both adapters read (``get(name, default)``; ``prefix`` is
    how errors name them: ``_goal`` for ROS 1's private params, ``goal`` for ROS 2's)."""
    from tsd.ros.params import ParamError, box_filter, number, point

    m = get("map", None)
    if m is None:
        raise ParamError(
            f"{prefix}map is required: a bundled map name, a map TOML or a ROS map YAML"
        )
    g = get("goal", None)
    if g is None:
        raise ParamError(
            f"{prefix}goal is required: the goal as X,Y in metres, e.g. {prefix}goal:=7.0,2.0"
        )
    start = get("start", None)
    mount = get("laser_mount", "0,0,0")
    parts = list(mount) if isinstance(mount, (list, tuple)) else str(mount).split(",")
    if len(parts) != 3:
        raise ParamError(f"{prefix}laser_mount:={mount!r}: expected X,Y,YAW (m, m, rad)")
    return {
        "map": str(m),
        "goal": point("goal", g, prefix),
        "start": None if start is None else point("start", start, prefix),
        "model": get("model", None),
        "robot": get("robot", None),
        "object": get("object", None),
        "runner": get("runner", "buildings"),
        "box_filter": box_filter("box_filter", get("box_filter", "off"), prefix),
        "max_box_jump": number("max_box_jump", get("max_box_jump", 0.3), 0.01, prefix),
        "sync_wait": number("sync_wait", get("sync_wait", 0.05), 0.0, prefix),
        "laser_mount": tuple(number("laser_mount", p, None, prefix) for p in parts),
    }
