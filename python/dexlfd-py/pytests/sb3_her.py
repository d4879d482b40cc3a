"""Stable-Baselines3's DDPG + HER on dexlfd/PointReach-v0: the env is a drop-in Gymnasium goal
env for SB3's HerReplayBuffer (which relabels with env.compute_reward). Run by `make test`
(python/dexlfd-py/tests/python_package.rs) and `make test-sb3` in .venv-lerobot (SB3 and
torch beside LeRobot; not in .venv).

    python sb3_her.py [STEPS]
"""

import sys

import gymnasium as gym
import numpy as np
from stable_baselines3 import DDPG, HerReplayBuffer

import dexlfd

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 500
env = gym.make("dexlfd/PointReach-v0")
model = DDPG(
    "MultiInputPolicy",
    env,
    replay_buffer_class=HerReplayBuffer,
    replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
    learning_starts=100,
    batch_size=64,
    seed=0,
    verbose=0,
)
model.learn(total_timesteps=steps)
buf = model.replay_buffer
n = buf.size()
assert n * buf.n_envs >= steps - 1, f"the buffer holds {n} steps"
# HER relabels through the env's compute_reward: a sampled batch's rewards are the task's
# rewards of its (relabelled) goals.
batch = buf.sample(256)
ach = batch.next_observations["achieved_goal"].numpy()
des = batch.observations["desired_goal"].numpy()
expected = env.unwrapped.compute_reward(ach, des, {})
got = batch.rewards.numpy().reshape(-1)
assert np.array_equal(expected, got), "HER's rewards equal compute_reward"
assert (got == 0).any() and (got == -1).any(), "relabelled successes and failures both occur"
obs, _ = env.reset(seed=0)
action, _ = model.predict(obs, deterministic=True)
assert env.action_space.contains(action.astype(np.float32))
print(f"SB3 DDPG+HER trained {steps} steps on dexlfd/PointReach-v0 (dexlfd {dexlfd.__version__}); "
      f"{int((got == 0).sum())} of 256 sampled rewards relabelled to success")
