"""ipd3qn: deep Q-learning path planning for unmanned surface vehicles, after "An Improved
Dueling Deep Double-Q Network Based on Prioritized Experience Replay for Path Planning of
Unmanned Surface Vehicles" (IPD3QN), with a Rust core.

- ``import ipd3qn`` registers the Gymnasium envs ``ipd3qn/Maze-v0``, ``ipd3qn/USV-v0``,
  ``ipd3qn/MarineNav-v0`` (Lin et al.'s), ``ipd3qn/CartPolePaper-v0``, ``ipd3qn/MountainCarPaper-v0`` and Gymnasium's own
  ``ipd3qn/CartPole-v1``, ``ipd3qn/CartPole-v0``, ``ipd3qn/MountainCar-v0``.
- ``ipd3qn.train(...)`` runs the Rust trainer, as ``ipd3qn train`` does.
- ``ipd3qn.compare``, ``ipd3qn.usv_bench``, ``ipd3qn.traffic_bench``,
  ``ipd3qn.generalize`` and ``ipd3qn.path_bench`` run the library's experiments, writing the CLI's files and
  returning their table as a dict of columns.
- ``ipd3qn.Agent.load(path)`` loads a saved ``model.safetensors``.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from . import envs
from ._config import to_sets
from ._ipd3qn import Agent, __version__
from ._ipd3qn import compare as _compare
from ._ipd3qn import generalize as _generalize
from ._ipd3qn import path_bench as _path_bench
from ._ipd3qn import train as _train
from ._ipd3qn import traffic_bench as _traffic_bench
from ._ipd3qn import usv_bench as _usv_bench

__all__ = ["Agent", "compare", "envs", "generalize", "path_bench", "traffic_bench", "train", "usv_bench", "__version__"]

PathLike = str | os.PathLike[str]


def _path(p: PathLike | None) -> str | None:
    return None if p is None else os.fspath(p)


def _algos(algos: str | list[str]) -> str:
    return algos if isinstance(algos, str) else ",".join(algos)


def _paths(paths: PathLike | list[PathLike] | None) -> list[str]:
    """One path, a comma-separated list of them (the CLI's `--maps a.txt,dir`), or a list."""
    if paths is None:
        return []
    if isinstance(paths, str):
        return [p.strip() for p in paths.split(",") if p.strip()]
    if isinstance(paths, os.PathLike):
        return [os.fspath(paths)]
    return [os.fspath(p) for p in paths]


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



def compare(
    out: PathLike,
    env: str | None = None,
    algos: str | list[str] = "all",
    seeds: int = 10,
    episodes: int | None = None,
    config: PathLike | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's --set
    map: PathLike | None = None,  # noqa: A002 - the CLI's --map
    jobs: int | None = None,
    smooth: int = 10,
) -> dict[str, list[Any]]:
    """The algorithms over seeds 0..seeds, as ``ipd3qn compare`` runs them: the same run
    directories, ``comparison.{json,csv,md}`` and figures in ``out``, resumed where a run
    finished already. Returns ``comparison.csv`` as a dict of columns.

    Raises ValueError on bad input and KeyboardInterrupt on Ctrl-C (finished runs are kept;
    the same call finishes the rest)."""
    return _compare(
        out=os.fspath(out),
        env=env,
        algos=_algos(algos),
        seeds=seeds,
        episodes=episodes,
        config=_path(config),
        sets=to_sets(set or {}),
        map=_path(map),
        jobs=jobs,
        smooth=smooth,
    )


def usv_bench(
    out: PathLike,
    config: PathLike | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's --set
    map: PathLike | None = None,  # noqa: A002 - the CLI's --map
    algo: str = "ipd3qn",
    episodes: int | None = None,
    seeds: int = 3,
    pairs: int = 100,
    validation_pairs: int = 20,
    pair_seed: int = 1000,
    no_search: bool = False,
    models: list[PathLike] | None = None,
    jobs: int | None = None,
    model: PathLike | list[PathLike] | None = None,
    start_heading: str = "path",
) -> dict[str, list[Any]]:
    """The vessel planners (learned, LOS with tuned gains, 3-decision search) on held-out
    pairs, as ``ipd3qn usv-bench`` runs them; ``models`` (or ``model``, the CLI's
    ``--model``: one path or a comma-separated list) plans with trained models instead of
    training. Writes ``pairs.csv``, ``USV-BENCH.md`` and ``failures/`` in ``out``;
    returns ``pairs.csv`` as a dict of columns."""
    return _usv_bench(
        out=os.fspath(out),
        config=_path(config),
        sets=to_sets(set or {}),
        map=_path(map),
        algo=algo,
        episodes=episodes,
        seeds=seeds,
        pairs=pairs,
        validation_pairs=validation_pairs,
        pair_seed=pair_seed,
        no_search=no_search,
        models=_paths(models) + _paths(model),
        jobs=jobs,
        start_heading=start_heading,
    )


def traffic_bench(
    out: PathLike,
    config: PathLike | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's --set
    models: list[PathLike] | None = None,
    model: PathLike | list[PathLike] | None = None,
    encounters: int = 10,
    charts: list[PathLike] | None = None,
    seed: int = 0,
    gif: bool = False,
    jobs: int | None = None,
) -> dict[str, list[Any]]:
    """The vessel planners among other ships, as ``ipd3qn traffic-bench`` runs them: the
    21 distinct Imazu problems (case 8, case 5 again in every source, left out) and
    ``encounters`` random encounters per coast chart (``charts``,
    default the four in ``maps/coast/``), LOS, VO with COLREG constraints and each model in
    ``models`` (or ``model``, the CLI's ``--model``). Writes ``rows.csv``,
    ``encounters.csv``, ``TRAFFIC-BENCH.md`` and the Imazu figures (with ``gif``, animated
    too) in ``out``; returns
    ``rows.csv`` as a dict of columns."""
    return _traffic_bench(
        out=os.fspath(out),
        config=_path(config),
        sets=to_sets(set or {}),
        models=_paths(models) + _paths(model),
        encounters=encounters,
        charts=_paths(charts),
        seed=seed,
        gif=gif,
        jobs=jobs,
    )


def generalize(
    model: PathLike,
    out: PathLike,
    maps: PathLike | list[PathLike] | None = None,
    pairs: int = 20,
    random_maps: int = 0,
    random_size: int = 16,
    reef_fraction: float = 0.25,
    style: str = "scattered",
    pair_seed: int = 1_000_000,
) -> dict[str, list[Any]]:
    """A trained maze model on charts it never saw (files, directories of them, and
    ``random_maps`` generated ones), against A*, as ``ipd3qn generalize`` runs it. Writes
    ``generalize_pairs.csv`` and ``GENERALIZE.md``; returns the former as columns."""
    return _generalize(
        model=os.fspath(model),
        out=os.fspath(out),
        maps=_paths(maps),
        pairs=pairs,
        random_maps=random_maps,
        random_size=random_size,
        reef_fraction=reef_fraction,
        style=style,
        pair_seed=pair_seed,
    )


def path_bench(
    out: PathLike,
    maps: PathLike | list[PathLike] | None = None,
    random_maps: int = 0,
    random_size: int = 8,
    reef_fraction: float = 0.28,
    scen: PathLike | None = None,
    scen_index: int = 0,
    algos: str | list[str] = "ipd3qn",
    seeds: int = 10,
    episodes: int = 1000,
    encoding: str | None = None,
    connectivity: int | None = None,
    check_every: int = 10,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's --set
    jobs: int | None = None,
    pairs: int = 0,
    pair_seed: int = 0,
) -> dict[str, list[Any]]:
    """Path quality over charts, algorithms and seeds, as ``ipd3qn path-bench`` measures
    it. Writes ``path_bench_runs.csv``, ``path_bench.csv`` and ``path_bench.md``; returns
    the runs' rows as a dict of columns."""
    return _path_bench(
        out=os.fspath(out),
        maps=_paths(maps),
        random_maps=random_maps,
        random_size=random_size,
        reef_fraction=reef_fraction,
        scen=_path(scen),
        scen_index=scen_index,
        algos=_algos(algos),
        seeds=seeds,
        episodes=episodes,
        encoding=encoding,
        connectivity=connectivity,
        check_every=check_every,
        sets=to_sets(set or {}),
        jobs=jobs,
        pairs=pairs,
        pair_seed=pair_seed,
    )


envs.register()
