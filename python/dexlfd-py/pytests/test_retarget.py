import numpy as np
import pytest

import dexlfd


def test_retargeter_gives_the_numbers_of_dexlfd_retarget(shared_data, dexlfd_cli, tmp_path):
    video = shared_data / "human_hand_video.mediapipe.npz"
    out = tmp_path / "joints.npz"
    # MediaPipe labels the hand of an unmirrored video "Left": the CLI's default rule flips
    # it to the right hand, which is what the Python retargeter is given.
    dexlfd_cli("retarget", "--keypoints", video, "--out", out)
    cli = np.load(out)
    src = np.load(video)
    assert src["detected"].all() and set(src["handedness"]) == {"Left"}
    fps = float(src["fps"])
    r = dexlfd.Retargeter()
    joints = np.array([r.retarget(k.astype(np.float64), t_secs=i / fps).joints for i, k in enumerate(src["world_landmarks"])])
    assert joints.shape == cli["joints"].shape == (len(src["world_landmarks"]), 24)
    assert np.abs(joints - cli["joints"]).max() < 1e-12
    assert len(r.joint_names()) == 24


def test_retargeter_options_and_bad_frames():
    r = dexlfd.Retargeter(method="dexpilot", filter="none", hold_missing=True)
    with pytest.raises(dexlfd.RetargetError, match="no hand"):
        r.retarget(None, t_secs=0.0)
    k = np.zeros((21, 3))
    with pytest.raises(dexlfd.RetargetError):
        dexlfd.Retargeter(hold_missing=False).retarget(k, t_secs=0.0)
    with pytest.raises(ValueError, match="shape"):
        r.retarget(np.zeros((20, 3)), t_secs=0.0)
    with pytest.raises(dexlfd.RetargetError, match="unknown retargeting method"):
        dexlfd.Retargeter(method="magic")
    with pytest.raises(dexlfd.RetargetError, match="unknown filter"):
        dexlfd.Retargeter(filter="kalman")


def test_a_nan_frame_is_held_over(shared_data):
    kp = np.load(shared_data / "human_hand_video.mediapipe.npz")["world_landmarks"].astype(np.float64)
    r = dexlfd.Retargeter()
    first = r.retarget(kp[0], t_secs=0.0)
    assert not first.held and first.joints.shape == (24,) and first.action.shape == (20,)
    bad = kp[1].copy()
    bad[5, 1] = np.nan
    held = r.retarget(bad, t_secs=1 / 30)
    assert held.held
    np.testing.assert_array_equal(held.joints, first.joints)
    assert not r.retarget(kp[2], t_secs=2 / 30).held
    r.reset()
    with pytest.raises(dexlfd.RetargetError, match="no hand"):
        r.retarget(None, t_secs=3 / 30)


def test_calibration_gives_the_numbers_of_dexlfd_retarget_calibrate(shared_data, dexlfd_cli, tmp_path):
    video = shared_data / "human_hand_video.mediapipe.npz"
    out = tmp_path / "joints.npz"
    p = dexlfd_cli("retarget", "--keypoints", video, "--out", out, "--calibrate", "10", "--wrist", "from-orientation")
    src = np.load(video)
    kp, fps = src["world_landmarks"].astype(np.float64), float(src["fps"])
    r = dexlfd.Retargeter(wrist="from-orientation")
    scale, used = r.calibrate(kp[:10])
    assert used == 10 and f"calibrated on {used} frames: scale {scale:.3f}" in p.stderr
    joints = np.array([r.retarget(k, t_secs=i / fps).joints for i, k in enumerate(kp)])
    np.testing.assert_array_equal(joints, np.load(out)["joints"])
