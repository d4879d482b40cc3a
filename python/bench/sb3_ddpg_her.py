"""Stable-Baselines3 DDPG + HER on a Gymnasium-Robotics task: the anchor of `dexlfd bench train`.

Same settings as the dexlfd side: one environment, actor and critic 3 x 256, batch 256,
HER `future` with k = 4, 2 episodes then 40 gradient steps per cycle, torch on one thread.
Prints one JSON object with the same fields as `dexlfd bench train --json`.

    .venv-bench/bin/python python/bench/sb3_ddpg_her.py [--task FetchPush-v4] [--cycles 10]
"""

import argparse
import json
import time

import gymnasium as gym
import gymnasium_robotics
import numpy as np
import torch
from stable_baselines3 import DDPG, HerReplayBuffer
from stable_baselines3.common.noise import NormalActionNoise


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="FetchPush-v4")
    p.add_argument("--cycles", type=int, default=10)
    p.add_argument("--updates", type=int, default=400)
    a = p.parse_args()
    torch.set_num_threads(1)
    gym.register_envs(gymnasium_robotics)
    env = gym.make(a.task)
    horizon = env.spec.max_episode_steps
    n_act = env.action_space.shape[0]
    model = DDPG(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        policy_kwargs=dict(net_arch=[256, 256, 256]),
        batch_size=256,
        train_freq=(2, "episode"),
        gradient_steps=40,
        learning_starts=horizon,
        action_noise=NormalActionNoise(np.zeros(n_act), 0.2 * np.ones(n_act)),
        device="cpu",
        seed=0,
        verbose=0,
    )
    steps = a.cycles * 2 * horizon
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    e2e = steps / (time.perf_counter() - t)
    t = time.perf_counter()
    model.train(gradient_steps=a.updates, batch_size=256)
    ups = a.updates / (time.perf_counter() - t)
    x, y = torch.rand(256, 256), torch.rand(256, 256)
    rates = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(60):
            x @ y
        rates.append(2 * 256**3 * 60 / (time.perf_counter() - t) / 1e9)
    print(
        json.dumps(
            {
                "task": "gym:" + a.task,
                "implementation": f"stable-baselines3 {__import__('stable_baselines3').__version__}, torch {torch.__version__}",
                "hidden": [256, 256, 256],
                "batch_size": 256,
                "replay_k": 4,
                "updates": a.updates,
                "updates_per_sec": ups,
                "env_steps": steps,
                "end_to_end_steps_per_sec": e2e,
                "matmul_256_gflops": sorted(rates)[2],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
