"""``python -m tsd.ros.sim``: a simulated robot to rehearse the push node with, over ROS 1.

    python -m tsd.ros.sim _map:=MAP _start:=X,Y _seed:=S [_robot:=NAME|FILE] [_object:=SPEC]
                          [_mode:=lockstep|realtime]

It steps tsd's world (the same rapier physics as ``tsd eval``) and publishes what the robot's
drivers would: ``/scan`` as the profile's real lidar (LDS-01: 360 samples, 0.0 where there is
no return), ``/odom`` (nav_msgs/Odometry), ``/tf`` (odom → base_footprint), ``/box_pose``
(geometry_msgs/PoseStamped, the box-pose source), ``/clock`` (sim time) and, latched,
``/tsd/start`` (the box's start, from which the push node plans as ``tsd eval`` does). It
follows ``/cmd_vel`` (Twist, or TwistStamped with ``_twist_stamped:=true``) within the
robot's v and ω limits (the firmware's clamp).

The box and the robot are placed by the evaluation protocol, trial seed ``_seed``: the box at
``_start`` jittered, the robot behind it relative to the plan's first sub-goal, which it reads
from the push node's latched ``/tsd/plan`` (or ``_toward:=X,Y``). So a transport here is
``tsd eval``'s trial ``_seed`` but for the lidar (binned from 360 samples instead of 24 rays).

Modes (``_mode``):

- ``lockstep`` (the default): sim time advances one control period once the controller has
  answered the last scan with a ``cmd_vel``, so a transport runs as fast as the two processes
  allow and the same every time;
- ``realtime``: the world steps every control period of wall time with the latest command (a
  rehearsal of the real robot's timing; a command older than two periods counts as zero).

The node exits when the transport ends: the push node's ``/tsd/status`` reports an outcome, or
the robot collides (it prints ``outcome: ...`` and a JSON summary line).
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from typing import Any

from tsd.ros import _rospath  # noqa: F401  (makes Debian's rospy importable)
from tsd.ros.params import ParamError, choice, flag, number, point


def quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


class SimNode:
    """The simulated robot's state and callbacks."""

    def __init__(self, rospy: Any, msgs: dict[str, Any], args: dict[str, Any]) -> None:
        import tsd

        self.rospy, self.msgs, self.args, self.tsd = rospy, msgs, args, tsd
        self.lock = threading.Condition()
        cfg = tsd._tsd.resolve_env_config(None, object=args["object"], robot=args["robot"])
        self.env = tsd._tsd.PushEnv(map=args["map"], config=cfg)
        profile = tsd._tsd.robot_profile(args["robot"])
        self.max_v = float(profile["max_v_mps"])
        self.max_w = float(profile["max_omega_radps"])
        lidar = profile["lidar"]
        self.samples = int(lidar["samples_per_scan"])
        self.lidar_min = float(lidar["min_range_m"])
        self.lidar_max = float(lidar["max_range_m"])
        self.no_return = lidar["no_return"]
        self.period = float(profile["control_period_s"])
        self.t = 0.0
        self.cmd = (0.0, 0.0)
        self.cmd_seq = 0
        self.cmd_t = -1.0
        self.published = 0
        self.placed = False
        self.outcome: str | None = None
        self.steps = 0
        self.toward = args["toward"]
        self.push_status: dict[str, Any] | None = None
        m = msgs
        self.clock_pub = rospy.Publisher("/clock", m["Clock"], queue_size=10)
        self.scan_pub = rospy.Publisher("scan", m["LaserScan"], queue_size=1)
        self.odom_pub = rospy.Publisher("odom", m["Odometry"], queue_size=1)
        self.box_pub = rospy.Publisher("box_pose", m["PoseStamped"], queue_size=1)
        self.tf_pub = rospy.Publisher("/tf", m["TFMessage"], queue_size=10)
        self.start_pub = rospy.Publisher("tsd/start", m["PointStamped"], queue_size=1, latch=True)
        twist = m["TwistStamped"] if args["twist_stamped"] else m["Twist"]
        rospy.Subscriber("cmd_vel", twist, self.on_cmd, queue_size=10)
        rospy.Subscriber("tsd/plan", m["Path"], self.on_plan, queue_size=1)
        rospy.Subscriber("tsd/status", m["String"], self.on_status, queue_size=10)

    def on_plan(self, msg: Any) -> None:
        with self.lock:
            if self.toward is None and len(msg.poses) >= 2:
                p = msg.poses[1].pose.position
                self.toward = (p.x, p.y)
                self.lock.notify_all()

    def on_status(self, msg: Any) -> None:
        try:
            s = json.loads(msg.data)
        except ValueError:
            return
        if "outcome" in s:
            with self.lock:
                if self.outcome is None:
                    self.outcome = s["outcome"]
                self.push_status = s
                self.lock.notify_all()

    def on_cmd(self, msg: Any) -> None:
        tw = msg.twist if self.args["twist_stamped"] else msg
        v, w = tw.linear.x, tw.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.rospy.logwarn(f"cmd_vel ({v}, {w}) is not finite: ignored (the robot stops)")
            v, w = 0.0, 0.0
        # The firmware's clamp to the robot's limits.
        v = max(-self.max_v, min(self.max_v, v))
        w = max(-self.max_w, min(self.max_w, w))
        with self.lock:
            self.cmd = (v, w)
            self.cmd_seq += 1
            self.cmd_t = time.monotonic()
            self.lock.notify_all()

    # --- publishing -----------------------------------------------------------------------
    def publish_state(self) -> None:
        m, rospy = self.msgs, self.rospy
        stamp = rospy.Time.from_sec(self.t)
        self.clock_pub.publish(m["Clock"](clock=stamp))
        info = self.env.info()
        rx, ry = info["robot_pos"]
        rh = info["robot_heading_rad"]
        bx, by = info["box_pos"]
        byaw = info["box_yaw_rad"]
        odom = m["Odometry"]()
        odom.header.stamp, odom.header.frame_id = stamp, "odom"
        odom.child_frame_id = "base_footprint"
        odom.pose.pose.position.x, odom.pose.pose.position.y = rx, ry
        q = quat(rh)
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = self.cmd
        tf = m["TransformStamped"]()
        tf.header.stamp, tf.header.frame_id = stamp, "odom"
        tf.child_frame_id = "base_footprint"
        tf.transform.translation.x, tf.transform.translation.y = rx, ry
        r = tf.transform.rotation
        r.x, r.y, r.z, r.w = q
        box = m["PoseStamped"]()
        box.header.stamp, box.header.frame_id = stamp, "odom"
        box.pose.position.x, box.pose.position.y = bx, by
        bo = box.pose.orientation
        bo.x, bo.y, bo.z, bo.w = quat(byaw)
        ranges = [float(x) for x in self.env.scan_beams(self.samples)]
        if self.no_return != "max_range":
            miss = 0.0 if self.no_return == "zero" else math.inf
            ranges = [miss if x >= self.lidar_max - 1e-4 else x for x in ranges]
        scan = m["LaserScan"]()
        scan.header.stamp, scan.header.frame_id = stamp, "base_scan"
        scan.angle_min = 0.0
        scan.angle_increment = 2.0 * math.pi / self.samples
        scan.angle_max = scan.angle_increment * (self.samples - 1)
        scan.scan_time = self.period
        scan.range_min, scan.range_max = self.lidar_min, self.lidar_max
        scan.ranges = ranges
        self.odom_pub.publish(odom)
        self.tf_pub.publish(m["TFMessage"](transforms=[tf]))
        self.box_pub.publish(box)
        self.scan_pub.publish(scan)
        self.published += 1

    # --- the loop -------------------------------------------------------------------------
    def place(self) -> bool:
        sx, sy = self.args["start"]
        msg = self.msgs["PointStamped"]()
        msg.header.frame_id = "map"
        msg.point.x, msg.point.y = sx, sy
        self.start_pub.publish(msg)
        with self.lock:
            while self.toward is None and not self.rospy.is_shutdown():
                self.lock.wait(0.1)
        if self.toward is None:
            return False
        self.env.place_for_transport(self.args["start"], self.toward, self.args["seed"])
        self.env.set_step_limit(None)
        self.placed = True
        return True

    def step(self, v: float, w: float) -> bool:
        _obs, _r, terminated, _trunc, info = self.env.step_command(v, w)
        self.t += self.period
        self.steps += 1
        if terminated and info["end_reason"] == "collision":
            self.outcome = self.outcome or "failed: collision (simulated robot touched a wall)"
            return False
        return True

    def run_lockstep(self) -> None:
        seen = self.cmd_seq
        self.publish_state()
        while not self.rospy.is_shutdown():
            with self.lock:
                while self.cmd_seq == seen and self.outcome is None:
                    self.lock.wait(0.5)
                    if self.rospy.is_shutdown():
                        return
                if self.outcome is not None:
                    return
                seen = self.cmd_seq
                v, w = self.cmd
            if not self.step(v, w):
                return
            self.publish_state()

    def run_realtime(self) -> None:
        next_t = time.monotonic()
        self.publish_state()
        while not self.rospy.is_shutdown() and self.outcome is None:
            next_t += self.period
            time.sleep(max(0.0, next_t - time.monotonic()))
            with self.lock:
                v, w = self.cmd
                if time.monotonic() - self.cmd_t > 2 * self.period:
                    v, w = 0.0, 0.0
            if not self.step(v, w):
                return
            self.publish_state()

    def summary(self) -> dict[str, Any]:
        info = self.env.info()
        return {
            "outcome": self.outcome,
            "steps": self.steps,
            "seed": self.args["seed"],
            "box": [float(v) for v in info["box_pos"]],
            "mode": self.args["mode"],
            "push_status": self.push_status,
        }


def read_args(rospy: Any) -> dict[str, Any]:
    def get(name: str, default: Any = None) -> Any:
        return rospy.get_param("~" + name, default)

    m = get("map")
    if m is None:
        raise ParamError("_map is required: a bundled map name, a map TOML or a ROS map YAML")
    s = get("start")
    if s is None:
        raise ParamError("_start is required: the box's start as X,Y in metres")
    toward = get("toward")
    seed = number("seed", get("seed", 0), lo=0)
    if seed != int(seed):
        raise ParamError(f"_seed:={seed!r}: expected a whole number")
    return {
        "map": str(m),
        "start": point("start", s),
        "toward": None if toward is None else point("toward", toward),
        "seed": int(seed),
        "robot": get("robot"),
        "object": get("object"),
        "mode": choice("mode", get("mode", "lockstep"), ("lockstep", "realtime")),
        "twist_stamped": flag("twist_stamped", get("twist_stamped", False)),
    }


def main() -> int:
    import rospy

    rospy.init_node("tsd_sim")
    # Sim time for every node on the master while the sim runs; put back as it was when the
    # sim ends (else later nodes on the master wait for a /clock nobody publishes).
    had_sim_time = rospy.has_param("/use_sim_time")
    before = rospy.get_param("/use_sim_time") if had_sim_time else None
    rospy.set_param("/use_sim_time", True)
    try:
        return _run(rospy)
    finally:
        try:
            if had_sim_time:
                rospy.set_param("/use_sim_time", before)
            else:
                rospy.delete_param("/use_sim_time")
        except Exception as e:  # the master is gone: nothing to put back
            print(f"tsd.ros.sim: /use_sim_time not restored: {e}", file=sys.stderr)


def _run(rospy: Any) -> int:
    from geometry_msgs.msg import PointStamped, PoseStamped, TransformStamped, Twist, TwistStamped
    from nav_msgs.msg import Odometry, Path
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    try:
        args = read_args(rospy)
    except ParamError as e:
        rospy.logfatal(str(e))
        return 2
    msgs = {
        "PointStamped": PointStamped,
        "PoseStamped": PoseStamped,
        "TransformStamped": TransformStamped,
        "Twist": Twist,
        "TwistStamped": TwistStamped,
        "Odometry": Odometry,
        "Path": Path,
        "Clock": Clock,
        "LaserScan": LaserScan,
        "String": String,
        "TFMessage": TFMessage,
    }
    try:
        node = SimNode(rospy, msgs, args)
    except Exception as e:  # a bad map, robot or object: say which, exit
        rospy.logfatal(f"tsd.ros.sim: {e}")
        return 2
    if not node.place():
        return 1
    try:
        if args["mode"] == "lockstep":
            node.run_lockstep()
        else:
            node.run_realtime()
    finally:
        print(f"outcome: {node.outcome}", flush=True)
        print(json.dumps(node.summary()), flush=True)
    return 0 if node.outcome is not None else 1


if __name__ == "__main__":
    sys.exit(main())
