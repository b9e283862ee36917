"""`ipd3qn.Agent`: a saved model's Q-values and greedy actions, as `ipd3qn plan` uses them."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import ipd3qn

from conftest import REPO, run_cli


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("maze")
    ipd3qn.train(env="maze", algo="ipd3qn", seed=1, episodes=400, out=out)
    return out


def test_a_saved_model_plans_the_clis_path(cli, trained, tmp_path):
    agent = ipd3qn.Agent.load(trained / "model.safetensors")
    assert (agent.observation_dim, agent.num_actions) == (2, 4)
    assert agent.metadata["algo"] == "ipd3qn" and agent.metadata["encoding"] == "coords"
    run_cli(cli, "plan", "--env", "maze", "--model", str(trained / "model.safetensors"), "--out", str(tmp_path))
    planned = json.loads((tmp_path / "path.json").read_text())
    env = gym.make("ipd3qn/Maze-v0")
    obs, _ = env.reset(seed=0)
    cells = [tuple(map(int, env.unwrapped.state))]
    for _ in range(len(planned["cells"]) * 2):
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        here = tuple(map(int, env.unwrapped.state))
        if here != cells[-1]:
            cells.append(here)
        if terminated or truncated or len(cells) == len(planned["cells"]):
            break
    assert cells == [tuple(c) for c in planned["cells"]]


def test_q_values_of_one_and_of_a_batch(trained):
    agent = ipd3qn.Agent.load(trained / "model.safetensors")
    batch = np.random.default_rng(0).random((5, 2)).astype(np.float32)
    q = agent.q_values(batch)
    assert q.shape == (5, 4) and q.dtype == np.float32
    for i, row in enumerate(batch):
        assert agent.q_values(row).tolist() == q[i].tolist()
        assert agent.act(row) == int(np.argmax(q[i]))
    assert agent.act(batch).tolist() == np.argmax(q, axis=1).tolist()
    # Lists and float64 are converted; the values are the float32 ones.
    assert agent.q_values([0.25, 0.5]).tolist() == agent.q_values(np.float32([0.25, 0.5])).tolist()


def test_the_shipped_models_load():
    agent = ipd3qn.Agent.load(REPO / "models" / "maze-patch-8-16-ipd3qn.safetensors")
    assert agent.metadata["encoding"] == "patch"
    env = gym.make("ipd3qn/Maze-v0", encoding="patch", patch_memory=True, guidance="geodesic")
    assert env.observation_space.shape == (agent.observation_dim,)


def test_bad_models_and_observations_raise_value_errors(tmp_path, trained):
    with pytest.raises(ValueError, match="cannot read the model"):
        ipd3qn.Agent.load(tmp_path / "none.safetensors")
    (tmp_path / "junk.safetensors").write_bytes(b"not a model")
    with pytest.raises(ValueError):
        ipd3qn.Agent.load(tmp_path / "junk.safetensors")
    agent = ipd3qn.Agent.load(trained / "model.safetensors")
    with pytest.raises(ValueError, match="does not fit this model, which takes 2 inputs"):
        agent.act(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="does not fit"):
        agent.q_values(np.zeros((2, 2, 2), dtype=np.float32))
