"""Minari export and import for `dexlfd dataset export|import --format minari` (embedded in the
dexlfd binary; the Rust side reads and writes the dexlfd datasets).

Arrays cross the boundary as (bytearray of float64, shape) pairs.
"""

import json
import os

import numpy as np


def _arr(pair, dtype=np.float64):
    buf, shape = pair
    return np.frombuffer(buf, dtype=dtype).reshape(shape)


def _pair(a):
    a = np.ascontiguousarray(a, dtype=np.float64)
    return bytearray(a.tobytes()), list(a.shape)


def _minari(root):
    # Minari reads its datasets folder from the environment on every call.
    os.environ["MINARI_DATASETS_PATH"] = os.path.abspath(root)
    import minari

    return minari


def _env_spec(env_id, task, config):
    """The Gymnasium spec Minari stores with the dataset: `import dexlfd`'s registration for
    dexlfd's tasks (with the task configuration as its kwargs), Gymnasium-Robotics' own for
    theirs. Nothing is imported or made here."""
    from gymnasium.envs.registration import EnvSpec

    if env_id is None:
        return None
    if task.startswith("gym:"):
        import gymnasium as gym
        import gymnasium_robotics  # noqa: F401  (registers the ids)

        return gym.spec(env_id)
    return EnvSpec(id=env_id, entry_point="dexlfd.envs:DexlfdGoalEnv", kwargs={"task": task, **config})


def export(root, dataset_id, spec_json, episodes, description, env_id, task, config_json):
    """Writes `episodes` (dicts as `dexlfd.Dataset` gets them from the extension module) as the
    Minari dataset `dataset_id` under `root`; returns its folder."""
    minari = _minari(root)
    from gymnasium import spaces
    from minari.data_collector import EpisodeBuffer

    config = json.loads(config_json) or {}

    spec = json.loads(spec_json)

    def box(n):
        return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)

    observation_space = spaces.Dict(
        {
            "observation": box(spec["observation_dim"]),
            "achieved_goal": box(spec["goal_dim"]),
            "desired_goal": box(spec["goal_dim"]),
        }
    )
    m = float(spec["max_action"]) if spec["max_action"] is not None else np.inf
    action_space = spaces.Box(-m, m, shape=(spec["action_dim"],), dtype=np.float64)
    buffers = []
    for i, ep in enumerate(episodes):
        meta = ep["metadata"]
        # Observation t carries the goal in force when action t was taken (dexlfd's desired
        # goals); the final observation keeps the last one.
        goals = _arr(ep["desired_goals"])
        desired = np.vstack([goals, goals[-1:]])
        obs = {
            "observation": _arr(ep["observations"]),
            "achieved_goal": _arr(ep["achieved_goals"]),
            "desired_goal": desired,
        }
        succ = _arr(ep["successes"], np.uint8).astype(bool)
        # One column, not a flat vector: minari 0.5.3's arrow storage cannot read back infos
        # whose per-step value is a scalar.
        infos = {"is_success": np.concatenate([[False], succ])[:, None]}
        seed = meta["seed"] if meta["seed"] < 2**63 else None
        buffers.append(
            EpisodeBuffer(
                id=i,
                seed=seed,
                observations=obs,
                actions=np.clip(_arr(ep["actions"]), -m, m),
                rewards=list(_arr(ep["rewards"])),
                terminations=list(_arr(ep["terminations"], np.uint8).astype(bool)),
                truncations=list(_arr(ep["truncations"], np.uint8).astype(bool)),
                infos=infos,
            )
        )
    ds = minari.create_dataset_from_buffers(
        dataset_id,
        buffers,
        env=_env_spec(env_id, task, config),
        observation_space=observation_space,
        action_space=action_space,
        algorithm_name=description,
        author="dexlfd",
        description=description,
        data_format="arrow",
    )
    return os.path.join(os.environ["MINARI_DATASETS_PATH"], dataset_id)


def read(root, dataset_id):
    """A Minari dataset's episodes as dicts of (bytearray, shape) pairs, plus the Gymnasium id of
    its environment where it has one (or None)."""
    minari = _minari(root)
    ds = minari.load_dataset(dataset_id)
    env_spec = getattr(ds.spec, "env_spec", None)
    env_id = env_spec.id if env_spec is not None else None
    kwargs = dict(env_spec.kwargs or {}) if env_spec is not None else {}
    config = {k: v for k, v in kwargs.items() if k not in ("task", "render_mode", "width", "height")}
    seeds = {int(m["id"]): m.get("seed") for m in ds.storage.get_episode_metadata(ds.episode_indices)}
    out = []
    for ep in ds.iterate_episodes():
        o = ep.observations
        if not isinstance(o, dict) or not {"observation", "achieved_goal", "desired_goal"} <= set(o):
            raise ValueError(
                f"{dataset_id}: episode {ep.id} has no goal-env observations "
                "(a dict with observation, achieved_goal and desired_goal)"
            )
        out.append(
            {
                "observations": _pair(o["observation"]),
                "achieved_goals": _pair(o["achieved_goal"]),
                "desired_goals": _pair(np.asarray(o["desired_goal"])[:-1]),
                "actions": _pair(np.asarray(ep.actions).reshape(len(ep.actions), -1)),
                "rewards": _pair(ep.rewards),
                "seed": -1 if seeds.get(int(ep.id)) is None else int(seeds[int(ep.id)]),
                "id": int(ep.id),
            }
        )
    return env_id, json.dumps(config), out
