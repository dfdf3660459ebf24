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
