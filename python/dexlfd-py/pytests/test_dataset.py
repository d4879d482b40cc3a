import json

import numpy as np
import pytest

import dexlfd


@pytest.fixture()
def synth(tmp_path, dexlfd_cli):
    dexlfd_cli("dataset", "synth", "--out", tmp_path / "ds", "--episodes", "3", "--steps", "20")
    return tmp_path / "ds"


def test_dataset_reads_what_the_cli_reports(synth, dexlfd_cli):
    info = json.loads(dexlfd_cli("dataset", "info", synth, "--json").stdout)
    ds = dexlfd.Dataset(synth)
    assert len(ds) == info["episodes"] == 3
    assert ds.task == info["task"]
    episodes = list(ds)
    assert sum(len(e) for e in episodes) == info["total_steps"]
    assert np.mean([e.rewards.sum() for e in episodes]) == pytest.approx(info["mean_return"], abs=1e-9)
    assert np.mean([e.metadata["success"] for e in episodes]) == pytest.approx(info["success_rate"])
    for e, entry in zip(episodes, ds.index["episodes"]):
        t = len(e)
        assert t == entry["steps"]
        assert e.observations.shape == (t + 1, ds.index["dims"]["observation"])
        assert e.actions.shape == (t, ds.index["dims"]["action"])
        assert e.achieved_goals.shape[0] == t + 1 and e.desired_goals.shape[0] == t
        assert e.joint_targets.shape == (t + 1, 24)
        assert e.metadata["return"] == pytest.approx(e.rewards.sum())
        assert e.metadata["source_kind"] == "synthetic"
        assert np.isfinite(e.observations).all()
    assert ds[-1].metadata["file"] == episodes[-1].metadata["file"]
    with pytest.raises(IndexError):
        ds[3]


def test_a_corrupt_episode_raises_the_clis_message(synth, dexlfd_cli):
    f = sorted((synth / "episodes").glob("*.mcap"))[1]
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    ds = dexlfd.Dataset(synth)
    ds[0]  # the others still read
    with pytest.raises(dexlfd.DatasetError) as err:
        ds[1]
    cli = dexlfd_cli("dataset", "stats", synth, check=False)
    assert cli.returncode != 0
    assert str(err.value) in cli.stderr, (str(err.value), cli.stderr)


def test_a_missing_dataset_raises_the_clis_message(tmp_path, dexlfd_cli):
    with pytest.raises(dexlfd.DatasetError) as err:
        dexlfd.Dataset(tmp_path / "nothing")
    cli = dexlfd_cli("dataset", "info", tmp_path / "nothing", check=False)
    assert cli.returncode != 0 and str(err.value) in cli.stderr, (str(err.value), cli.stderr)
