#!/usr/bin/env python3
"""The paper preset's DQN update in PyTorch on a fixed replay memory: the reference for
`cargo run --release -p tsd-dqn --example fixed_replay -- CHECKPOINT STEPS TARGET_PERIOD`.

    python scripts/dqn_reference.py CHECKPOINT STEPS TARGET_PERIOD

Needs torch, numpy and safetensors (a throwaway virtualenv; not part of CI). Starts from the
checkpoint's online network, runs STEPS steps of batch 512 (MSE on Q(s, a) against
r + 0.99 (1 - done) max_a' Q_target(s', a'), Adam lr 1e-3, eps 1e-8), copying the target every
TARGET_PERIOD steps; minibatch row k of step t is replay row splitmix64(t * 512 + k) mod len,
as in the Rust example. Prints the same JSON lines (float64 sums of the float32 parameters).
"""

import json
import sys

import numpy as np
import torch
from safetensors import safe_open

M64 = (1 << 64) - 1


def splitmix64(x: np.ndarray) -> np.ndarray:
    z = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(M64)
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(M64)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(M64)
    return z ^ (z >> np.uint64(31))


def main() -> None:
    path, steps, period = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    torch.set_num_threads(2)
    f = safe_open(path, "np")
    info = json.loads(f.metadata()["tsd_checkpoint"])
    sizes, n = info["sizes"], info["replay"]["len"]
    t = {
        k: torch.from_numpy(f.get_tensor(k)[:n].copy())
        for k in ["replay.obs", "replay.next_obs", "replay.rewards", "replay.dones"]
    }
    acts = torch.from_numpy(f.get_tensor("replay.actions")[:n].astype(np.int64))
    flat = f.get_tensor("online")
    layers, off = [], 0
    for i in range(len(sizes) - 1):
        n_in, n_out = sizes[i], sizes[i + 1]
        lin = torch.nn.Linear(n_in, n_out)
        w = flat[off : off + n_in * n_out].reshape(n_in, n_out)
        off += n_in * n_out
        b = flat[off : off + n_out]
        off += n_out
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(w.T.copy()))
            lin.bias.copy_(torch.from_numpy(b.copy()))
        layers += [lin] if i == len(sizes) - 2 else [lin, torch.nn.ReLU()]
    q = torch.nn.Sequential(*layers)
    tq = torch.nn.Sequential(
        *[
            torch.nn.Linear(l.in_features, l.out_features)
            if isinstance(l, torch.nn.Linear)
            else torch.nn.ReLU()
            for l in layers
        ]
    )
    tq.load_state_dict(q.state_dict())
    opt = torch.optim.Adam(q.parameters(), lr=1e-3, betas=(0.9, 0.999), eps=1e-8)
    b = 512
    ks = np.arange(b, dtype=np.uint64)
    for step in range(steps):
        idx = torch.from_numpy(
            (splitmix64(np.uint64(step * b) + ks) % np.uint64(n)).astype(np.int64)
        )
        s, s2 = t["replay.obs"][idx], t["replay.next_obs"][idx]
        r, d, a = t["replay.rewards"][idx], t["replay.dones"][idx], acts[idx]
        with torch.no_grad():
            y = r + 0.99 * (1 - d) * tq(s2).max(1).values
        qa = q(s).gather(1, a[:, None]).squeeze(1)
        loss = torch.nn.functional.mse_loss(qa, y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if (step + 1) % period == 0:
            tq.load_state_dict(q.state_dict())
        if step % 100 == 99 or step == 0:
            p = torch.cat([x.detach().flatten() for x in q.parameters()]).double()
            print(
                json.dumps(
                    {
                        "step": step + 1,
                        "loss": loss.item(),
                        "mean_q": qa.mean().item(),
                        "param_sum": p.sum().item(),
                        "param_norm": p.norm().item(),
                    }
                )
            )


if __name__ == "__main__":
    main()
