"""Type stubs of the native module (crates/ipd3qn-py/src/lib.rs)."""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

class RawEnv:
    """One library env, as the Gymnasium classes of ``ipd3qn.envs`` drive it."""

    observation_dim: int
    num_actions: int
    max_episode_steps: int
    config: str
    def __init__(self, env: str, config: str | None = None, sets: list[str] = ...) -> None: ...
    def observation_bounds(self) -> tuple[list[float], list[float]]: ...
    def reset(
        self, seed: int | None = None, low: float | None = None, high: float | None = None
    ) -> npt.NDArray[np.float32]: ...
    def step(self, action: int) -> tuple[npt.NDArray[np.float32], float, bool, bool]: ...
    def state(self) -> list[float]: ...
    def set_state(self, state: list[float]) -> npt.NDArray[np.float32]: ...
    def score(self) -> float: ...
    def render(self) -> npt.NDArray[np.uint8] | None: ...

class Agent:
    """A saved model (``model.safetensors``)."""

    metadata: dict[str, str]
    path: str
    @property
    def observation_dim(self) -> int: ...
    @property
    def num_actions(self) -> int: ...
    @staticmethod
    def load(path: str) -> Agent: ...
    def q_values(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def act(self, obs: npt.ArrayLike) -> Any: ...

def train(
    env: str | None = None,
    algo: str | None = None,
    seed: int | None = None,
    config: str | None = None,
    sets: list[str] = ...,
    out: str | None = None,
    episodes: int | None = None,
) -> dict[str, Any]: ...

def compare(
    out: str,
    env: str | None = None,
    algos: str = "all",
    seeds: int = 10,
    episodes: int | None = None,
    config: str | None = None,
    sets: list[str] = ...,
    map: str | None = None,
    jobs: int | None = None,
    smooth: int = 10,
) -> dict[str, list[Any]]: ...
def usv_bench(
    out: str,
    config: str | None = None,
    sets: list[str] = ...,
    map: str | None = None,
    algo: str = "ipd3qn",
    episodes: int | None = None,
    seeds: int = 3,
    pairs: int = 100,
    validation_pairs: int = 20,
    pair_seed: int = 1000,
    no_search: bool = False,
    models: list[str] = ...,
    jobs: int | None = None,
    start_heading: str = "path",
) -> dict[str, list[Any]]: ...
def traffic_bench(
    out: str,
    config: str | None = None,
    sets: list[str] = ...,
    models: list[str] = ...,
    encounters: int = 10,
    charts: list[str] = ...,
    seed: int = 0,
    gif: bool = False,
    jobs: int | None = None,
) -> dict[str, list[Any]]: ...
def generalize(
    model: str,
    out: str,
    maps: list[str] = ...,
    pairs: int = 20,
    random_maps: int = 0,
    random_size: int = 16,
    reef_fraction: float = 0.25,
    style: str = "scattered",
    pair_seed: int = 1000000,
) -> dict[str, list[Any]]: ...
def path_bench(
    out: str,
    maps: list[str] = ...,
    random_maps: int = 0,
    random_size: int = 8,
    reef_fraction: float = 0.28,
    scen: str | None = None,
    scen_index: int = 0,
    algos: str = "ipd3qn",
    seeds: int = 10,
    episodes: int = 1000,
    encoding: str | None = None,
    connectivity: int | None = None,
    check_every: int = 10,
    sets: list[str] = ...,
    jobs: int | None = None,
    pairs: int = 0,
    pair_seed: int = 0,
) -> dict[str, list[Any]]: ...
