import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dexlfd

IDS = sorted(dexlfd.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_every_task_passes_gymnasiums_env_checker_and_renders(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=1)
    img = env.render()
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 0, "the image has content"
    env.close()


def rollout(env, seed, steps):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows = [obs]
    rewards, infos = [], []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        rows.append(obs)
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            break
    return rows, np.array(rewards), infos


@pytest.mark.parametrize("env_id", ["dexlfd/PointPush-v0", "dexlfd/ShadowBlockRotateZ-v0"])
def test_reset_and_step_are_deterministic_per_seed(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    ra, rb = rollout(a, 11, 15), rollout(b, 11, 15)
    for oa, ob in zip(ra[0], rb[0]):
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
    np.testing.assert_array_equal(ra[1], rb[1])
    other = rollout(a, 12, 0)[0][0]
    assert not np.array_equal(other["desired_goal"], ra[0][0]["desired_goal"]), "another seed, another goal"


def test_compute_reward_equals_the_step_rewards():
    # point-reach with an action towards the goal: the episode has both rewards, -1 then 0.
    env = gym.make("dexlfd/PointReach-v0")
    obs, _ = env.reset(seed=5)
    ach, des, rewards, succ = [], [], [], []
    for _ in range(env.unwrapped.max_episode_steps):
        a = np.clip((obs["desired_goal"] - obs["achieved_goal"]) * 10, -1, 1)
        obs, r, term, trunc, info = env.step(a)
        ach.append(obs["achieved_goal"])
        des.append(obs["desired_goal"])
        rewards.append(r)
        succ.append(info["is_success"])
        if term or trunc:
            assert trunc and not term, "point-reach runs to its horizon"
            break
    rewards = np.array(rewards)
    assert set(rewards) == {-1.0, 0.0}
    batch = env.unwrapped.compute_reward(np.array(ach), np.array(des), {})
    np.testing.assert_array_equal(batch, rewards)
    assert env.unwrapped.compute_reward(ach[-1], des[-1], {}) == rewards[-1]
    np.testing.assert_array_equal(rewards == 0.0, np.array(succ))
    # Any batch shape.
    grid = env.unwrapped.compute_reward(np.array(ach).reshape(-1, 1, 2), np.array(des).reshape(-1, 1, 2), {})
    assert grid.shape == (len(rewards), 1)

    # Relabelled goals on the block task: the reward of (achieved, achieved) is 0.
    env = gym.make("dexlfd/ShadowBlockRotateZ-v0")
    rows, rewards, _ = rollout(env, 3, 10)
    ach = np.array([o["achieved_goal"] for o in rows[1:]])
    des = np.array([o["desired_goal"] for o in rows[1:]])
    np.testing.assert_array_equal(env.unwrapped.compute_reward(ach, des, {}), rewards)
    np.testing.assert_array_equal(env.unwrapped.compute_reward(ach, ach, {}), np.zeros(len(ach)))


def test_task_configuration_comes_from_make_kwargs():
    env = gym.make("dexlfd/PointPush-v0", horizon=20)
    assert env.unwrapped.max_episode_steps == 20
    rows, rewards, _ = rollout(env, 0, 100)
    assert len(rewards) == 20, "truncated at the configured horizon"
    with pytest.raises(dexlfd.EnvError, match="no_such_field"):
        gym.make("dexlfd/PointPush-v0", no_such_field=1)
    with pytest.raises(dexlfd.EnvError, match="before reset"):
        gym.make("dexlfd/PointReach-v0").unwrapped.step([0.0, 0.0])
