"""How far one long physics step per control period is from fine ones when a robot pushes.

    python3 scripts/substeps_push.py

The robot starts 0.145 m of free space behind the object (centred, heading at it) in an empty
12 m square, drives 20 control periods (4 s) and then stands for five; the table gives where the
object ends up at 1, 2, 4, 8, 16 and 32 rapier steps per period (`substeps`, `tsd train
--substeps`), straight ahead and under a fixed sequence of forward, forward-left and
forward-right commands, as the distance from the 32-step end point. docs/results.md ("part 4")
has its output; crates/tsd-sim/tests/substeps.rs checks the straight push.
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import tsd

COUNTS = (1, 2, 4, 8, 16, 32)
PAIRS = [
    ("box:0.4", "paper", 0.2 + 0.105),
    ("cylinder:0.4", "tb3_burger", 0.2 + 0.069),
    ("rect:0.6x0.3", "tb3_waffle_pi", 0.3 + 0.1405),
]
GAP_M = 0.145


def pair_config(obj: str, robot: str) -> dict:
    env = gym.make("tsd/PushBox-v0", sle_size=12.0, object=obj, robot=robot)
    return json.loads(env.unwrapped.native.config)


def end_point(cfg: dict, substeps: int, actions: list[int], reach: float) -> np.ndarray:
    c = dict(cfg, substeps=substeps)
    env = tsd.PushEnv(sle_size=12.0, config=json.dumps(c))
    env.reset(0)
    env.set_state((6.0, 6.0), 0.0, (6.0 - reach - GAP_M, 6.0), 0.0, (11.5, 6.0))
    for a in actions + [3, 4] * 2 + [3]:  # then five periods turning in place, off the object
        env.step(a)
    return np.asarray(env.info()["box_pos"], dtype=np.float64)


def main() -> None:
    rng = np.random.default_rng(0)
    sequences = {
        "straight": [0] * 20,
        "forward, left, right": [int(a) for a in rng.integers(0, 3, 20)],
    }
    print(
        "| object | robot | push | object's travel, 32 substeps | distance from it at "
        + ", ".join(str(n) for n in COUNTS[:-1])
        + " substeps |"
    )
    print("|---|---|---|---|---|")
    for obj, robot, reach in PAIRS:
        cfg = pair_config(obj, robot)
        for name, actions in sequences.items():
            ends = {n: end_point(cfg, n, actions, reach) for n in COUNTS}
            ref = ends[COUNTS[-1]]
            travel = float(np.linalg.norm(ref - np.array([6.0, 6.0])))
            errs = ", ".join(f"{np.linalg.norm(ends[n] - ref) * 100:.1f}" for n in COUNTS[:-1])
            print(f"| {obj} | {robot} | {name} | {travel:.2f} m | {errs} cm |")


if __name__ == "__main__":
    main()
