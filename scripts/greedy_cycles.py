"""How a model's greedy policy fails in the SLE, and what a little exploration does to it.

    python scripts/greedy_cycles.py MODEL.safetensors [SLE_SIZE] [EPISODES]
        [--sle-regime empty|buildings|buildings_clutter] [--robot NAME] [--model-env]

Runs EPISODES episodes (held-out seeds 2,000,000,000 + j, as `tsd eval --sle-size L` uses)
with ε = 0, 0.02, 0.05 and 0.1 and prints the successes, the mean length and the commonest last
six actions of the failed episodes, and how many failures were collisions (ended before the
1000-step limit) and how many end in the turn cycle: a greedy policy caught in a cycle of in-place turns ends
its episodes in (3, 4, 3, 4, 3, 4) (actions: 0 forward, 1 forward-left, 2 forward-right, 3 turn
left, 4 turn right). A last row, "greedy, no turn back", acts greedily but never turns in
place right after an in-place turn the other way (the best other action instead): it shows how
much of the failure is the two-step cycle. ``--sle-regime`` and ``--robot`` pick the SLE's
draws and the robot profile (default: the empty SLE, the paper's robot); ``--model-env`` runs
the model's own training environment (its objects drawn, its robot, its sensing).
"""

from __future__ import annotations

import argparse
import collections
import json

import gymnasium as gym
import numpy as np
import tsd

HELD_OUT = 2_000_000_000


def setup(default_episodes: int) -> tuple[tsd.Policy, gym.Env, int]:
    """The policy, the SLE env and the episode count from ``MODEL [SLE_SIZE] [EPISODES]
    [--sle-regime R] [--robot R]``."""
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("sle_size", nargs="?", type=float, default=6.0)
    ap.add_argument("episodes", nargs="?", type=int, default=default_episodes)
    ap.add_argument("--sle-regime", default=None)
    ap.add_argument("--robot", default=None)
    ap.add_argument(
        "--model-env",
        action="store_true",
        help="the model's own environment (its metadata's: robot, objects drawn, sensing)",
    )
    a = ap.parse_args()
    policy = tsd.Policy.load(a.model)
    kw: dict[str, object] = {
        k: v for k, v in (("sle_regime", a.sle_regime), ("robot", a.robot)) if v is not None
    }
    if a.model_env:
        kw["config"] = json.loads(policy.env_config)
    env = gym.make("tsd/PushBox-v0", sle_size=a.sle_size, **kw)
    return policy, env, a.episodes


#: The in-place turn that undoes each in-place turn (turn left 3, turn right 4).
TURN_BACK = {3: 4, 4: 3}


def episode(
    env: gym.Env,
    policy: tsd.Policy,
    seed: int,
    eps: float,
    rng: np.random.Generator,
    no_turn_back: bool = False,
) -> tuple[list[int], bool, np.ndarray]:
    """One episode acted ε-greedily (one draw of ``rng`` per step, whatever ε): its actions,
    whether it succeeded, and the observation its last action was chosen in."""
    obs, _ = env.reset(seed=seed)
    actions: list[int] = []
    last = obs
    success = False
    for _ in range(1000):
        if rng.random() < eps:
            a = int(rng.integers(5))
        elif no_turn_back and actions and actions[-1] in TURN_BACK:
            q = np.asarray(policy.q_values(obs), dtype=np.float64).ravel()
            q[TURN_BACK[actions[-1]]] = -np.inf
            a = int(np.argmax(q))
        else:
            a = int(policy.act(obs))
        actions.append(a)
        last = obs
        obs, reward, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            success = terminated and reward > 0.5
            break
    return actions, success, last


def main() -> None:
    policy, env, episodes = setup(50)
    rng = np.random.default_rng(0)
    for eps, no_back in ((0.0, False), (0.02, False), (0.05, False), (0.1, False), (0.0, True)):
        wins, lengths, tails, early = 0, [], collections.Counter(), 0
        for j in range(episodes):
            actions, success, _ = episode(env, policy, HELD_OUT + j, eps, rng, no_back)
            wins += success
            lengths.append(len(actions))
            if not success:
                tails[tuple(actions[-6:])] += 1
                # Ended before the 1000-step limit without success: the robot touched a wall.
                early += len(actions) < 1000
        cycle = tails[(3, 4, 3, 4, 3, 4)] + tails[(4, 3, 4, 3, 4, 3)]
        name = "greedy, no turn back" if no_back else f"eps {eps}"
        print(
            f"{name}: {wins}/{episodes} successes, mean length {np.mean(lengths):.0f}; "
            f"failures: {early} collisions, {cycle} ending in the turn cycle; "
            f"commonest last 6 actions of the failures: {tails.most_common(3)}"
        )


if __name__ == "__main__":
    main()
