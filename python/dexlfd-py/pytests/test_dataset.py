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


def test_camera_frames_are_the_recorded_jpegs_decoded(tmp_path, dexlfd_cli):
    import cv2
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    dexlfd_cli("lmc", "synth", "--out", tmp_path / "frames.jsonl", "--seconds", "2")
    dexlfd_cli("record", "--lmc-log", tmp_path / "frames.jsonl", "--task", "shadow-block-rotate-z",
               "--task-config", '{"horizon": 20}', "--hindsight-goals", "--keep-failures", "--render",
               "--out", tmp_path / "ds")
    ds = dexlfd.Dataset(tmp_path / "ds")
    cam = ds.camera(0)
    assert cam.dtype == np.uint8 and cam.shape == (len(ds[0]) + 1, 240, 320, 3), cam.shape
    assert ds.camera(-1).shape[0] == len(ds[-1]) + 1
    # The official MCAP reader's /camera/image messages, decoded by OpenCV (another JPEG
    # decoder: equal up to rounding): each of our frames is nearest to its own.
    with open(tmp_path / "ds" / ds[0].metadata["file"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        theirs = [cv2.cvtColor(cv2.imdecode(np.frombuffer(m.data, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
                  for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/image"])]
    assert len(theirs) == len(cam)
    for k, ref in enumerate(theirs):
        err = np.abs(cam.astype(float) - ref).mean(axis=(1, 2, 3))
        assert err[k] < 1.0 and err[k] == err.min(), (k, err[k], err.min())
    assert not np.array_equal(cam[0], cam[-1]), "the frames change over the episode"
    with pytest.raises(IndexError):
        ds.camera(len(ds))


def test_an_episode_without_camera_frames_has_none(synth):
    assert dexlfd.Dataset(synth).camera(0) is None
