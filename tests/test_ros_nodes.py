"""The ROS 1 nodes closed loop over a real ROS master: ``tsd.ros.sim`` and ``tsd.ros.push``.

A master (``rosmaster --core``) is started on a free loopback port; the two nodes are started
exactly as docs/deploy.md writes them, in either order, in lockstep mode; each transport's
outcome must equal ``tsd.evaluate``'s for the same trial seed with the same runner (the step
counts may differ: the node bins a 360-sample LDS-01 scan into the model's beams, the
evaluation casts 24 rays). Everything started is stopped. Skipped when Debian's rospy is not
installed (``.ci/run`` installs it).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest
import tsd
from tsd.ros import _rospath  # noqa: F401

rospy = pytest.importorskip("rospy", reason="ROS 1 (Debian's ros-core, python3-rospy) missing")

ROOT = Path(__file__).resolve().parent.parent
DOOR_TURN = str(ROOT / "maps" / "buildings" / "door_turn.yaml")
TB3 = str(ROOT / "maps" / "ros" / "turtlebot3_world.yaml")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def master():
    if subprocess.run(["which", "rosmaster"], capture_output=True).returncode != 0:
        pytest.skip("rosmaster not installed")
    port = free_port()
    env = dict(os.environ)
    env.update(
        ROS_MASTER_URI=f"http://127.0.0.1:{port}",
        ROS_IP="127.0.0.1",
        ROS_HOME=str(Path(os.environ.get("TMPDIR", "/tmp")) / f"tsd-ros-{port}"),
    )
    env.pop("ROS_HOSTNAME", None)
    proc = subprocess.Popen(
        ["rosmaster", "--core", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 20
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.1)
    else:
        proc.kill()
        pytest.fail("rosmaster did not start")
    yield env
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def run_pair(env, logs, map_path, start, goal, seed, sim_first=True, mode="lockstep", timeout=240):
    """Start both nodes (their output in `logs`); the sim node's summary (it exits when the
    transport ends) and the push node's last status."""
    sim = [
        sys.executable,
        "-m",
        "tsd.ros.sim",
        f"_map:={map_path}",
        f"_start:={start[0]},{start[1]}",
        f"_seed:={seed}",
        f"_mode:={mode}",
        f"__name:=tsd_sim_{seed}",
    ]
    push = [
        sys.executable,
        "-m",
        "tsd.ros.push",
        "_model:=buildings12",
        f"_map:={map_path}",
        f"_goal:={goal[0]},{goal[1]}",
        f"__name:=tsd_push_{seed}",
    ]
    names = {"sim": sim, "push": push}
    order = ["sim", "push"] if sim_first else ["push", "sim"]
    procs, files = {}, {}
    try:
        for name in order:
            files[name] = open(logs / f"{name}_{seed}_{mode}.log", "w")  # noqa: SIM115
            procs[name] = subprocess.Popen(
                names[name], env=env, stdout=files[name], stderr=subprocess.STDOUT, text=True
            )
            time.sleep(0.3)
        procs["sim"].wait(timeout=timeout)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        for f in files.values():
            f.close()
    out = (logs / f"sim_{seed}_{mode}.log").read_text()
    line = [x for x in out.splitlines() if x.startswith("{")]
    push_log = (logs / f"push_{seed}_{mode}.log").read_text()
    assert line, f"sim node printed no summary:\n{out[-3000:]}\npush node:\n{push_log[-3000:]}"
    return json.loads(line[-1])


def eval_trials(map_path, seeds):
    r = tsd.evaluate(map_path, model="buildings12", trials=len(seeds), seed=0, keep_trials=True)
    return {t["seed"]: t for t in r["trial_results"]}


@pytest.mark.parametrize("map_path", [DOOR_TURN, TB3], ids=["door_turn", "turtlebot3_world"])
def test_closed_loop_matches_the_evaluation(master, map_path, tmp_path):
    m = tsd.load_map(map_path)
    start, goal = [float(v) for v in m.box_start], [float(v) for v in m.goal]
    seeds = list(range(int(os.environ.get("TSD_ROS_SEEDS", "10"))))
    want = eval_trials(map_path, seeds)
    got = {}
    for i, seed in enumerate(seeds):
        got[seed] = run_pair(master, tmp_path, map_path, start, goal, seed, sim_first=i % 2 == 0)
    succ = {s: got[s]["outcome"] == "success" for s in seeds}
    want_succ = {s: bool(want[s]["success"]) for s in seeds}
    assert succ == want_succ, {s: (got[s], want[s]["steps"]) for s in seeds}


@pytest.mark.parametrize("map_path", [DOOR_TURN, TB3], ids=["door_turn", "turtlebot3_world"])
def test_a_real_time_run_succeeds(master, map_path, tmp_path):
    """Real time: the world steps every 0.2 s of wall time with the latest command (about a
    minute on door_turn). Seed 0 succeeds in lockstep on both maps (the test above)."""
    m = tsd.load_map(map_path)
    start, goal = [float(v) for v in m.box_start], [float(v) for v in m.goal]
    got = run_pair(master, tmp_path, map_path, start, goal, 0, mode="realtime", timeout=400)
    assert got["outcome"] == "success", got
    lat = (got.get("push_status") or {}).get("latency_ms")
    print(f"{Path(map_path).stem} real time: {got['steps']} steps, scan -> cmd_vel {lat}")


# A stand-in robot for the stop test: it publishes /odom, /box_pose and a 360-sample /scan at
# 5 Hz (stamped alike, wall time) through phases: all inputs; no scans; all; no box pose; all;
# the box moved back and forth by 1 m. It records every /cmd_vel and /tsd/status it hears
# (wall time) and when each phase's input changed (the last scan or box pose, the first jump).
FAKE_ROBOT = r"""
import json, math, time
from tsd.ros import _rospath  # noqa: F401
import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

rospy.init_node("tsd_fake_robot")
cmds, statuses = [], []
rospy.Subscriber("cmd_vel", Twist, lambda m: cmds.append((time.time(), m.linear.x, m.angular.z)))
rospy.Subscriber("tsd/status", String, lambda m: statuses.append((time.time(), m.data)))
pubs = {
    "odom": rospy.Publisher("odom", Odometry, queue_size=1),
    "box": rospy.Publisher("box_pose", PoseStamped, queue_size=1),
    "scan": rospy.Publisher("scan", LaserScan, queue_size=1),
}
ALL = ("odom", "box", "scan")


def send(what, box_x=2.0):
    # The time before publishing: a reply to these inputs is never recorded before it.
    sent = time.time()
    now = rospy.Time.now()
    if "odom" in what:
        o = Odometry()
        o.header.stamp, o.header.frame_id = now, "odom"
        o.pose.pose.position.x, o.pose.pose.position.y = 2.0, 1.0
        q = o.pose.pose.orientation
        q.z, q.w = math.sin(math.pi / 4), math.cos(math.pi / 4)
        pubs["odom"].publish(o)
    if "box" in what:
        b = PoseStamped()
        b.header.stamp, b.header.frame_id = now, "map"
        b.pose.position.x, b.pose.position.y, b.pose.orientation.w = box_x, 1.5, 1.0
        pubs["box"].publish(b)
    if "scan" in what:
        s = LaserScan()
        s.header.stamp, s.header.frame_id = now, "base_scan"
        s.angle_min, s.angle_increment = 0.0, 2 * math.pi / 360
        s.angle_max, s.range_min, s.range_max = 2 * math.pi - s.angle_increment, 0.12, 3.5
        s.ranges = [1.0] * 360
        pubs["scan"].publish(s)
    return sent


deadline = time.time() + 60
while time.time() < deadline and not (
    all(p.get_num_connections() > 0 for p in pubs.values())
    # Planned: running, or already stopped by its watch for want of inputs (latched status).
    and any(not json.loads(d)["state"].startswith("waiting") for _, d in statuses)
):
    time.sleep(0.05)
rate = rospy.Rate(5)
phases = [
    ("drive", ALL, 4), ("stale_scan", ("odom", "box"), 4), ("resume_1", ALL, 3),
    ("lost_box", ("odom", "scan"), 4), ("resume_2", ALL, 3), ("box_jump", ALL, 4),
]
changes, last = {}, None
for name, what, periods in phases:
    for k in range(periods):
        jump = name == "box_jump"
        t = send(what, box_x=(3.0 if k % 2 == 0 else 2.0) if jump else 2.0)
        if k == 0:
            changes[name] = t if jump or name.startswith(("drive", "resume")) else last
        last = t
        rate.sleep()
changes["end"] = time.time()
print(json.dumps({"changes": changes, "cmds": cmds, "statuses": statuses}), flush=True)
"""

STOPS = [
    # Stale inputs stop once older than two periods (0.4 s), within one more period.
    ("stale_scan", "scan older than the allowed age", 0.6),
    ("lost_box", "box pose lost", 0.6),
    # A jump stops at the first check after the jumped pose, within one period.
    ("box_jump", "box pose jumped", 0.2),
]


def test_the_push_node_stops_the_robot_over_ros(master, tmp_path):
    """The push node (a subprocess, as deployed) against a stand-in robot (another
    subprocess): when the scans stop, the box pose is lost or the box jumps, a zero cmd_vel
    follows within the limit and holds, with the stop's reason on /tsd/status; with fresh
    inputs again it drives again. The sims of the tests before put the master's
    /use_sim_time back as they found it (unset), so these wall-clock nodes are not left
    waiting for a /clock."""
    with xmlrpc.client.ServerProxy(master["ROS_MASTER_URI"]) as master_api:
        code, _, has = master_api.hasParam("/tsd_test", "/use_sim_time")
    assert code == 1 and not has, "a sim node left /use_sim_time set on the master"
    push = [
        sys.executable, "-m", "tsd.ros.push", "_model:=buildings12", f"_map:={DOOR_TURN}",
        "_goal:=10.5,5.05", "_start:=2.0,1.5", "__name:=tsd_push_stops",
    ]  # fmt: skip
    log = open(tmp_path / "push.log", "w")  # noqa: SIM115
    node = subprocess.Popen(push, env=master, stdout=log, stderr=subprocess.STDOUT)
    try:
        fake = subprocess.run(
            [sys.executable, "-c", FAKE_ROBOT, "__name:=tsd_fake_robot"],
            env=master, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        node.terminate()
        node.wait(10)
        log.close()
    assert fake.returncode == 0, fake.stderr[-3000:]
    got = json.loads(fake.stdout.strip().splitlines()[-1])
    ch, cmds = got["changes"], got["cmds"]

    def between(a, b):
        return [c for c in cmds if ch[a] <= c[0] < ch[b]]

    order = list(ch)
    for name in ("drive", "resume_1", "resume_2"):
        nxt = order[order.index(name) + 1]
        assert any(v != 0.0 or w != 0.0 for _, v, w in between(name, nxt)), (name, cmds)
    for name, reason, limit_s in STOPS:
        nxt = order[order.index(name) + 1]
        # From the change to the next phase's first input (a resumed robot may drive then).
        phase = between(name, nxt)
        zeros = [i for i, (_, v, w) in enumerate(phase) if v == 0.0 and w == 0.0]
        assert zeros, (name, "no zero cmd_vel", phase)
        delay = phase[zeros[0]][0] - ch[name]
        assert delay <= limit_s, (name, delay, phase)
        assert all(v == 0.0 and w == 0.0 for _, v, w in phase[zeros[0] :]), (name, phase)
        assert any(reason in d for t, d in got["statuses"] if t >= ch[name]), name
        print(f"{name}: zero cmd_vel {1000 * delay:.0f} ms after the change")
