"""The Shadow block scene beside Gymnasium-Robotics' MuJoCo one (REPRODUCTION.md, "teleop").

For each scene: how often the block falls off the hand under the thesis's exploration noise
(Gaussian 0.2 on the action, a uniformly random action 30% of the time, around the zero
action; 99 steps), the share of step pairs (t, t' > t) whose hindsight-relabelled reward is a
success, and the step response of the first finger's MCP joint (the share of the way from
the neutral pose to its upper limit after 1, 2, 3 control steps).

    .venv/bin/python scripts/block_physics_probe.py [GAIN ...]     (default 0.1 0.05 0.03 0.02 0.01)
"""

import sys

import gymnasium as gym
import gymnasium_robotics
import numpy as np

import dexlfd  # noqa: F401  (registers dexlfd/...)

gym.register_envs(gymnasium_robotics)
EPISODES, STEPS = 20, 99
FF_MCP = 3  # the action and observation index of FFJ3 (MuJoCo: FFJ2) in both scenes


def exploring(env):
    rng = np.random.default_rng(1)
    fell, when, relabel = 0, [], []
    for seed in range(EPISODES):
        obs, _ = env.reset(seed=seed)
        ag = [obs["achieved_goal"]]
        for t in range(STEPS):
            a = np.clip(rng.normal(0.0, 0.2, 20), -1.0, 1.0)
            if rng.random() < 0.3:
                a = rng.uniform(-1.0, 1.0, 20)
            obs, *_ = env.step(a)
            ag.append(obs["achieved_goal"])
        ag = np.array(ag)
        below = np.nonzero(ag[:, 2] < ag[0, 2] - 0.1)[0]
        if len(below):
            fell += 1
            when.append(int(below[0]))
        i, j = np.triu_indices(len(ag), 1)
        relabel.append(np.mean(env.unwrapped.compute_reward(ag[j], ag[i], {}) == 0.0))
    return fell, when, float(np.mean(relabel))


def step_response(env, steps=8):
    obs, _ = env.reset(seed=0)
    q0 = obs["observation"][FF_MCP]
    a = np.zeros(20)
    a[FF_MCP] = 1.0
    q = [env.step(a)[0]["observation"][FF_MCP] for _ in range(steps)]
    return [round(float((x - q0) / (q[-1] - q0)), 2) for x in q[:3]]


def report(name, env):
    fell, when, relabel = exploring(env)
    span = f", after {min(when)}-{max(when)} steps" if when else ""
    print(f"{name}: fell in {fell} of {EPISODES}{span}; relabelled successes {relabel:.3f}; "
          f"FF MCP step response {step_response(env)}")


gains = [float(g) for g in sys.argv[1:]] or [0.1, 0.05, 0.03, 0.02, 0.01]
report("MuJoCo HandManipulateBlockRotateZ-v1",
       gym.make("HandManipulateBlockRotateZ-v1", max_episode_steps=STEPS))
for g in gains:
    report(f"dexlfd shadow-block-rotate-z, position_gain {g}",
           gym.make("dexlfd/ShadowBlockRotateZ-v0", position_gain=g))
