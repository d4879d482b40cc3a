"""Gymnasium-Robotics goal environments for dexlfd's `gym:<id>` adapter (sim::gym).

Plain lists in and out; the spec facts (goal distance kind and thresholds) are read from the
environment so that dexlfd's Rust `compute_reward` matches the env's own.
"""


class GymEnv:
    def __init__(self, env_id):
        import gymnasium as gym
        import gymnasium_robotics  # noqa: F401  (registers the robotics envs)

        gym.register_envs(gymnasium_robotics)
        self.env = gym.make(env_id)
        self.env_id = env_id

    def spec(self):
        env = self.env
        u = env.unwrapped
        obs_space = env.observation_space
        out = {
            "observation_dim": int(obs_space["observation"].shape[0]),
            "goal_dim": int(obs_space["desired_goal"].shape[0]),
            "action_dim": int(env.action_space.shape[0]),
            "max_action": float(env.action_space.high[0]),
            "horizon": int(env.spec.max_episode_steps or 50),
            "dt_secs": float(getattr(u, "dt", 0.04)),
        }
        if hasattr(u, "rotation_threshold"):
            out["kind"] = "hand_manipulate"
            out["distance_threshold"] = float(u.distance_threshold)
            out["rotation_threshold"] = float(u.rotation_threshold)
            out["target_position"] = str(u.target_position)
            out["target_rotation"] = str(u.target_rotation)
        else:
            out["kind"] = "euclidean"
            out["distance_threshold"] = float(u.distance_threshold)
            out["target_range"] = float(getattr(u, "target_range", 0.0) or 0.0)
        return out

    @staticmethod
    def _obs(o):
        return [list(map(float, o["observation"])), list(map(float, o["achieved_goal"])),
                list(map(float, o["desired_goal"]))]

    def reset(self, seed):
        o, _ = self.env.reset(seed=int(seed))
        self.env.action_space.seed(int(seed))
        return self._obs(o)

    def step(self, action):
        import numpy as np

        o, r, terminated, truncated, info = self.env.step(np.asarray(action, dtype=np.float64))
        return self._obs(o) + [float(r), bool(info.get("is_success", 0.0) > 0.5),
                               bool(terminated), bool(truncated)]

    def compute_reward(self, achieved, desired):
        """The env's own reward for goal pairs (rows), for checking ours."""
        import numpy as np

        a = np.asarray(achieved, dtype=np.float64)
        d = np.asarray(desired, dtype=np.float64)
        return [float(x) for x in self.env.unwrapped.compute_reward(a, d, {})]

    def bench(self, n, seed):
        """Seconds for n steps of a plain Python loop (zero actions, resets at the horizon)."""
        import time

        import numpy as np

        self.env.reset(seed=int(seed))
        a = np.zeros(self.env.action_space.shape)
        t0 = time.perf_counter()
        for _ in range(n):
            _, _, terminated, truncated, _ = self.env.step(a)
            if terminated or truncated:
                self.env.reset()
        return time.perf_counter() - t0

    def render(self):
        return None

    def close(self):
        self.env.close()
