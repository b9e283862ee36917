"""ipd3qn: deep Q-learning path planning for unmanned surface vehicles, after "An Improved
Dueling Deep Double-Q Network Based on Prioritized Experience Replay for Path Planning of
Unmanned Surface Vehicles" (IPD3QN), with a Rust core.

- ``import ipd3qn`` registers the Gymnasium envs ``ipd3qn/Maze-v0``, ``ipd3qn/USV-v0``,
  ``ipd3qn/CartPolePaper-v0``, ``ipd3qn/MountainCarPaper-v0`` and Gymnasium's own
  ``ipd3qn/CartPole-v1``, ``ipd3qn/CartPole-v0``, ``ipd3qn/MountainCar-v0``.
- ``ipd3qn.train(...)`` runs the Rust trainer, as ``ipd3qn train`` does.
- ``ipd3qn.Agent.load(path)`` loads a saved ``model.safetensors``.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from . import envs
from ._config import to_sets
from ._ipd3qn import Agent, __version__
from ._ipd3qn import train as _train

__all__ = ["Agent", "envs", "train", "__version__"]


def train(
    env: str | None = None,
    algo: str | None = None,
    seed: int | None = None,
    config: str | os.PathLike[str] | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's --set
    out: str | os.PathLike[str] | None = None,
    episodes: int | None = None,
) -> dict[str, Any]:
    """Trains one agent with the Rust trainer, as ``ipd3qn train`` does.

    Args:
        env: ``maze``, ``usv``, ``cartpole``, ``mountaincar``, ``cartpole-v1``, ... (with
            no ``config``, its embedded ``configs/<env>.toml``).
        algo: ``dqn``, ``d3qn``, ``pdqn``, ``pd2qn``, ``pd3qn`` or ``ipd3qn``.
        seed: the run's seed (``train.seed``).
        config: a TOML config file.
        set: config keys to override, ``{"agent.lr": 0.005, "env.encoding": "patch"}``
            (the CLI's ``--set``).
        out: a directory to write the run into (``plan.toml``, ``episodes.csv``,
            ``evals.csv``, ``model.safetensors``, ``summary.json``), as the CLI does.
        episodes: ``train.episodes``.

    Returns:
        ``{"plan": str, "summary": dict, "episodes": dict, "evals": dict}``: the resolved
        plan as TOML, ``summary.json``, and the rows of ``episodes.csv`` and ``evals.csv``
        as dicts of columns (``pandas.DataFrame(result["episodes"])``).

    Raises:
        ValueError: bad input, with the CLI's message.
        RuntimeError: the run failed (the TD loss diverged).
        KeyboardInterrupt: on Ctrl-C; with ``out``, a ``checkpoint.json`` is left for
            ``ipd3qn train --resume OUT``.

    The GIL is released while the trainer runs.
    """
    return _train(
        env=env,
        algo=algo,
        seed=seed,
        config=None if config is None else os.fspath(config),
        sets=to_sets(set or {}),
        out=None if out is None else os.fspath(out),
        episodes=episodes,
    )


envs.register()
