"""Stable-Baselines3 DQN on Gymnasium CartPole-v1 at ipd3qn's bench settings: hidden [20],
batch 32, buffer 2000, learning starts 200, one gradient step per environment step, one
torch thread. Prints one JSON line with steps per second."""
import json
import sys
import time

import gymnasium as gym
import torch
from stable_baselines3 import DQN

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
torch.set_num_threads(1)
env = gym.make("CartPole-v1")
model = DQN(
    "MlpPolicy",
    env,
    policy_kwargs=dict(net_arch=[20]),
    learning_rate=0.01,
    gamma=0.9,
    batch_size=32,
    buffer_size=2000,
    learning_starts=200,
    train_freq=1,
    gradient_steps=1,
    target_update_interval=100,
    device="cpu",
    seed=0,
    verbose=0,
)
start = time.perf_counter()
model.learn(total_timesteps=steps)
seconds = time.perf_counter() - start
print(json.dumps({"peer": "stable-baselines3 DQN", "env": "CartPole-v1", "steps": steps, "seconds": seconds, "steps_per_second": steps / seconds}))
