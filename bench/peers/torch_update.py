"""PyTorch's Double-DQN update alone, for `ipd3qn bench --update-only` side by side: sample a
uniform batch from a filled buffer of 2,000, Double-Q TD targets (online argmax, target
value), forward and backward of the mean squared TD error, RMSprop (alpha 0.9, eps 1e-7) and
a hard target copy every 100 updates. ReLU hidden layers, one torch thread. Prints one JSON
line per shape with the median microseconds per update over the rounds.

Usage: torch_update.py [--batch 32] [--updates 2000] [--rounds 5] SHAPE...  (SHAPE: 64,128,128,4)
"""
import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn

torch.set_num_threads(1)
torch.manual_seed(0)


def net(sizes):
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def time_shape(sizes, batch, updates, rounds, cap=2000, gamma=0.9):
    n_in, n_act = sizes[0], sizes[-1]
    rng = np.random.default_rng(0)
    obs = torch.as_tensor(rng.standard_normal((cap, n_in), dtype=np.float32))
    nxt = torch.as_tensor(rng.standard_normal((cap, n_in), dtype=np.float32))
    act = torch.as_tensor(rng.integers(n_act, size=cap))
    rew = torch.as_tensor(rng.standard_normal(cap, dtype=np.float32))
    term = torch.as_tensor((rng.random(cap) < 0.05).astype(np.float32))
    q, target = net(sizes), net(sizes)
    target.load_state_dict(q.state_dict())
    opt = torch.optim.RMSprop(q.parameters(), lr=0.01, alpha=0.9, eps=1e-7)

    def update(k):
        idx = torch.randint(cap, (batch,))
        o, n = obs[idx], nxt[idx]
        with torch.no_grad():
            a_star = q(n).argmax(1, keepdim=True)
            y = rew[idx] + gamma * (1 - term[idx]) * target(n).gather(1, a_star).squeeze(1)
        qa = q(o).gather(1, act[idx].unsqueeze(1)).squeeze(1)
        loss = ((y - qa) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if k % 100 == 0:
            target.load_state_dict(q.state_dict())

    for k in range(200):  # warm-up
        update(k)
    per_round = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for k in range(updates):
            update(k)
        per_round.append((time.perf_counter() - t0) / updates * 1e6)
    per_round.sort()
    return {
        "peer": "PyTorch Double-DQN update",
        "net": "-".join(map(str, sizes)),
        "batch": batch,
        "updates": updates,
        "rounds": rounds,
        "us_per_update": per_round[len(per_round) // 2],
        "us_range": [per_round[0], per_round[-1]],
        "torch": torch.__version__,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--updates", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("shapes", nargs="+")
    a = ap.parse_args()
    for s in a.shapes:
        print(json.dumps(time_shape([int(x) for x in s.split(",")], a.batch, a.updates, a.rounds)))


if __name__ == "__main__":
    main()
