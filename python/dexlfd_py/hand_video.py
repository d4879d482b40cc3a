"""Hand video in and out: MediaPipe Hands on a video file or camera (``VideoTracker``) and on
images that arrive one at a time (``ImageTracker``, the operator console's browser camera), the
project's synthetic hand video, the Shadow hand rendered by PyBullet with known joint angles
(``HandRenderer``, ``render_hand_video``), and a rendered hand tracked frame by frame
(``RenderedHandTracker``, for dexlfd's goal-directed operator), and video as YUV4MPEG2 for
Chromium's fake camera (``write_y4m``).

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
    ``solutions.hands``, video mode) on each.

    A file's orientation flag (phone videos) is applied, so frames are tracked upright. Every
    ``SURVEY_EVERY``-th frame also goes through a second, two-hand detector (still images,
    the lite model), so that a recording can say when two hands were in view and which one
    the tracker followed; it costs one detection per ``SURVEY_EVERY`` frames."""

    SURVEY_EVERY = 30

    def __init__(self, source, is_camera, model_complexity, min_detection_confidence,
                 min_tracking_confidence, max_num_hands):
        cv2 = _import_cv2()

        self.cv2 = cv2
        self.is_camera = is_camera
        self.cap = cv2.VideoCapture(int(source) if is_camera else source)
        self.opened = bool(self.cap.isOpened())
        if not self.opened:
            return
        self.rotation = 0
        if not is_camera:
            self.cap.set(cv2.CAP_PROP_ORIENTATION_AUTO, 1)
            self.rotation = int(round(self.cap.get(cv2.CAP_PROP_ORIENTATION_META) or 0)) % 360
        fps = self.cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and fps > 0 and fps < 1000 else 30.0
        self.frames = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self.width = int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH) or 0)
        self.height = int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT) or 0)
        if self.rotation in (90, 270):
            self.width, self.height = self.height, self.width
        self.hands = _hands(model_complexity, min_detection_confidence,
                            min_tracking_confidence, max_num_hands)
        self.min_detection_confidence = float(min_detection_confidence)
        self.surveyor = None
        self.surveyed = 0
        self.two_hands = 0
        self.followed = {}
        self.index = 0
        self.t0 = time.monotonic()

    def info(self):
        """Stream facts; ``opened`` is False when OpenCV could not open the source (then
        nothing else is set). ``rotation``: the file's orientation flag in degrees (0 when it
        has none), applied to every frame; width and height are those of the upright frame."""
        if not self.opened:
            return {"opened": False}
        return {"opened": True, "fps": self.fps, "frames": self.frames, "width": self.width,
                "height": self.height, "rotation": self.rotation}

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
        surveyed = self.index % self.SURVEY_EVERY == 0
        self.index += 1
        rgb = self.cv2.cvtColor(bgr, self.cv2.COLOR_BGR2RGB)
        out = _tracked(self.hands, rgb, t, (time.perf_counter() - t_start) * 1e3)
        if surveyed:
            t0 = time.perf_counter()
            self._survey(rgb, out[4] if out[1] else "")
            out = out[:7] + (out[7] + (time.perf_counter() - t0) * 1e3,)
        return out

    def _survey(self, rgb, followed):
        if self.surveyor is None:
            import mediapipe as mp

            self.surveyor = mp.solutions.hands.Hands(
                static_image_mode=True, max_num_hands=2, model_complexity=0,
                min_detection_confidence=self.min_detection_confidence)
        res = self.surveyor.process(rgb)
        self.surveyed += 1
        if res.multi_hand_landmarks and len(res.multi_hand_landmarks) >= 2:
            self.two_hands += 1
            self.followed[followed] = self.followed.get(followed, 0) + 1

    def survey(self):
        """The two-hand survey so far: frames surveyed, those with two hands in view, and
        for those the tracker's label of the hand it followed (``""``: none)."""
        return {"surveyed": self.surveyed, "two_hands": self.two_hands,
                "followed": dict(self.followed)}

    def close(self):
        try:
            if self.opened:
                self.hands.close()
                if self.surveyor is not None:
                    self.surveyor.close()
        finally:
            self.cap.release()


class ImageTracker:
    """MediaPipe Hands (video mode) on encoded images that arrive one at a time: the operator
    console's browser camera, whose frames come over a WebSocket as JPEG.

    Finds up to two hands; when there are two, follows the one labelled ``prefer_label`` (the
    MediaPipe label of the hand the Shadow hand is, for the console's handedness rule)."""

    def __init__(self, model_complexity, min_detection_confidence, min_tracking_confidence):
        self.cv2 = _import_cv2()
        self.hands = _hands(model_complexity, min_detection_confidence,
                            min_tracking_confidence, 2)

    def track(self, data, t, prefer_label):
        """One image (bytes OpenCV decodes: JPEG, PNG) at time ``t``: the tracked tuple of
        ``VideoTracker.next`` plus the number of hands found, or None when the bytes are not
        an image."""
        import numpy as np

        t_start = time.perf_counter()
        bgr = self.cv2.imdecode(np.frombuffer(data, dtype=np.uint8), self.cv2.IMREAD_COLOR)
        if bgr is None:
            return None
        rgb = self.cv2.cvtColor(bgr, self.cv2.COLOR_BGR2RGB)
        decode_ms = (time.perf_counter() - t_start) * 1e3
        t0 = time.perf_counter()
        res = self.hands.process(rgb)
        track_ms = (time.perf_counter() - t0) * 1e3
        found = res.multi_hand_world_landmarks or []
        if not found:
            return (t, False, [], [], "", 0.0, decode_ms, track_ms, 0)
        labels = [h.classification[0] for h in res.multi_handedness]
        pick = next((i for i, c in enumerate(labels) if c.label == prefer_label), 0)
        world = [c for lm in found[pick].landmark for c in (lm.x, lm.y, lm.z)]
        image = [c for lm in res.multi_hand_landmarks[pick].landmark for c in (lm.x, lm.y, lm.z)]
        cls = labels[pick]
        return (t, True, world, image, cls.label, float(cls.score), decode_ms, track_ms,
                len(found))

    def close(self):
        self.hands.close()


def write_y4m(src, out_path, width, height, max_frames):
    """The first ``max_frames`` frames of the video ``src``, scaled to ``width`` x ``height``,
    as an uncompressed YUV4MPEG2 file (4:2:0): what Chromium's fake camera plays
    (``--use-file-for-fake-video-capture``). Returns (frames written, fps)."""
    cv2 = _import_cv2()
    cap = cv2.VideoCapture(src)
    if not cap.isOpened():
        return (0, 0.0)
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    rate = int(round(fps))
    n = 0
    with open(out_path, "wb") as f:
        f.write(f"YUV4MPEG2 W{width} H{height} F{rate}:1 Ip A1:1 C420jpeg\n".encode())
        while n < max_frames:
            ok, bgr = cap.read()
            if not ok:
                break
            bgr = cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA)
            f.write(b"FRAME\n")
            f.write(cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV_I420).tobytes())
            n += 1
    cap.release()
    return (n, float(rate))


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
                      distance_m, fov_deg, skin_rgba, yaw_deg, pitch_deg, mirrored=False,
                      rotation_flag=0):
    """Renders the hand at each joint configuration (a list of lists in ``joint_names``
    order) with a :class:`HandRenderer`, and writes the frames to ``out_path`` (mp4v).
    Variants for the tests of what a recording reports: ``mirrored`` (the image flipped left
    to right, so it shows a left hand), ``rotation_flag`` (90, 180 or 270: the frames stored turned back by
    that angle, with the MP4 orientation flag that turns them upright, as phones write).
    Returns the number of frames written."""
    import numpy as np

    cv2 = _import_cv2()
    rotation_flag = int(rotation_flag) % 360
    if rotation_flag not in (0, 90, 180, 270):
        raise ValueError("rotation_flag must be 0, 90, 180 or 270, not %d" % rotation_flag)
    renderer = HandRenderer(urdf_path, joint_names, width, height, distance_m, fov_deg,
                            skin_rgba, yaw_deg, pitch_deg)
    store = {90: cv2.ROTATE_90_COUNTERCLOCKWISE, 180: cv2.ROTATE_180,
             270: cv2.ROTATE_90_CLOCKWISE}.get(rotation_flag)

    def frame(q):
        rgb = renderer.rgb(q)
        if mirrored:
            rgb = rgb[:, ::-1]
        bgr = np.ascontiguousarray(rgb[:, :, ::-1])
        return bgr if store is None else cv2.rotate(bgr, store)

    try:
        writer = None
        n = 0
        for q in frames:
            img = frame(q)
            if writer is None:
                h, w = img.shape[:2]
                writer = cv2.VideoWriter(out_path, cv2.VideoWriter_fourcc(*"mp4v"), float(fps),
                                         (w, h))
                if not writer.isOpened():
                    raise IOError("OpenCV cannot write the video file %s" % out_path)
            writer.write(img)
            n += 1
        if writer is not None:
            writer.release()
        if rotation_flag:
            _set_mp4_rotation(out_path, rotation_flag)
        return n
    finally:
        renderer.close()


def _set_mp4_rotation(path, degrees):
    """Writes the display rotation of an MP4's first track (its ``tkhd`` matrix, ISO/IEC
    14496-12 section 8.3.2) in place: the flag a phone sets for a video held upright."""
    import struct

    with open(path, "rb") as f:
        data = bytearray(f.read())

    def find(start, end, names):
        i = start
        while i + 8 <= end:
            size, kind = struct.unpack(">I4s", data[i:i + 8])
            header = 8
            if size == 1:
                size = struct.unpack(">Q", data[i + 8:i + 16])[0]
                header = 16
            if size < header:
                break
            if kind.decode("latin-1") == names[0]:
                return (i, header) if len(names) == 1 else find(i + header, i + size, names[1:])
            i += size
        raise ValueError("%s has no %s box" % (path, "/".join(names)))

    i, header = find(0, len(data), ["moov", "trak", "tkhd"])
    version = data[i + header]
    # version/flags, then times, track id, reserved and duration (32- or 64-bit), reserved,
    # layer, alternate group, volume, reserved; then the 3x3 matrix.
    matrix_at = i + header + 4 + (32 if version == 1 else 20) + 8 + 8
    one = 1 << 16
    cos, sin = {90: (0, 1), 180: (-1, 0), 270: (0, -1)}[degrees]
    matrix = [cos * one, sin * one, 0, -sin * one, cos * one, 0, 0, 0, 1 << 30]
    data[matrix_at:matrix_at + 36] = struct.pack(">9i", *matrix)
    with open(path, "wb") as f:
        f.write(data)
