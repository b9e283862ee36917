"""The Gymnasium envs: the env checker, bit-for-bit parity with `ipd3qn trace` and with
Gymnasium's own CartPole and MountainCar, seeding, rendering and bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ipd3qn
from ipd3qn.envs import ENV_IDS

from conftest import cli_error, trace

CHART_ENVS = ("ipd3qn/Maze-v0", "ipd3qn/USV-v0")


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_every_env_passes_gymnasiums_env_checker(env_id):
    kwargs = {"render_mode": "rgb_array"} if env_id in CHART_ENVS else {}
    env = gym.make(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=not kwargs)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert env.observation_space.contains(obs)
    assert "score" in info


def test_the_chart_envs_take_their_kwargs(repo):
    env = gym.make(
        "ipd3qn/Maze-v0",
        chart=str(repo / "maps" / "detour-8x8.txt"),
        encoding="patch",
        connectivity=8,
        patch_memory=True,
    )
    # 7x7 patch, 7x7 memory, goal direction and distance; 8 moves.
    assert env.observation_space.shape == (7 * 7 * 2 + 3,)
    assert env.action_space.n == 8
    usv = gym.make(
        "ipd3qn/USV-v0",
        vessel={"preset": "zeefakkel"},
        current={"speed": 0.5, "direction_deg": 90.0},
        sensors={"beams": 8},
        rudder_commands_deg=[-20.0, 0.0, 20.0],
        guidance="none",
    )
    assert usv.action_space.n == 3
    # 8 beams and 7 own-ship inputs; no guidance (the default's geodesic adds 2).
    assert usv.observation_space.shape == (8 + 7,)
    assert 'preset = "zeefakkel"' in usv.unwrapped.config


def rollout(env, seed, actions, options=None):
    """(observation, reward, terminated, truncated, state) after each action, as trace has
    them, until the episode ends."""
    env.reset(seed=seed, options=options)
    rows = []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        rows.append((obs, reward, terminated, truncated, env.unwrapped.state))
        if terminated or truncated:
            break
    return rows


TRACE_CASES = [
    # (env id, kwargs, trace flags, seed, actions)
    ("ipd3qn/CartPolePaper-v0", {}, ["--env", "cartpole"], 42, [0, 1] * 20 + [1] * 30),
    ("ipd3qn/CartPole-v1", {}, ["--env", "cartpole-v1"], 7, [1] * 40),
    ("ipd3qn/MountainCarPaper-v0", {}, ["--env", "mountaincar"], 3, [2] * 60 + [0] * 60 + [2] * 80),
    ("ipd3qn/MountainCar-v0", {}, ["--env", "mountaincar-v0"], 2**70 + 5, [0, 2] * 110),
    ("ipd3qn/Maze-v0", {}, ["--env", "maze"], 0, [1, 3, 3, 1, 1, 3, 1, 3, 1, 1, 3, 3, 1, 3]),
    (
        "ipd3qn/Maze-v0",
        {"encoding": "patch", "patch_memory": True, "guidance": "geodesic", "connectivity": 8},
        [
            "--env", "maze", "--set", 'env.encoding="patch"', "--set", "env.patch_memory=true",
            "--set", 'env.guidance="geodesic"', "--set", "env.connectivity=8",
        ],
        0,
        [4, 4, 5, 6, 7, 7, 3, 4, 4, 1, 2],
    ),
    (
        "ipd3qn/USV-v0",
        {"random_start_goal": True, "current": {"speed": 0.8, "direction_deg": 45.0}, "guidance": "geodesic"},
        [
            "--env", "usv", "--set", "env.random_start_goal=true", "--set", "env.current.speed=0.8",
            "--set", "env.current.direction_deg=45.0", "--set", 'env.guidance="geodesic"',
        ],
        11,
        [4, 4, 3, 2, 2, 1, 0, 0, 2, 2, 3, 4, 2, 2, 2, 2],
    ),
    (
        "ipd3qn/MarineNav-v0",
        {"max_steps": 30},
        ["--env", "marinenav", "--set", "env.max_steps=30"],
        5,
        [7, 7, 8, 8, 4, 6, 6, 0, 1, 2, 5, 5, 3, 4, 4, 7, 8, 8, 1, 1, 0, 4, 4, 4, 2, 2, 6, 6, 7, 7, 7, 7],
    ),
]


@pytest.mark.parametrize("env_id,kwargs,flags,seed,actions", TRACE_CASES, ids=lambda v: str(v)[:40])
def test_trajectories_equal_ipd3qn_trace_bit_for_bit(cli, env_id, kwargs, flags, seed, actions):
    lines = trace(cli, *flags, "--seed", str(seed), "--actions", ",".join(map(str, actions)))
    rows = rollout(gym.make(env_id, **kwargs), seed, actions)
    assert len(rows) == len(lines) > 0
    for t, ((obs, reward, terminated, truncated, state), line) in enumerate(zip(rows, lines)):
        assert obs.dtype == np.float32
        assert obs.astype(np.float64).tolist() == line["observation"], f"step {t + 1}"
        assert state == line["state"], f"step {t + 1}"
        assert (reward, terminated, truncated) == (line["reward"], line["terminated"], line["truncated"])


@pytest.mark.parametrize(
    "ours,theirs,options",
    [
        ("ipd3qn/CartPole-v1", "CartPole-v1", None),
        ("ipd3qn/CartPole-v1", "CartPole-v1", {"low": -0.2, "high": 0.2}),
        ("ipd3qn/CartPole-v0", "CartPole-v0", None),
        ("ipd3qn/MountainCar-v0", "MountainCar-v0", None),
        ("ipd3qn/MountainCar-v0", "MountainCar-v0", {"low": -0.9, "high": -0.1}),
    ],
)
def test_classic_control_equals_gymnasiums_own(ours, theirs, options):
    """Seeded and unseeded resets in turn, random actions, to the end of each episode."""
    a, b = gym.make(ours), gym.make(theirs)
    actions = np.random.default_rng(0)
    for episode, seed in enumerate([5, None, None, 2**40, None]):
        oa, _ = a.reset(seed=seed, options=options)
        ob, _ = b.reset(seed=seed, options=options)
        assert oa.tolist() == ob.tolist(), f"episode {episode} reset"
        assert a.unwrapped.state == list(np.asarray(b.unwrapped.state, dtype=np.float64))
        for t in range(1000):
            act = int(actions.integers(a.action_space.n))
            ra, rb = a.step(act), b.step(act)
            assert ra[0].tolist() == rb[0].tolist(), f"episode {episode} step {t}"
            assert ra[1:4] == rb[1:4], f"episode {episode} step {t}"
            if ra[2] or ra[3]:
                break


def test_seeding_follows_gymnasium():
    env = gym.make("ipd3qn/CartPolePaper-v0")
    first = [env.reset(seed=9)[0].tolist() for _ in range(2)]
    assert first[0] == first[1], "the same seed, the same start"
    stream = [env.reset()[0].tolist() for _ in range(3)]
    assert len({tuple(s) for s in stream + first[:1]}) == 4, "no seed: the stream goes on"
    env.reset(seed=9)
    assert [env.reset()[0].tolist() for _ in range(3)] == stream, "and is the seed's own"
    # A first reset without a seed takes Gymnasium's entropy seed: two envs differ.
    starts = {tuple(gym.make("ipd3qn/CartPolePaper-v0").reset()[0].tolist()) for _ in range(3)}
    assert len(starts) == 3


def test_render_shows_the_chart_the_goal_and_the_vessel(repo):
    env = gym.make("ipd3qn/Maze-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    lines = (repo / "maps" / "default-8x8.txt").read_text().splitlines()
    rows = [l for l in lines if l and not l.startswith(";")]
    px = frame.shape[0] // len(rows)
    assert frame.shape[:2] == (len(rows) * px, len(rows[0]) * px)
    centre = lambda r, c: tuple(frame[r * px + px // 2, c * px + px // 2])  # noqa: E731
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch == "#":
                assert centre(r, c) == (96, 96, 96), (r, c)
            elif ch == "S":
                assert centre(r, c) == (214, 39, 40), "the vessel starts at S"
            elif ch == "G":
                assert centre(r, c) == (46, 160, 67)
    env.step(1)  # down, or against the edge: the frame follows the state either way
    (r, c) = map(int, env.unwrapped.state)
    assert tuple(env.render()[r * px + px // 2, c * px + px // 2]) == (214, 39, 40), "the vessel moved"
    assert gym.make("ipd3qn/CartPole-v1").unwrapped.render() is None


@pytest.mark.parametrize(
    "kwargs,sets",
    [
        ({"encoding": "bogus"}, ['env.encoding="bogus"']),
        ({"connectivity": 5}, ["env.connectivity=5"]),
        ({"map": "maps/no-such-chart.txt"}, ['env.map="maps/no-such-chart.txt"']),
        ({"no_such_key": 1}, ["env.no_such_key=1"]),
        ({"max_steps": 0}, ["env.max_steps=0"]),
        ({"rewards": {"goal": "lots"}}, ['env.rewards.goal="lots"']),
    ],
)
def test_bad_kwargs_raise_the_clis_message(cli, monkeypatch, repo, kwargs, sets):
    monkeypatch.chdir(repo)
    flags = [arg for s in sets for arg in ("--set", s)]
    expected = cli_error(cli, "trace", "--env", "maze", *flags, "--seed", "0", "--actions", "0")
    with pytest.raises(ValueError) as raised:
        gym.make("ipd3qn/Maze-v0", **kwargs)
    assert str(raised.value) == expected


def test_bad_calls_raise_value_errors_and_never_panic():
    env = gym.make("ipd3qn/Maze-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action 4 is out of range"):
        env.step(4)
    with pytest.raises(ValueError, match="action -1 is out of range"):
        env.step(-1)
    with pytest.raises(ValueError, match="not a cell"):
        env.reset(seed=0, options={"state": [0.5, 1]})
    with pytest.raises(ValueError, match="unknown reset options: speed"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="reset_bounds is for CartPole"):
        env.reset(options={"low": -0.1})
    with pytest.raises(ValueError, match="not an interval"):
        gym.make("ipd3qn/CartPole-v1").reset(seed=0, options={"low": 0.2, "high": -0.2})
    with pytest.raises(ValueError, match="render_mode 'human'"):
        ipd3qn.envs.USVEnv(render_mode="human")
    with pytest.raises(ValueError, match="cannot be a config value"):
        gym.make("ipd3qn/Maze-v0", encoding=object())
    raw = ipd3qn._ipd3qn.RawEnv("maze")
    with pytest.raises(ValueError, match="the first reset needs a seed"):
        raw.reset()
    with pytest.raises(ValueError, match="unknown environment"):
        ipd3qn._ipd3qn.RawEnv("lake")


def test_the_stated_python_floor_is_the_one_tested(repo):
    """pyproject.toml's requires-python names the interpreter these tests run on: a floor
    below it would be a claim nothing checks."""
    import re
    import sys

    text = (repo / "crates" / "ipd3qn-py" / "pyproject.toml").read_text()
    floor = re.search(r'requires-python = ">=(\d+)\.(\d+)"', text)
    assert floor, "pyproject.toml states requires-python as >=X.Y"
    stated = (int(floor.group(1)), int(floor.group(2)))
    assert stated == sys.version_info[:2], (
        f"requires-python says >={stated[0]}.{stated[1]} but the tests run on "
        f"{sys.version_info[0]}.{sys.version_info[1]}: test the floor you state, or state the one tested"
    )
    readme = (repo / "README.md").read_text()
    assert f"Python {stated[0]}.{stated[1]}+" in readme


def test_usv_takes_traffic():
    # Issue #31: the Imazu head-on case adds the 3 nearest targets' 6 inputs each.
    plain = gym.make("ipd3qn/USV-v0")
    ships = gym.make("ipd3qn/USV-v0", traffic={"scenario": "imazu-1"})
    assert ships.observation_space.shape[0] == plain.observation_space.shape[0] + 18
    obs, _ = ships.reset(seed=0)
    assert obs.shape == ships.observation_space.shape
    with pytest.raises(ValueError, match="imazu-23"):
        gym.make("ipd3qn/USV-v0", traffic={"scenario": "imazu-23"})
