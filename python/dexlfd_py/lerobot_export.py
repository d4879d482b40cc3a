"""Writes a LeRobot dataset (LeRobot's v3.0 format) from the episodes `dexlfd dataset export
--format lerobot` staged: run by the dexlfd binary on `.venv-lerobot`'s interpreter as

    python lerobot_export.py STAGE OUT

STAGE holds manifest.json, one raw little-endian float64 file per episode and array, and each
`--render` episode's camera frames as their recorded JPEG (or PNG) bytes, one after another. The
dataset is written by LeRobot's own LeRobotDataset.create / add_frame / save_episode /
finalize; on any error the partial OUT is removed.
"""

import json
import shutil
import sys
from pathlib import Path

import numpy as np

BOOL = {"next.success", "observation.hand_detected"}
VIDEO = "observation.images.hand"
CAMERA = "observation.images.camera"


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


def _camera_frames(stage: Path, camera):
    """The episode's camera frames (recorded JPEG or PNG bytes), decoded to RGB."""
    import cv2

    data = (stage / camera["file"]).read_bytes()
    frames, at = [], 0
    for n in camera["sizes"]:
        bgr = cv2.imdecode(np.frombuffer(data[at:at + n], dtype=np.uint8), cv2.IMREAD_COLOR)
        if bgr is None:
            raise SystemExit(f"a camera frame of {camera['file']} does not decode")
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        at += n
    return frames


def main(stage: Path, out: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    m = json.loads((stage / "manifest.json").read_text())
    # Every array any episode has; an episode without one gets NaN (false) rows for it.
    widths = {}
    for ep in m["episodes"]:
        for name, a in ep["arrays"].items():
            if widths.setdefault(name, a["shape"][1]) != a["shape"][1]:
                raise SystemExit(f"episodes differ in the width of {name}")
    filled = sum(set(ep["arrays"]) != set(widths) for ep in m["episodes"])
    if filled:
        print(f"note: {filled} episodes lack some of the arrays {sorted(widths)}; NaN (false) there",
              file=sys.stderr)
    features = {}
    for name, width in widths.items():
        dtype = "bool" if name in BOOL else "float64"
        features[name] = {"dtype": dtype, "shape": (width,), "names": None}
    cameras = [ep.get("camera") for ep in m["episodes"]]
    camera_shape = None
    if all(cameras):
        first = _camera_frames(stage, {"file": cameras[0]["file"], "sizes": cameras[0]["sizes"][:1]})[0]
        camera_shape = first.shape
        features[CAMERA] = {"dtype": "video", "shape": camera_shape, "names": ["height", "width", "channels"]}
    elif any(cameras):
        print(f"note: {sum(map(bool, cameras))} of {len(cameras)} episodes have camera frames; exported without them",
              file=sys.stderr)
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
        use_videos=frames is not None or camera_shape is not None,
    )
    task = f"dexlfd {m['task']}"
    for ep in m["episodes"]:
        arrays = {}
        for name, width in widths.items():
            a = ep["arrays"].get(name)
            if a is None:
                x = np.full((ep["steps"], width), np.nan)
            else:
                x = np.fromfile(stage / a["file"], dtype="<f8").reshape(a["shape"])
            arrays[name] = np.nan_to_num(x, nan=0.0).astype(bool) if name in BOOL else x
        camera = _camera_frames(stage, ep["camera"]) if camera_shape is not None else None
        for t in range(ep["steps"]):
            frame = {name: x[t] for name, x in arrays.items()}
            frame["task"] = task
            if frames is not None:
                frame[VIDEO] = frames.at(ep["video"]["times"][t])
            if camera is not None:
                if camera[t].shape != camera_shape:
                    raise SystemExit(f"camera frames differ in size: {camera[t].shape} vs {camera_shape}")
                frame[CAMERA] = camera[t]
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
