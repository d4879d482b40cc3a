"""Type stubs of the `dexlfd` package."""

import os
from typing import Any, Iterator

import gymnasium as gym
import numpy as np

from ._native import DatasetError as DatasetError
from ._native import DexlfdError as DexlfdError
from ._native import EnvError as EnvError
from ._native import RetargetError as RetargetError

__version__: str
ENV_IDS: dict[str, str]

def tasks() -> list[str]: ...
def register_envs() -> None: ...

class DexlfdGoalEnv(gym.Env):
    task: str
    config: dict[str, Any]
    env_spec: dict[str, Any]
    max_episode_steps: int
    width: int
    height: int
    def __init__(
        self, task: str, render_mode: str | None = None, width: int = 320, height: int = 240, **config: Any
    ) -> None: ...
    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]: ...
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]: ...
    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray | np.float64: ...
    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray | bool: ...
    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray | bool: ...
    def render(self) -> np.ndarray | None: ...

class Episode:
    observations: np.ndarray
    achieved_goals: np.ndarray
    desired_goals: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    successes: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    sim_time: np.ndarray
    metadata: dict[str, Any]
    joint_targets: np.ndarray | None
    joint_positions: np.ndarray | None
    keypoints: np.ndarray | None
    def __len__(self) -> int: ...
    def arrays(self) -> dict[str, np.ndarray]: ...

class Dataset:
    path: str
    index: dict[str, Any]
    def __init__(self, path: str | os.PathLike) -> None: ...
    @property
    def task(self) -> str: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Episode: ...
    def __iter__(self) -> Iterator[Episode]: ...
    def camera(self, i: int) -> np.ndarray | None: ...

class Retargeted:
    joints: np.ndarray
    action: np.ndarray
    loss: float
    iterations: int
    converged: bool
    held: bool

class Retargeter:
    def __init__(
        self,
        method: str = "vector",
        scale: float = 1.2,
        filter: str = "one-euro",
        wrist: str = "neutral",
        hand: str = "right",
        hold_missing: bool = True,
    ) -> None: ...
    @staticmethod
    def joint_names() -> list[str]: ...
    def retarget(self, keypoints: Any, t_secs: float) -> Retargeted: ...
    def calibrate(self, frames: Any) -> tuple[float, int]: ...
    def reset(self) -> None: ...
