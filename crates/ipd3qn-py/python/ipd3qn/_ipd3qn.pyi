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
