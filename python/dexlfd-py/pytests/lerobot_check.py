"""`dexlfd dataset export --format lerobot`, read back by LeRobot's own LeRobotDataset (the
numbers; a teleop recording's hand video, tracked keypoints and `--render` camera frames). Run
by `make test` (python/dexlfd-py/tests/python_package.rs) and `make test-lerobot` in
.venv-lerobot (LeRobot with torch; not in .venv):

    python lerobot_check.py DEXLFD_BIN
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import dexlfd

exe = str(Path(sys.argv[1]).resolve())
task = {"grip": True, "horizon": 30, "threshold": 0.1, "goal_range": 0.6}
with tempfile.TemporaryDirectory() as tmp:
    tmp = Path(tmp)
    subprocess.run([exe, "expert", "--task-config", json.dumps(task), "--episodes", "3", "--out", tmp / "push"],
                   check=True, capture_output=True)
    subprocess.run([exe, "dataset", "export", tmp / "push", "--format", "lerobot", "--out", tmp / "lr"], check=True)
    ours = dexlfd.Dataset(tmp / "push")
    lr = LeRobotDataset("dexlfd/lr", root=tmp / "lr")
    assert lr.num_episodes == len(ours) == 3, lr.num_episodes
    assert lr.num_frames == sum(len(e) for e in ours)
    assert lr.fps == round(1 / ours.index["dt_secs"])
    # The stored frames (float64 parquet columns) are our numbers exactly; LeRobotDataset's items
    # (torch tensors, float32 by LeRobot's own transform) are their float32 roundings.
    files = sorted((tmp / "lr" / "data").rglob("*.parquet"))
    table = pa.concat_tables([pq.read_table(f) for f in files]).sort_by("index")
    assert table.schema.field("observation.state").type.value_type == pa.float64()
    stored = table.to_pylist()
    i = 0
    for k, e in enumerate(ours):
        for t in range(len(e)):
            f, s = lr[i], stored[i]
            assert int(f["episode_index"]) == k and int(f["frame_index"]) == t
            np.testing.assert_array_equal(s["observation.state"], e.observations[t])
            np.testing.assert_array_equal(s["observation.achieved_goal"], e.achieved_goals[t])
            np.testing.assert_array_equal(s["observation.desired_goal"], e.desired_goals[t])
            np.testing.assert_array_equal(s["action"], e.actions[t])
            np.testing.assert_array_equal(s["next.reward"], [e.rewards[t]])
            np.testing.assert_array_equal(s["next.success"], [e.successes[t]])
            np.testing.assert_array_equal(f["observation.state"].numpy(), e.observations[t].astype(np.float32))
            np.testing.assert_array_equal(f["action"].numpy(), e.actions[t].astype(np.float32))
            assert f["task"] == "dexlfd point-push"
            i += 1
    # A second export to the same folder is refused.
    again = subprocess.run([exe, "dataset", "export", tmp / "push", "--format", "lerobot", "--out", tmp / "lr"],
                           capture_output=True, text=True)
    assert again.returncode != 0 and "exists" in again.stderr
    print(f"LeRobotDataset read back {i} frames of 3 episodes exactly (dexlfd {dexlfd.__version__})")

    # A teleop recording from a hand video: each frame carries the video frame its step was
    # retargeted from (the session's sample-and-hold at start_t_secs + k dt).
    run = lambda *a: subprocess.run([exe, *map(str, a)], check=True, capture_output=True, cwd=tmp)  # noqa: E731
    run("hand-video", "--out", "v.mp4", "--seconds", "6")
    run("record", "--video", "v.mp4", "--task", "shadow-block-rotate-z", "--task-config", '{"horizon": 20}',
        "--hindsight-goals", "--render", "--out", "tele")
    run("dataset", "export", "tele", "--format", "lerobot", "--out", "lr-tele")
    ours = dexlfd.Dataset(tmp / "tele")
    lr = LeRobotDataset("dexlfd/lr-tele", root=tmp / "lr-tele", video_backend="pyav")
    assert sorted(lr.meta.video_keys) == ["observation.images.camera", "observation.images.hand"], lr.meta.video_keys
    # The tracked hand: the stored columns are the recording's keypoints (NaN where no hand).
    files = sorted((tmp / "lr-tele" / "data").rglob("*.parquet"))
    stored = pa.concat_tables([pq.read_table(f) for f in files]).sort_by("index").to_pylist()
    i = 0
    for e in ours:
        kp = e.keypoints.reshape(len(e) + 1, 63)
        for t in range(len(e)):
            np.testing.assert_array_equal(stored[i]["observation.hand_keypoints"], kp[t])
            assert np.ravel(stored[i]["observation.hand_detected"]).tolist() == [not np.isnan(kp[t]).any()]
            i += 1
    assert any(np.ravel(s["observation.hand_detected"]).all() for s in stored), "the hand was tracked in some frames"
    import cv2

    cap, frames = cv2.VideoCapture(str(tmp / "v.mp4")), []
    while (ok_frame := cap.read())[0]:
        frames.append(cv2.cvtColor(ok_frame[1], cv2.COLOR_BGR2RGB).astype(np.float32))
    i, checked, hand_own, hand_other = 0, 0, [], []
    for e in ours:
        t0 = float(e.metadata["extra"]["start_t_secs"])
        for t in range(len(e)):
            if t % 4 == 0:
                img = lr[i]["observation.images.hand"].numpy().transpose(1, 2, 0) * 255
                k = int(np.floor((t0 + e.sim_time[t]) * 30 + 1e-6))
                err = {d: np.abs(img - frames[min(max(k + d, 0), len(frames) - 1)]).mean() for d in range(-6, 7)}
                # The nearest source frame (AV1 is lossy) is the step's own, not a neighbour;
                # where the video holds still, neighbours are alike (within 0.05 grey level).
                assert err[0] <= min(err.values()) + 0.05, (i, err)
                hand_own.append(err[0])
                hand_other.append(min(v for d, v in err.items() if abs(d) >= 2))
                checked += 1
            i += 1
    assert i == lr.num_frames
    assert np.mean(hand_own) < np.mean(hand_other), (np.mean(hand_own), np.mean(hand_other))
    # The camera frame of each observation (`--render`): each frame of the video LeRobot
    # encoded (lossy) is nearest to the recorded frame it came from, of the episode's frames.
    i, cam_checked, own, other = 0, 0, [], []
    for k, e in enumerate(ours):
        cam = ours.camera(k).astype(np.float32)
        for t in range(len(e)):
            if t % 4 == 0:
                img = lr[i]["observation.images.camera"].numpy().transpose(1, 2, 0) * 255
                assert img.shape == cam[t].shape, (img.shape, cam[t].shape)
                err = np.abs(img[None] - cam[: len(e)]).mean(axis=(1, 2, 3))
                # Nearest to its own frame (within 0.5 grey level: a still hand renders alike).
                assert err[t] < 8 and err[t] <= err.min() + 0.5, (i, t, err[t], err.min())
                own.append(err[t])
                other.append(np.delete(err, t).min())
                cam_checked += 1
            i += 1
print(f"and {checked} video frames of a teleop recording match the frames their steps were retargeted from "
      f"(mean abs error {np.mean(hand_own):.2f}; {np.mean(hand_other):.2f} two or more frames away); "
      f"{cam_checked} camera frames match the recorded ones (mean abs error {np.mean(own):.2f} grey levels; "
      f"{np.mean(other):.2f} to the nearest other frame)")
