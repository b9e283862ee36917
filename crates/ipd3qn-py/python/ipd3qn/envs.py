"""ipd3qn's environments as Gymnasium environments.

Each class drives one Rust env (``ipd3qn._ipd3qn.RawEnv``): the dynamics, rewards, step
limit and observation are the library's, the same as ``ipd3qn train`` and ``ipd3qn trace``
use, bit for bit. Keyword arguments are keys of the config's ``[env]`` section
(``configs/*.toml``): ``encoding="patch"`` is ``--set env.encoding=patch``, and a bad one
raises ``ValueError`` with the CLI's message.

Seeding follows Gymnasium: ``reset(seed=s)`` seeds numpy's PCG64 from ``SeedSequence(s)``
(the classic-control envs then start exactly where Gymnasium's own do), ``reset()`` goes on
with the same stream, and a first ``reset()`` without a seed takes Gymnasium's entropy seed.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _ipd3qn
from ._config import to_sets

__all__ = [
    "IPD3QNEnv",
    "MazeEnv",
    "USVEnv",
    "MarineNavEnv",
    "CartPolePaperEnv",
    "MountainCarPaperEnv",
    "CartPoleEnv",
    "CartPoleV0Env",
    "MountainCarEnv",
]


class IPD3QNEnv(gym.Env[np.ndarray, np.int64]):
    """The base of ipd3qn's Gymnasium envs: a library env named ``env_name``.

    Args:
        render_mode: ``"rgb_array"`` for the envs on a chart, else None.
        config: a TOML config whose ``[env]`` is the starting point (default: the embedded
            ``configs/<env>.toml``).
        **kwargs: ``[env]`` keys over it (``map``, ``encoding``, ``current={...}``, ...).

    ``reset`` options: ``low``/``high`` (CartPole and MountainCar, as Gymnasium's), and
    ``state``, a full state to start from (as ``ipd3qn trace --init``, angles in radians).
    ``info`` carries the episode's ``score``, the quantity the paper's Definition 1 reads.
    """

    env_name: ClassVar[str]
    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": 8}

    def __init__(self, render_mode: str | None = None, config: str | os.PathLike[str] | None = None, **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"] or ["None"]
            raise ValueError(
                f"render_mode {render_mode!r} is not one of {self.env_name}'s: {', '.join(map(str, modes))}\n"
                "  help: use render_mode=\"rgb_array\" on the chart envs, or leave it out"
            )
        self.render_mode = render_mode
        self._raw = _ipd3qn.RawEnv(
            self.env_name, None if config is None else os.fspath(config), to_sets(kwargs, prefix="env.")
        )
        low, high = self._raw.observation_bounds()
        self.observation_space = spaces.Box(
            np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32
        )
        self.action_space = spaces.Discrete(self._raw.num_actions)
        self._stream_seeded = False

    @property
    def max_episode_steps(self) -> int:
        """The env's own step limit (its ``env.max_steps``): ``truncated`` is set there."""
        return self._raw.max_episode_steps

    @property
    def config(self) -> str:
        """The resolved ``[env]`` section, as TOML."""
        return self._raw.config

    @property
    def state(self) -> list[float]:
        """The full internal state, float64, as Gymnasium's ``env.unwrapped.state``."""
        return self._raw.state()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        opts = dict(options or {})
        low, high, state = opts.pop("low", None), opts.pop("high", None), opts.pop("state", None)
        if opts:
            raise ValueError(
                f"unknown reset options: {', '.join(sorted(map(str, opts)))}\n"
                "  help: the options are low and high (CartPole, MountainCar) and state"
            )
        if seed is None and not self._stream_seeded:
            # Gymnasium's own seed from OS entropy, so the stream is still one seed's.
            seed = self.np_random_seed
            if seed is None or seed < 0:
                seed = int(self.np_random.integers(2**63))
        if seed is not None:
            if not 0 <= int(seed) < 2**128:
                raise ValueError(f"seed {seed} is out of range\n  help: give a seed from 0 to 2**128 - 1")
            self._stream_seeded = True
        obs = self._raw.reset(
            None if seed is None else int(seed),
            None if low is None else float(low),
            None if high is None else float(high),
        )
        if state is not None:
            obs = self._raw.set_state([float(v) for v in state])
        return obs, {"score": self._raw.score()}

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated = self._raw.step(int(action))
        return obs, reward, terminated, truncated, {"score": self._raw.score()}

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self._raw.render()
        return None


class MazeEnv(IPD3QNEnv):
    """The paper's grid maze (``ipd3qn/Maze-v0``): +100 at the goal, -10 on a reef.

    Keyword arguments are ``[env]`` keys of ``configs/maze.toml``: ``map`` (or ``chart``), a
    text chart or Moving AI map; ``encoding`` (``coords``, ``onehot``, ``local``, ``patch``);
    ``connectivity`` (4 or 8); ``start``/``goal`` cells; ``max_steps``; ``guidance``; a
    ``chart_generator`` table for a new chart every episode.
    """

    env_name = "maze"
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, render_mode: str | None = None, config: str | os.PathLike[str] | None = None, **kwargs: Any):
        if "chart" in kwargs:
            if "map" in kwargs:
                raise ValueError("give the chart once: chart= or map=, not both")
            kwargs["map"] = kwargs.pop("chart")
        super().__init__(render_mode=render_mode, config=config, **kwargs)


class USVEnv(MazeEnv):
    """A vessel with Nomoto steering on a sea chart (``ipd3qn/USV-v0``).

    Keyword arguments are ``[env]`` keys of ``configs/usv.toml``: ``map`` (or ``chart``),
    ``vessel={"preset": "zeefakkel"}``, ``current={"speed": 0.5, "direction_deg": 90}``,
    ``rudder_commands_deg``, ``sensors``, ``guidance``, ``random_start_goal``, ...
    """

    env_name = "usv"


class MarineNavEnv(IPD3QNEnv):
    """Lin, McConnell and Englot's marine navigation env (IROS 2023; ``ipd3qn/MarineNav-v0``),
    ported from the authors' code: a 50 m square with vortex cores and circular obstacles,
    an 11-beam sonar, 9 actions (3 accelerations x 3 turn rates), their reward.

    Keyword arguments are ``[env]`` keys of ``configs/marinenav.toml``: ``params`` (a table
    of the authors' parameters, e.g. ``params={"n": 5, "num_obs": 10}``), ``max_steps``.
    Each ``reset`` seeds the authors' numpy ``RandomState`` from this env's stream.
    """

    env_name = "marinenav"


class CartPolePaperEnv(IPD3QNEnv):
    """The paper's CartPole (``ipd3qn/CartPolePaper-v0``): Gymnasium's dynamics, 300 steps,
    training reward -1 on failure and 0.1 otherwise."""

    env_name = "cartpole"


class MountainCarPaperEnv(IPD3QNEnv):
    """The paper's MountainCar (``ipd3qn/MountainCarPaper-v0``): Gymnasium's dynamics, 2000
    steps, training reward ``abs(position + 0.5)``."""

    env_name = "mountaincar"


class CartPoleEnv(IPD3QNEnv):
    """Gymnasium's ``CartPole-v1``, from the Rust core (``ipd3qn/CartPole-v1``)."""

    env_name = "cartpole-v1"


class CartPoleV0Env(IPD3QNEnv):
    """Gymnasium's ``CartPole-v0`` (``ipd3qn/CartPole-v0``)."""

    env_name = "cartpole-v0"


class MountainCarEnv(IPD3QNEnv):
    """Gymnasium's ``MountainCar-v0`` (``ipd3qn/MountainCar-v0``)."""

    env_name = "mountaincar-v0"


ENV_IDS: dict[str, type[IPD3QNEnv]] = {
    "ipd3qn/Maze-v0": MazeEnv,
    "ipd3qn/USV-v0": USVEnv,
    "ipd3qn/MarineNav-v0": MarineNavEnv,
    "ipd3qn/CartPolePaper-v0": CartPolePaperEnv,
    "ipd3qn/MountainCarPaper-v0": MountainCarPaperEnv,
    "ipd3qn/CartPole-v1": CartPoleEnv,
    "ipd3qn/CartPole-v0": CartPoleV0Env,
    "ipd3qn/MountainCar-v0": MountainCarEnv,
}


def register() -> None:
    """Registers the env ids with Gymnasium (``import ipd3qn`` does this)."""
    for env_id, cls in ENV_IDS.items():
        if env_id not in gym.registry:
            # No TimeLimit wrapper: each env truncates at its own env.max_steps.
            gym.register(id=env_id, entry_point=f"{__name__}:{cls.__name__}")
