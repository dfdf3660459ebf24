#!/usr/bin/env python3
"""Why a robot collides in a transport: replay each colliding trial, then take its last action
again from the same robot pose with the object moved away (``native.set_state``). docs/results.md
("part 5") has its output for the Waffle Pi in the TurtleBot3 world:

    python3 scripts/collision_cause.py --map maps/ros/turtlebot3_world.yaml --object box:0.55 \\
        --robot tb3_waffle_pi --model buildings_tb3_waffle_pi12 --trials 40

Each trial is the buildings runner's (``tsd.TransportEnv(runner="buildings")``), the policy
picking its best allowed action as ``tsd.evaluate`` does; a trial's collision is counted by who
took the last action (the policy or a recovery burst, a move or a turn in place).
"""

from __future__ import annotations

import argparse
import collections
import json

import tsd
from tsd.env import best_allowed_action


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", required=True)
    ap.add_argument("--object", required=True)
    ap.add_argument("--robot", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--away", type=float, nargs=2, default=(1.6, -0.2), metavar=("X", "Y"))
    args = ap.parse_args()
    policy = tsd.Policy.load(args.model)
    model_env = json.loads(policy.env_config)
    cfg = {k: model_env[k] for k in ("object_descriptor", "substeps") if k in model_env}
    kw = dict(map=args.map, object=args.object, robot=args.robot, runner="buildings", config=cfg)
    env, probe = tsd.TransportEnv(**kw), tsd.TransportEnv(**kw)
    actions = policy.actions
    count: collections.Counter[str] = collections.Counter()
    for seed in range(args.trials):
        obs, info = env.reset(seed=seed)
        while True:
            allowed = list(env.unwrapped.native.transport_allowed_actions())
            a = best_allowed_action(policy.q_values(obs), allowed)
            burst = bool(info.get("in_burst"))
            pose = (tuple(info["robot_pos"].tolist()), float(info["robot_heading_rad"]))
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        count[info["end_reason"]] += 1
        if info["end_reason"] != "collision":
            continue
        kind = "turn" if actions[a][0] == 0 else "move"
        count[f"collision: {'burst' if burst else 'policy'} {kind}"] += 1
        nat = probe.unwrapped.native
        nat.set_state(tuple(args.away), 0.0, pose[0], pose[1], tuple(args.away))
        nat.step(a)
        count["collides again without the object"] += nat.info()["end_reason"] == "collision"
    for k, n in sorted(count.items()):
        print(f"{k}: {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
