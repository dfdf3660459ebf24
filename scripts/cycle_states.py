"""Where a model's greedy policy gets caught in the turn cycle in the SLE.

    python scripts/cycle_states.py MODEL.safetensors [SLE_SIZE] [EPISODES]

Runs EPISODES greedy episodes (held-out seeds 2,000,000,000 + j, as `tsd eval --sle-size L`
and `scripts/greedy_cycles.py` use). For every failed episode that ends in the cycle of
in-place turns (last six actions 3, 4, 3, 4, 3, 4 or 4, 3, ...), it reads the observation
of the cycle's last state: the robot–box distance d_ro, the box–goal distance d_og and the
directions, and prints where the cycles are (quartiles of d_og, the share with the box near
the goal, the share with the robot touching the box) and a few states with their Q-values.
"""

from __future__ import annotations

import numpy as np
from greedy_cycles import HELD_OUT, episode, setup

CYCLES = ([3, 4, 3, 4, 3, 4], [4, 3, 4, 3, 4, 3])


def main() -> None:
    policy, env, episodes = setup(100)
    rng = np.random.default_rng(0)
    # The observation's tail (SPEC §3): d_ro/D, cos, sin θ_ro, d_og/D, cos, sin θ_og, cos, sin 4ψ.
    scale = 10.0
    rows = []
    for j in range(episodes):
        actions, success, last = episode(env, policy, HELD_OUT + j, 0.0, rng)
        if not success and actions[-6:] in CYCLES:
            t = last[-8:]
            rows.append(
                (
                    t[0] * scale,
                    np.degrees(np.arctan2(t[2], t[1])),
                    t[3] * scale,
                    np.degrees(np.arctan2(t[5], t[4])),
                    np.round(policy.q_values(last), 3),
                )
            )
    print(f"{len(rows)} of {episodes} greedy episodes end in the turn cycle")
    if not rows:
        return
    d = np.array([r[:4] for r in rows])
    print(
        f"box-goal distance d_og, m, quartiles: {np.round(np.percentile(d[:, 2], [0, 25, 50, 75, 100]), 2)}"
    )
    print(
        f"box within 0.5 m of the goal: {(d[:, 2] < 0.5).mean():.2f}; within 0.35 m: "
        f"{(d[:, 2] < 0.35).mean():.2f}; robot touching the box (d_ro < 0.4 m): {(d[:, 0] < 0.4).mean():.2f}"
    )
    print("a few cycle states: d_ro m, angle to box deg, d_og m, goal direction deg, Q-values")
    for r in rows[:5]:
        print(f"  {r[0]:.2f}  {r[1]:7.1f}  {r[2]:.2f}  {r[3]:7.1f}  {r[4]}")


if __name__ == "__main__":
    main()
