"""dexlfd's MCAP demo datasets as NumPy arrays (the reader of ``dexlfd dataset``)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Iterator

import numpy as np

from . import _native


def _array(pair, dtype=np.float64) -> np.ndarray:
    buf, shape = pair
    return np.frombuffer(buf, dtype=dtype).reshape(shape)


@dataclass
class Episode:
    """One episode; ``T`` transitions.

    - ``observations`` (T+1, obs_dim) and ``achieved_goals`` (T+1, goal_dim), the reset
      included; ``desired_goals`` (T, goal_dim), the goal in force when each action was taken;
      ``actions`` (T, action_dim); ``rewards``, ``successes``, ``terminations``,
      ``truncations`` (T,); ``sim_time`` (T+1,).
    - Hand-side arrays where the episode has them: ``joint_targets`` and ``joint_positions``
      (T+1, 24), ``keypoints`` (T+1, 21, 3) with NaN where no hand was tracked.
    - ``metadata``: task, dt_secs, success, return, seed, source_kind, source_path, operator,
      hindsight_goals, extra, env_config_json, file.
    """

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
    joint_targets: np.ndarray | None = None
    joint_positions: np.ndarray | None = None
    keypoints: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rewards)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the episode by name."""
        names = [
            "observations", "achieved_goals", "desired_goals", "actions", "rewards",
            "successes", "terminations", "truncations", "sim_time",
            "joint_targets", "joint_positions", "keypoints",
        ]
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


class Dataset:
    """A dexlfd dataset directory (``dataset.json`` plus ``episodes/*.mcap``).

    ``len(ds)``, ``ds[i]`` (negative indices count from the end) and ``for ep in ds`` give
    :class:`Episode` objects; each episode is read and checked against ``dataset.json`` when it
    is asked for. A missing, corrupt or mismatching file raises :class:`dexlfd.DatasetError`
    with the message ``dexlfd dataset`` prints for it.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self._native = _native.Dataset(self.path)
        self.index: dict[str, Any] = json.loads(self._native.index_json())

    @property
    def task(self) -> str:
        return self.index["task"]

    def __len__(self) -> int:
        return len(self._native)

    def __getitem__(self, i: int) -> Episode:
        n = len(self)
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"dataset indices are integers, not {type(i).__name__}")
        i = int(i)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"episode index out of range (the dataset has {n})")
        d = self._native.episode(i)
        meta = d.pop("metadata")
        optional = {k: _array(d.pop(k)) for k in ("joint_targets", "joint_positions", "keypoints") if k in d}
        bools = {k: _array(d.pop(k), np.bool_) for k in ("successes", "terminations", "truncations")}
        return Episode(**{k: _array(v) for k, v in d.items()}, **bools, **optional, metadata=meta)

    def __iter__(self) -> Iterator[Episode]:
        for i in range(len(self)):
            yield self[i]

    def camera(self, i: int) -> np.ndarray | None:
        """Episode ``i``'s camera frames, one per observation, decoded: uint8 RGB of shape
        (T+1, height, width, 3); ``None`` for an episode recorded without ``--render``."""
        n = len(self)
        i = int(i) + (n if int(i) < 0 else 0)
        if not 0 <= i < n:
            raise IndexError(f"episode index out of range (the dataset has {n})")
        pair = self._native.camera(i)
        return None if pair is None else _array(pair, np.uint8)

    def __repr__(self) -> str:
        return f"Dataset({self.path!r}: {self.task}, {len(self)} episodes)"
