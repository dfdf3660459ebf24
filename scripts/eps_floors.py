"""A shipped model on a floor with a share of random actions: whether its greedy dead ends
are what fails there.

    python scripts/eps_floors.py MAP OBJECT ROBOT EPS [TRIALS] [--model NAME]

Runs TRIALS transports (seeds 0 … TRIALS − 1) through ``tsd.TransportEnv`` with the buildings
runner, L = 12 m and d_max = 4 m (``tsd eval``'s defaults), the model's own environment with
OBJECT and ROBOT laid over it; each step takes the policy's best allowed action, or with
probability EPS a uniformly random allowed one. With EPS = 0 the trials are ``tsd eval``'s,
trial for trial (tests/test_transport.py checks that replay). The model defaults to the one
``tsd eval --robot ROBOT`` picks (``tsd.default_model(robot=ROBOT)``:
``buildings_tb3_waffle_pi12`` for the Waffle Pi, else ``buildings12``). docs/results.md cites its figures.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import tsd
from tsd.env import best_allowed_action


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("map")
    ap.add_argument("object")
    ap.add_argument("robot")
    ap.add_argument("eps", type=float)
    ap.add_argument("trials", nargs="?", type=int, default=20)
    ap.add_argument("--model", default=None)
    a = ap.parse_args()
    if not 0.0 <= a.eps <= 1.0:
        ap.error(f"EPS must be in [0, 1], got {a.eps}")
    name = a.model or tsd.default_model(robot=a.robot)
    policy = tsd.Policy.load(name)
    cfg = json.loads(policy.env_config)
    cfg.pop("object_draw", None)  # the transport pushes the one object given
    env = tsd.TransportEnv(
        runner="buildings",
        config=cfg,
        map=a.map,
        robot=a.robot,
        object=a.object,
        sle_size=12.0,
        max_subgoal_distance=4.0,
    )
    rng = np.random.default_rng(0)
    wins = 0
    for seed in range(a.trials):
        obs, info = env.reset(seed=seed)
        while True:
            allowed = np.asarray(env.native.transport_allowed_actions())
            if rng.random() < a.eps:
                action = int(rng.choice(np.flatnonzero(allowed)))
            else:
                action = best_allowed_action(policy.q_values(obs), allowed)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        wins += bool(info["is_success"])
    print(f"{a.map} {a.object} {a.robot} {name} eps {a.eps}: {wins}/{a.trials}")


if __name__ == "__main__":
    main()
