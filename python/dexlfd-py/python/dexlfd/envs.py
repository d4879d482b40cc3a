"""dexlfd's tasks as Gymnasium goal environments.

Every task is registered under ``dexlfd/...`` (see ``ENV_IDS``); ``gymnasium.make`` keyword
arguments other than ``render_mode``, ``width`` and ``height`` are the task's configuration,
the fields of ``dexlfd env --task T --config`` (unknown ones are an error). The conventions are
Gymnasium-Robotics' goal environments: dict observations with ``observation``,
``achieved_goal`` and ``desired_goal``, a vectorised ``compute_reward(achieved, desired,
info)`` that equals the step rewards (so hindsight relabelling computes what the env would
have returned), ``info["is_success"]``, and ``truncated`` at the task's horizon.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

#: Gymnasium id -> dexlfd task name (one table, in the extension module: the CLI's Minari
#: export and import use the same ids).
ENV_IDS: dict[str, str] = dict(_native.gym_ids())


class DexlfdGoalEnv(gym.Env):
    """One dexlfd task (``dexlfd_sim::registry::make``) behind Gymnasium's API.

    ``reset(seed=s)`` starts the same episode as dexlfd's seed ``s`` (``dexlfd env``,
    ``dexlfd rollout``); later resets without a seed draw their episode seeds from
    ``self.np_random``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        task: str,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        **config: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.task = task
        self.config = dict(config)
        self._env = _native.Env(task, json.dumps(self.config) if self.config else None)
        self.env_spec: dict[str, Any] = json.loads(self._env.spec_json())
        s = self.env_spec
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.metadata = dict(self.metadata, render_fps=round(1.0 / s["dt_secs"]))
        self.max_episode_steps: int = s["horizon"]
        box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)  # noqa: E731
        self.observation_space = spaces.Dict(
            {
                "observation": box(s["observation_dim"]),
                "achieved_goal": box(s["goal_dim"]),
                "desired_goal": box(s["goal_dim"]),
            }
        )
        m = float(s["max_action"])
        self.action_space = spaces.Box(-m, m, shape=(s["action_dim"],), dtype=np.float32)
        self._started = False

    @staticmethod
    def _obs(o) -> dict[str, np.ndarray]:
        return {
            "observation": np.asarray(o[0], dtype=np.float64),
            "achieved_goal": np.asarray(o[1], dtype=np.float64),
            "desired_goal": np.asarray(o[2], dtype=np.float64),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            episode_seed = int(seed)
        else:
            episode_seed = int(self.np_random.integers(0, 2**63 - 1))
        obs = self._obs(self._env.reset(episode_seed))
        self._started = True
        return obs, {"is_success": False, "seed": episode_seed}

    def step(self, action):
        if not self._started:
            raise _native.EnvError(f"{self.task}: step() before reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        obs, reward, success, terminated, truncated = self._env.step(a.tolist())
        return self._obs(obs), float(reward), bool(terminated), bool(truncated), {"is_success": bool(success)}

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The task's sparse reward for goal pairs of any batch shape ``(..., goal_dim)``."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        if a.shape != d.shape:
            raise ValueError(f"achieved_goal {a.shape} and desired_goal {d.shape} differ in shape")
        r = np.asarray(self._env.compute_rewards(a.ravel().tolist(), d.ravel().tolist()), dtype=np.float64)
        return r.reshape(a.shape[:-1]) if a.ndim > 1 else r[0]

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        """dexlfd's tasks run to their horizon: never terminated."""
        a = np.asarray(achieved_goal)
        return np.zeros(a.shape[:-1], dtype=bool) if a.ndim > 1 else False

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        """Truncation comes from the horizon, not from the goals."""
        return self.compute_terminated(achieved_goal, desired_goal, info)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: pass render_mode='rgb_array' to gymnasium.make"
            )
            return None
        rgb, shape = self._env.render(self.width, self.height)
        return np.frombuffer(rgb, dtype=np.uint8).reshape(shape)

    def close(self):
        self._env = None
        self._started = False


def register_envs() -> None:
    """Registers every dexlfd task with Gymnasium (done by ``import dexlfd``)."""
    for env_id, task in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="dexlfd.envs:DexlfdGoalEnv", kwargs={"task": task})
