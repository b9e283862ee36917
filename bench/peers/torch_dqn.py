"""A plain CleanRL-style PyTorch DQN loop (Double-Q off, uniform replay, hard target update)
on Gymnasium CartPole-v1 at ipd3qn's bench settings: hidden [20], batch 32, buffer 2000,
learning starts 200, one update per step, RMSProp, one torch thread. Prints one JSON line."""
import json
import random
import sys
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
torch.set_num_threads(1)
torch.manual_seed(0)
random.seed(0)
rng = np.random.default_rng(0)
env = gym.make("CartPole-v1")


def net():
    return nn.Sequential(nn.Linear(4, 20), nn.ReLU(), nn.Linear(20, 2))


q, target = net(), net()
target.load_state_dict(q.state_dict())
opt = torch.optim.RMSprop(q.parameters(), lr=0.01, alpha=0.9, eps=1e-7)
cap, batch, gamma = 2000, 32, 0.9
obs_buf = np.zeros((cap, 4), np.float32)
next_buf = np.zeros((cap, 4), np.float32)
act_buf = np.zeros(cap, np.int64)
rew_buf = np.zeros(cap, np.float32)
term_buf = np.zeros(cap, np.float32)
size = ptr = 0
obs, _ = env.reset(seed=0)
start = time.perf_counter()
for t in range(steps):
    eps = max(0.1, 1.0 - t / 10_000)
    if rng.random() < eps:
        action = int(rng.integers(2))
    else:
        with torch.no_grad():
            action = int(q(torch.as_tensor(obs)).argmax())
    next_obs, reward, terminated, truncated, _ = env.step(action)
    obs_buf[ptr], next_buf[ptr], act_buf[ptr], rew_buf[ptr], term_buf[ptr] = obs, next_obs, action, reward, terminated
    ptr, size = (ptr + 1) % cap, min(size + 1, cap)
    obs = next_obs
    if terminated or truncated:
        obs, _ = env.reset()
    if size >= 200:
        idx = rng.integers(size, size=batch)
        o, n = torch.as_tensor(obs_buf[idx]), torch.as_tensor(next_buf[idx])
        with torch.no_grad():
            y = torch.as_tensor(rew_buf[idx]) + gamma * (1 - torch.as_tensor(term_buf[idx])) * target(n).max(1).values
        qa = q(o).gather(1, torch.as_tensor(act_buf[idx]).unsqueeze(1)).squeeze(1)
        loss = ((y - qa) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if t % 100 == 0:
            target.load_state_dict(q.state_dict())
seconds = time.perf_counter() - start
print(json.dumps({"peer": "PyTorch DQN loop", "env": "CartPole-v1", "steps": steps, "seconds": seconds, "steps_per_second": steps / seconds}))
