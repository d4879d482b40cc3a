"""Writes a LeRobot dataset (LeRobot's v3.0 format) from the episodes `dexlfd dataset export
--format lerobot` staged: run by the dexlfd binary on `.venv-lerobot`'s interpreter as

    python lerobot_export.py STAGE OUT

STAGE holds manifest.json and one raw little-endian float64 file per episode and array. The
dataset is written by LeRobot's own LeRobotDataset.create / add_frame / save_episode /
finalize; on any error the partial OUT is removed.
"""

import json
import shutil
import sys
from pathlib import Path

import numpy as np

BOOL = {"next.success"}
VIDEO = "observation.images.hand"


def _sha256(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _video_source(episodes):
    """The one hand video every episode was recorded from, if it is here unchanged; else None
    (with the reason printed)."""
    videos = [ep.get("video") for ep in episodes]
    if not all(videos):
        return None
    paths = {v["path"] for v in videos}
    if len(paths) != 1:
        print(f"note: the episodes come from {len(paths)} videos; exported without video", file=sys.stderr)
        return None
    path = Path(paths.pop())
    if not path.is_file():
        print(f"note: the source video {path} is not here; exported without video", file=sys.stderr)
        return None
    want = {v["sha256"] for v in videos if v["sha256"]}
    if want and _sha256(path) not in want:
        print(f"note: {path} is not the recorded video (sha256 differs); exported without video", file=sys.stderr)
        return None
    return path


class _Frames:
    """Frames of a video read forward once: `at(t)` is the latest frame at or before t, RGB."""

    def __init__(self, path: Path):
        import cv2

        self.cv2 = cv2
        self.cap = cv2.VideoCapture(str(path))
        if not self.cap.isOpened():
            raise SystemExit(f"cannot open the video {path}")
        self.fps = self.cap.get(cv2.CAP_PROP_FPS)
        self.index, self.frame = -1, None
        self.shape = (int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT)), int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH)), 3)

    def at(self, t: float):
        want = max(0, int(np.floor(t * self.fps + 1e-6)))
        if want < self.index:
            self.cap.set(self.cv2.CAP_PROP_POS_FRAMES, want)
            self.index = want - 1
        while self.index < want:
            ok, bgr = self.cap.read()
            if not ok:
                break  # past the end: hold the last frame
            self.index += 1
            self.frame = bgr
        return self.cv2.cvtColor(self.frame, self.cv2.COLOR_BGR2RGB)


def main(stage: Path, out: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    m = json.loads((stage / "manifest.json").read_text())
    first = m["episodes"][0]["arrays"]
    features = {}
    for name, a in first.items():
        dtype = "bool" if name in BOOL else "float64"
        features[name] = {"dtype": dtype, "shape": (a["shape"][1],), "names": None}
    video = _video_source(m["episodes"])
    frames = None
    if video is not None:
        frames = _Frames(video)
        features[VIDEO] = {"dtype": "video", "shape": frames.shape, "names": ["height", "width", "channels"]}
    ds = LeRobotDataset.create(
        repo_id=m["repo_id"],
        fps=max(1, round(m["fps"])),
        root=out,
        features=features,
        use_videos=frames is not None,
    )
    task = f"dexlfd {m['task']}"
    for ep in m["episodes"]:
        if set(ep["arrays"]) != set(first):
            raise SystemExit(f"episodes differ in their arrays: {sorted(ep['arrays'])} vs {sorted(first)}")
        arrays = {}
        for name, a in ep["arrays"].items():
            x = np.fromfile(stage / a["file"], dtype="<f8").reshape(a["shape"])
            arrays[name] = x.astype(bool) if name in BOOL else x
        for t in range(ep["steps"]):
            frame = {name: x[t] for name, x in arrays.items()}
            frame["task"] = task
            if frames is not None:
                frame[VIDEO] = frames.at(ep["video"]["times"][t])
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()


if __name__ == "__main__":
    stage, out = Path(sys.argv[1]), Path(sys.argv[2])
    try:
        main(stage, out)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
