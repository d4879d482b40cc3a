"""Hand video in and out: MediaPipe Hands on a video file or camera (``VideoTracker``), and
the project's synthetic hand video, the Shadow hand rendered by PyBullet with known joint
angles (``render_hand_video``).

Loaded by the embedded interpreter (sim::tracking). Thin on purpose: decoding, detection
and drawing only; resampling, retargeting and everything after are in Rust.
"""

import time

from dexlfd_common import import_pybullet


def _import_cv2():
    try:
        import cv2
    except ImportError as e:  # pragma: no cover - names the fix
        raise ImportError("OpenCV (cv2) is not installed in the virtual environment; run "
                          "`make setup`", name="cv2") from e
    return cv2


class VideoTracker:
    """Reads frames from a video file (or camera index) and runs MediaPipe Hands (legacy
    ``solutions.hands``, video mode) on each."""

    def __init__(self, source, is_camera, model_complexity, min_detection_confidence,
                 min_tracking_confidence, max_num_hands):
        cv2 = _import_cv2()
        import mediapipe as mp

        self.cv2 = cv2
        self.is_camera = is_camera
        self.cap = cv2.VideoCapture(int(source) if is_camera else source)
        self.opened = bool(self.cap.isOpened())
        if not self.opened:
            return
        fps = self.cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and fps > 0 and fps < 1000 else 30.0
        self.frames = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self.width = int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH) or 0)
        self.height = int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT) or 0)
        self.hands = mp.solutions.hands.Hands(
            static_image_mode=False,
            max_num_hands=int(max_num_hands),
            model_complexity=int(model_complexity),
            min_detection_confidence=float(min_detection_confidence),
            min_tracking_confidence=float(min_tracking_confidence),
        )
        self.index = 0
        self.t0 = time.monotonic()

    def info(self):
        """Stream facts; ``opened`` is False when OpenCV could not open the source (then
        nothing else is set)."""
        if not self.opened:
            return {"opened": False}
        return {"opened": True, "fps": self.fps, "frames": self.frames, "width": self.width,
                "height": self.height}

    def next(self):
        """The next frame as (t, detected, world[63], image[63], label, score, decode_ms,
        track_ms), or None at the end of the video."""
        t_start = time.perf_counter()
        ok, bgr = self.cap.read()
        if not ok:
            return None
        if self.is_camera:
            t = time.monotonic() - self.t0
        else:
            t = self.index / self.fps
        self.index += 1
        rgb = self.cv2.cvtColor(bgr, self.cv2.COLOR_BGR2RGB)
        t_decoded = time.perf_counter()
        res = self.hands.process(rgb)
        t_tracked = time.perf_counter()
        decode_ms = (t_decoded - t_start) * 1e3
        track_ms = (t_tracked - t_decoded) * 1e3
        if not res.multi_hand_world_landmarks:
            return (t, False, [], [], "", 0.0, decode_ms, track_ms)
        world = [c for lm in res.multi_hand_world_landmarks[0].landmark
                 for c in (lm.x, lm.y, lm.z)]
        image = [c for lm in res.multi_hand_landmarks[0].landmark for c in (lm.x, lm.y, lm.z)]
        cls = res.multi_handedness[0].classification[0]
        return (t, True, world, image, cls.label, float(cls.score), decode_ms, track_ms)

    def close(self):
        try:
            if self.opened:
                self.hands.close()
        finally:
            self.cap.release()


def render_hand_video(urdf_path, joint_names, frames, out_path, fps, width, height,
                      distance_m, fov_deg, skin_rgba, yaw_deg, pitch_deg):
    """Renders the hand at each joint configuration (a list of lists in ``joint_names``
    order) on a white background, and writes the frames to ``out_path`` (mp4v). The camera
    looks at the palm from ``distance_m``, turned ``yaw_deg`` about the vertical axis (positive:
    towards +x) and raised ``pitch_deg``. Returns the number of frames written."""
    import math

    cv2 = _import_cv2()
    import numpy as np

    p = import_pybullet()
    c = p.connect(p.DIRECT)
    try:
        hand = p.loadURDF(urdf_path, [0, 0, 0], [0, 0, 0, 1], useFixedBase=True,
                          physicsClientId=c)
        index = {}
        for i in range(p.getNumJoints(hand, physicsClientId=c)):
            index[p.getJointInfo(hand, i, physicsClientId=c)[1].decode()] = i
        joints = [index[n] for n in joint_names]
        for link in range(-1, p.getNumJoints(hand, physicsClientId=c)):
            p.changeVisualShape(hand, link, rgbaColor=list(skin_rgba), physicsClientId=c)
        writer = cv2.VideoWriter(out_path, cv2.VideoWriter_fourcc(*"mp4v"), float(fps),
                                 (int(width), int(height)))
        if not writer.isOpened():
            raise IOError("OpenCV cannot write the video file %s" % out_path)
        n = 0
        view = proj = None
        for q in frames:
            for j, v in zip(joints, q):
                p.resetJointState(hand, j, v, 0.0, physicsClientId=c)
            if view is None:
                # Aim at the palm once (the camera stays put while the fingers move): the
                # palm's -y side faces the camera, fingers up.
                palm = p.getLinkState(hand, index["WRJ1"], computeForwardKinematics=True,
                                      physicsClientId=c)[4]
                target = [palm[0], palm[1], palm[2] + 0.05]
                yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
                eye = [target[0] + distance_m * math.sin(yaw) * math.cos(pitch),
                       target[1] - distance_m * math.cos(yaw) * math.cos(pitch),
                       target[2] + distance_m * math.sin(pitch)]
                view = p.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=c)
                proj = p.computeProjectionMatrixFOV(fov_deg, width / height, 0.01,
                                                    distance_m * 4, physicsClientId=c)
            _, _, rgba, _, seg = p.getCameraImage(int(width), int(height), view, proj,
                                                  renderer=p.ER_TINY_RENDERER,
                                                  lightDirection=[0.3, -1.0, 1.0],
                                                  physicsClientId=c)
            img = np.asarray(rgba, dtype=np.uint8).reshape(int(height), int(width), 4)
            rgb = img[:, :, :3].copy()
            rgb[np.asarray(seg).reshape(int(height), int(width)) < 0] = 255
            writer.write(rgb[:, :, ::-1].copy())
            n += 1
        writer.release()
        return n
    finally:
        p.disconnect(physicsClientId=c)
