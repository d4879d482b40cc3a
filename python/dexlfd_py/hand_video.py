"""Hand video in and out: MediaPipe Hands on a video file or camera (``VideoTracker``), the
project's synthetic hand video, the Shadow hand rendered by PyBullet with known joint angles
(``HandRenderer``, ``render_hand_video``), and a rendered hand tracked frame by frame
(``RenderedHandTracker``, for dexlfd's goal-directed operator).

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


def _hands(model_complexity, min_detection_confidence, min_tracking_confidence,
           max_num_hands):
    """MediaPipe Hands (legacy ``solutions.hands``) in video mode."""
    import mediapipe as mp

    return mp.solutions.hands.Hands(
        static_image_mode=False,
        max_num_hands=int(max_num_hands),
        model_complexity=int(model_complexity),
        min_detection_confidence=float(min_detection_confidence),
        min_tracking_confidence=float(min_tracking_confidence),
    )


def _tracked(hands, rgb, t, decode_ms):
    """MediaPipe on one RGB image: (t, detected, world[63], image[63], label, score,
    decode_ms, track_ms)."""
    t0 = time.perf_counter()
    res = hands.process(rgb)
    track_ms = (time.perf_counter() - t0) * 1e3
    if not res.multi_hand_world_landmarks:
        return (t, False, [], [], "", 0.0, decode_ms, track_ms)
    world = [c for lm in res.multi_hand_world_landmarks[0].landmark for c in (lm.x, lm.y, lm.z)]
    image = [c for lm in res.multi_hand_landmarks[0].landmark for c in (lm.x, lm.y, lm.z)]
    cls = res.multi_handedness[0].classification[0]
    return (t, True, world, image, cls.label, float(cls.score), decode_ms, track_ms)


class VideoTracker:
    """Reads frames from a video file (or camera index) and runs MediaPipe Hands (legacy
    ``solutions.hands``, video mode) on each."""

    def __init__(self, source, is_camera, model_complexity, min_detection_confidence,
                 min_tracking_confidence, max_num_hands):
        cv2 = _import_cv2()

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
        self.hands = _hands(model_complexity, min_detection_confidence,
                            min_tracking_confidence, max_num_hands)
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
        return _tracked(self.hands, rgb, t, (time.perf_counter() - t_start) * 1e3)

    def close(self):
        try:
            if self.opened:
                self.hands.close()
        finally:
            self.cap.release()


class HandRenderer:
    """The Shadow hand of ``urdf_path`` drawn by PyBullet's TinyRenderer at given joint
    configurations, on white: the project's synthetic hand camera. The camera looks at the
    palm from ``distance_m``, turned ``yaw_deg`` about the vertical axis (positive: towards
    +x) and raised ``pitch_deg``; it is aimed once, at the first configuration, and stays put
    while the fingers move."""

    def __init__(self, urdf_path, joint_names, width, height, distance_m, fov_deg, skin_rgba,
                 yaw_deg, pitch_deg):
        p = import_pybullet()
        self.p = p
        self.c = c = p.connect(p.DIRECT)
        self.hand = p.loadURDF(urdf_path, [0, 0, 0], [0, 0, 0, 1], useFixedBase=True,
                               physicsClientId=c)
        self.index = {}
        for i in range(p.getNumJoints(self.hand, physicsClientId=c)):
            self.index[p.getJointInfo(self.hand, i, physicsClientId=c)[1].decode()] = i
        self.joints = [self.index[n] for n in joint_names]
        for link in range(-1, p.getNumJoints(self.hand, physicsClientId=c)):
            p.changeVisualShape(self.hand, link, rgbaColor=list(skin_rgba), physicsClientId=c)
        self.width, self.height = int(width), int(height)
        self.camera = (distance_m, fov_deg, yaw_deg, pitch_deg)
        self.view = self.proj = None

    def rgb(self, q):
        """The hand at configuration ``q`` (``joint_names`` order) as an RGB array."""
        import math

        import numpy as np

        p, c = self.p, self.c
        for j, v in zip(self.joints, q):
            p.resetJointState(self.hand, j, v, 0.0, physicsClientId=c)
        if self.view is None:
            # The palm's -y side faces the camera, fingers up.
            distance_m, fov_deg, yaw_deg, pitch_deg = self.camera
            palm = p.getLinkState(self.hand, self.index["WRJ1"], computeForwardKinematics=True,
                                  physicsClientId=c)[4]
            target = [palm[0], palm[1], palm[2] + 0.05]
            yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
            eye = [target[0] + distance_m * math.sin(yaw) * math.cos(pitch),
                   target[1] - distance_m * math.cos(yaw) * math.cos(pitch),
                   target[2] + distance_m * math.sin(pitch)]
            self.view = p.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=c)
            self.proj = p.computeProjectionMatrixFOV(fov_deg, self.width / self.height, 0.01,
                                                     distance_m * 4, physicsClientId=c)
        _, _, rgba, _, seg = p.getCameraImage(self.width, self.height, self.view, self.proj,
                                              renderer=p.ER_TINY_RENDERER,
                                              lightDirection=[0.3, -1.0, 1.0],
                                              physicsClientId=c)
        img = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        rgb = img[:, :, :3].copy()
        rgb[np.asarray(seg).reshape(self.height, self.width) < 0] = 255
        return rgb

    def close(self):
        try:
            self.p.disconnect(physicsClientId=self.c)
        except Exception:
            pass


class RenderedHandTracker:
    """A hand that is drawn, then tracked: each configuration is rendered by a
    :class:`HandRenderer` and the image goes through MediaPipe Hands in video mode, as a
    camera frame of a person's hand would (dexlfd's goal-directed operator)."""

    def __init__(self, renderer_args, model_complexity, min_detection_confidence,
                 min_tracking_confidence, max_num_hands):
        self.renderer = HandRenderer(*renderer_args)
        self.hands = _hands(model_complexity, min_detection_confidence,
                            min_tracking_confidence, max_num_hands)

    def track(self, q, t):
        """The hand at ``q``, rendered at time ``t`` and tracked: the tuple of
        ``VideoTracker.next``."""
        t0 = time.perf_counter()
        rgb = self.renderer.rgb(q)
        return _tracked(self.hands, rgb, t, (time.perf_counter() - t0) * 1e3)

    def close(self):
        try:
            self.hands.close()
        finally:
            self.renderer.close()


def render_hand_video(urdf_path, joint_names, frames, out_path, fps, width, height,
                      distance_m, fov_deg, skin_rgba, yaw_deg, pitch_deg):
    """Renders the hand at each joint configuration (a list of lists in ``joint_names``
    order) with a :class:`HandRenderer`, and writes the frames to ``out_path`` (mp4v).
    Returns the number of frames written."""
    cv2 = _import_cv2()
    renderer = HandRenderer(urdf_path, joint_names, width, height, distance_m, fov_deg,
                            skin_rgba, yaw_deg, pitch_deg)
    try:
        writer = cv2.VideoWriter(out_path, cv2.VideoWriter_fourcc(*"mp4v"), float(fps),
                                 (int(width), int(height)))
        if not writer.isOpened():
            raise IOError("OpenCV cannot write the video file %s" % out_path)
        n = 0
        for q in frames:
            writer.write(renderer.rgb(q)[:, :, ::-1].copy())
            n += 1
        writer.release()
        return n
    finally:
        renderer.close()
