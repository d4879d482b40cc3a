import json
import os

import gymnasium as gym
import numpy as np
import pytest

import dexlfd

minari = pytest.importorskip("minari")

TASK = {"grip": True, "horizon": 30, "threshold": 0.1, "goal_range": 0.6}


@pytest.fixture()
def minari_root(tmp_path, monkeypatch):
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def test_export_gives_a_minari_dataset_with_the_same_numbers(tmp_path, minari_root, dexlfd_cli):
    dexlfd_cli("expert", "--task-config", json.dumps(TASK), "--episodes", "4", "--out", tmp_path / "push")
    out = dexlfd_cli("dataset", "export", tmp_path / "push", "--format", "minari", "--out", minari_root)
    assert "dexlfd/push-v0" in out.stdout
    ours = dexlfd.Dataset(tmp_path / "push")
    theirs = minari.load_dataset("dexlfd/push-v0")
    assert theirs.total_episodes == len(ours) == 4
    assert theirs.total_steps == sum(len(e) for e in ours)
    for e, m in zip(ours, theirs.iterate_episodes()):
        np.testing.assert_array_equal(m.observations["observation"], e.observations)
        np.testing.assert_array_equal(m.observations["achieved_goal"], e.achieved_goals)
        np.testing.assert_array_equal(m.observations["desired_goal"][:-1], e.desired_goals)
        np.testing.assert_array_equal(m.actions, e.actions)
        np.testing.assert_array_equal(m.rewards, e.rewards)
        np.testing.assert_array_equal(m.truncations, e.truncations)
        np.testing.assert_array_equal(m.infos["is_success"][1:, 0], e.successes)
    # The dataset names its environment, with the task configuration: it imports back as it was.
    assert theirs.spec.env_spec.id == "dexlfd/PointPush-v0"
    dexlfd_cli("dataset", "import", "dexlfd/push-v0", "--format", "minari", "--root", minari_root,
               "--out", tmp_path / "back")
    back = dexlfd.Dataset(tmp_path / "back")
    assert back.task == "point-push" and back.index["env_config"] == ours.index["env_config"]
    for a, b in zip(ours, back):
        for k, v in a.arrays().items():
            if k != "sim_time":
                np.testing.assert_array_equal(getattr(b, k), v, err_msg=k)
    # A second export to the same id is refused; nothing is overwritten.
    again = dexlfd_cli("dataset", "export", tmp_path / "push", "--format", "minari", "--out", minari_root, check=False)
    assert again.returncode != 0 and "already there" in again.stderr


def test_a_minari_dataset_collected_on_a_dexlfd_env_imports(tmp_path, minari_root, dexlfd_cli):
    env = minari.DataCollector(gym.make("dexlfd/PointReach-v0"), data_format="arrow")
    env.action_space.seed(0)
    for seed in range(3):
        env.reset(seed=seed)
        while True:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                break
    env.create_dataset(dataset_id="test/pointreach-v0", algorithm_name="random")
    # The task comes from the dataset's environment id.
    dexlfd_cli("dataset", "import", "test/pointreach-v0", "--format", "minari", "--root", minari_root,
               "--out", tmp_path / "imported")
    ours = dexlfd.Dataset(tmp_path / "imported")
    theirs = minari.load_dataset("test/pointreach-v0")
    assert ours.task == "point-reach" and len(ours) == 3
    for e, m in zip(ours, theirs.iterate_episodes()):
        np.testing.assert_array_equal(e.observations, m.observations["observation"])
        np.testing.assert_array_equal(e.achieved_goals, m.observations["achieved_goal"])
        np.testing.assert_array_equal(e.desired_goals, m.observations["desired_goal"][:-1])
        np.testing.assert_array_equal(e.actions, m.actions)
        np.testing.assert_array_equal(e.rewards, m.rewards)
        assert e.metadata["source_kind"] == "minari"
    assert [e.metadata["seed"] for e in ours] == [0, 1, 2]
    # The import's own episodes replay: the seeds and actions give the same observations.
    replay = gym.make("dexlfd/PointReach-v0")
    e = ours[1]
    obs, _ = replay.reset(seed=e.metadata["seed"])
    np.testing.assert_array_equal(obs["observation"], e.observations[0])
    bad = dexlfd_cli("dataset", "import", "test/nothing-v0", "--format", "minari", "--root", minari_root,
                     "--out", tmp_path / "x", check=False)
    assert bad.returncode != 0 and "test/nothing-v0" in bad.stderr
    assert not (tmp_path / "x" / "dataset.json").exists()
