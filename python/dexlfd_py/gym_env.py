"""Gymnasium-Robotics goal environments for dexlfd's `gym:<id>` adapter (sim::gym).

Plain lists in and out; the spec facts (goal distance kind and thresholds) are read from the
environment so that dexlfd's Rust `compute_reward` matches the env's own.

The robot's joint positions and velocities in each observation are read through index arrays
built once per env (`_indexed_joint_reads`) instead of gymnasium-robotics' name lookups per
joint; the values are the same (tests in sim/tests/envs.rs compare both readers step by step).
"""


# --- Joint reads (sim::gym::GymConfig::stock_joint_reads) -------------------------------------
#
# gymnasium-robotics' `mujoco_utils.robot_get_obs` looks every joint whose name starts with
# "robot" up by name and copies its slice of `qpos` / `qvel`, once per step: 15 joints of
# Fetch, 24 of the Shadow hand, about 40% of a Fetch step's time (BENCHMARKS.md). The indexed reader below gives the same arrays from one fancy
# index each. It is installed on the env's own instance (its `_utils` attribute, through which
# the robotics envs call these helpers), so nothing else in the process changes; joints of more
# than one coordinate (free, ball), which the stock helper would stack differently, keep the
# stock reader.

def _indexed_joint_reads(env):
    """Installs the indexed `robot_get_obs` on `env` (unwrapped); whether it did."""
    import types

    import mujoco
    import numpy as np

    try:
        from gymnasium_robotics.utils import mujoco_utils
    except ImportError:
        return False
    if getattr(env, "_utils", None) is not mujoco_utils:
        return False
    stock = mujoco_utils.robot_get_obs
    model, cache = env.model, {}
    one_dof = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)

    def indices(joint_names):
        key = tuple(joint_names)
        if key not in cache:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
                   for n in key if n.startswith("robot")]
            ok = ids and all(i != -1 and model.jnt_type[i] in one_dof for i in ids)
            cache[key] = (np.array([model.jnt_qposadr[i] for i in ids]),
                          np.array([model.jnt_dofadr[i] for i in ids])) if ok else None
        return cache[key]

    def robot_get_obs(m, data, joint_names):
        idx = indices(joint_names) if m is model and data.qpos is not None and joint_names \
            else None
        if idx is None:
            return stock(m, data, joint_names)
        return np.squeeze(data.qpos[idx[0]]), np.squeeze(data.qvel[idx[1]])

    utils = types.SimpleNamespace(**vars(mujoco_utils))
    utils.robot_get_obs = robot_get_obs
    env._utils = utils
    return True


# --- The scene for viewers (sim::gym::GymEnv::write_scene / scene_poses) ---------------------
#
# Built from the compiled MuJoCo model: every body with visible geoms (groups 0-2, as MuJoCo's
# own viewer shows by default; mocap markers left out) becomes a URDF link, its geoms the link's
# visuals (boxes, spheres, cylinders, capsules; meshes written as binary STL from the compiled
# vertices, so scale and mesh frame are already applied; a plane as a thin box of its size).
# Bodies welded to the world hang from it by fixed joints; moving ones by floating joints at
# their pose in the model's reference configuration, moved by the recorded transforms.

SCENE_GENERATOR_VERSION = 1

_GEOM_PLANE, _GEOM_SPHERE, _GEOM_CAPSULE, _GEOM_ELLIPSOID, _GEOM_CYLINDER, _GEOM_BOX, \
    _GEOM_MESH = 0, 2, 3, 4, 5, 6, 7


def link_name(name):
    """A MuJoCo body name as a URDF link name that is also one rerun entity-path part."""
    out = "".join(c if c.isalnum() or c in "_-" else "_" for c in name)
    return out or "body"


def _rpy(quat_wxyz):
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a unit quaternion."""
    import math

    w, x, y, z = (float(v) for v in quat_wxyz)
    r20 = 2.0 * (x * z - w * y)
    roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _origin(pos, quat_wxyz):
    r, p, y = _rpy(quat_wxyz)
    return (f'<origin xyz="{pos[0]:.9g} {pos[1]:.9g} {pos[2]:.9g}" '
            f'rpy="{r:.9g} {p:.9g} {y:.9g}"/>')


def _stl_bytes(vertices, faces):
    """Binary STL of a triangle mesh (normals from the winding)."""
    import numpy as np

    tri = vertices[faces].astype(np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(norm > 0, n / np.maximum(norm, 1e-30), 0.0).astype(np.float32)
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"], rec["v"] = n, tri
    header = b"dexlfd scene mesh".ljust(80, b" ")
    return header + np.uint32(len(faces)).tobytes() + rec.tobytes()


class _Scene:
    """The visible bodies of a MuJoCo model and their URDF, with the mesh files it names."""

    def __init__(self, env_id, model):
        import mujoco

        m = model
        # The joints' origins: the model's reference configuration (qpos0), so the model and
        # its hash do not depend on the env's state when it was written.
        data = mujoco.MjData(m)
        mujoco.mj_forward(m, data)
        self.bodies = []  # (body id, link name)
        self.meshes = {}  # file name -> STL bytes
        links, joints = [], []
        used = {"world": 0}
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or f"{i}"  # noqa: E731
        visuals = {}
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            rgba = m.geom_rgba[g]
            if m.geom_matid[g] >= 0 and list(rgba) == [0.5, 0.5, 0.5, 1.0]:
                rgba = m.mat_rgba[m.geom_matid[g]]
            if m.geom_group[g] > 2 or rgba[3] <= 0.0 or m.body_mocapid[b] >= 0:
                continue
            shape = self._shape(m, g, name)
            if shape is None:
                continue
            pos, quat = m.geom_pos[g], m.geom_quat[g]
            if int(m.geom_type[g]) == _GEOM_PLANE:
                pos = pos - 0.001 * _zaxis(quat)
            color = " ".join(f"{float(c):.4g}" for c in rgba)
            visuals.setdefault(b, []).append(
                f'    <visual name="{link_name(name(mujoco.mjtObj.mjOBJ_GEOM, g))}">\n'
                f"      {_origin(pos, quat)}\n      <geometry>{shape}</geometry>\n"
                f'      <material name="rgba_{color.replace(" ", "_")}">'
                f'<color rgba="{color}"/></material>\n    </visual>')
        for b in sorted(visuals):
            if b == 0:
                links.insert(0, "\n".join(visuals[b]))
                continue
            base = link_name(name(mujoco.mjtObj.mjOBJ_BODY, b))
            lname, k = base, 1
            while lname in used:
                k += 1
                lname = f"{base}_{k}"
            used[lname] = b
            self.bodies.append((b, lname))
            welded = int(m.body_weldid[b]) == 0
            joints.append(
                f'  <joint name="{lname}_pose" type="{"fixed" if welded else "floating"}">\n'
                f'    <parent link="world"/><child link="{lname}"/>\n'
                f"    {_origin(data.xpos[b], data.xquat[b])}\n  </joint>")
            links.append(f'  <link name="{lname}">\n' + "\n".join(visuals[b]) + "\n  </link>")
        world = links.pop(0) if 0 in visuals else ""
        self.urdf = (
            f'<?xml version="1.0"?>\n<!-- {env_id}: the visible bodies of its MuJoCo model, '
            f"written by dexlfd (scene generator {SCENE_GENERATOR_VERSION}) -->\n"
            f'<robot name="{link_name(env_id)}">\n  <link name="world">\n{world}\n  </link>\n'
            + "\n".join(links) + "\n" + "\n".join(joints) + "\n</robot>\n")

    def _shape(self, m, g, name):
        import mujoco

        t, s = int(m.geom_type[g]), m.geom_size[g]
        if t == _GEOM_BOX:
            return f'<box size="{2 * s[0]:.9g} {2 * s[1]:.9g} {2 * s[2]:.9g}"/>'
        if t == _GEOM_PLANE:
            # Size 0 is an infinite plane in MuJoCo; drawn as 2 m square.
            hx, hy = (float(s[0]) or 1.0), (float(s[1]) or 1.0)
            return f'<box size="{2 * hx:.9g} {2 * hy:.9g} 0.002"/>'
        if t == _GEOM_SPHERE:
            return f'<sphere radius="{s[0]:.9g}"/>'
        if t == _GEOM_ELLIPSOID:
            # URDF has no ellipsoid: a unit sphere mesh scaled by the radii.
            self.meshes.setdefault("meshes/_unit_sphere.stl", _unit_sphere_stl())
            return (f'<mesh filename="meshes/_unit_sphere.stl" '
                    f'scale="{s[0]:.9g} {s[1]:.9g} {s[2]:.9g}"/>')
        if t == _GEOM_CYLINDER:
            return f'<cylinder radius="{s[0]:.9g}" length="{2 * s[1]:.9g}"/>'
        if t == _GEOM_CAPSULE:
            return f'<capsule radius="{s[0]:.9g}" length="{2 * s[1]:.9g}"/>'
        if t == _GEOM_MESH:
            i = int(m.geom_dataid[g])
            file = f"meshes/{link_name(name(mujoco.mjtObj.mjOBJ_MESH, i))}.stl"
            if file not in self.meshes:
                v0, nv = int(m.mesh_vertadr[i]), int(m.mesh_vertnum[i])
                f0, nf = int(m.mesh_faceadr[i]), int(m.mesh_facenum[i])
                self.meshes[file] = _stl_bytes(m.mesh_vert[v0:v0 + nv], m.mesh_face[f0:f0 + nf])
            return f'<mesh filename="{file}" scale="1 1 1"/>'
        return None  # height fields and SDFs are not drawn


def _unit_sphere_stl(rings=16, segments=32):
    """A UV sphere of radius 1 as binary STL."""
    import numpy as np

    th = np.linspace(0.0, np.pi, rings + 1)
    ph = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    v = np.array([[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)]
                  for t in th for p in ph])
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            if i > 0:
                faces.append([a, c, b])
            if i < rings - 1:
                faces.append([b, c, d])
    return _stl_bytes(v, np.array(faces))


def _zaxis(quat_wxyz):
    import numpy as np

    w, x, y, z = (float(v) for v in quat_wxyz)
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


class GymEnv:
    def __init__(self, env_id, stock_joint_reads=False):
        import os

        # Headless MuJoCo rendering (`--render`) through EGL unless the user chose a backend
        # or has a display; only read when a frame is rendered.
        if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
            os.environ["MUJOCO_GL"] = "egl"
        import gymnasium as gym
        import gymnasium_robotics  # noqa: F401  (registers the robotics envs)

        gym.register_envs(gymnasium_robotics)
        self.env = gym.make(env_id)
        self.env_id = env_id
        self.joint_reads = "indexed" if not stock_joint_reads and _indexed_joint_reads(
            self.env.unwrapped) else "stock"

    def spec(self):
        env = self.env
        u = env.unwrapped
        obs_space = env.observation_space
        out = {
            "observation_dim": int(obs_space["observation"].shape[0]),
            "goal_dim": int(obs_space["desired_goal"].shape[0]),
            "action_dim": int(env.action_space.shape[0]),
            "max_action": float(env.action_space.high[0]),
            "horizon": int(env.spec.max_episode_steps or 50),
            "dt_secs": float(getattr(u, "dt", 0.04)),
            "joint_reads": self.joint_reads,
        }
        if hasattr(u, "rotation_threshold"):
            out["kind"] = "hand_manipulate"
            out["distance_threshold"] = float(u.distance_threshold)
            out["rotation_threshold"] = float(u.rotation_threshold)
            out["target_position"] = str(u.target_position)
            out["target_rotation"] = str(u.target_rotation)
        else:
            out["kind"] = "euclidean"
            out["distance_threshold"] = float(u.distance_threshold)
            out["target_range"] = float(getattr(u, "target_range", 0.0) or 0.0)
        return out

    @staticmethod
    def _obs(o):
        return [o["observation"].tolist(), o["achieved_goal"].tolist(),
                o["desired_goal"].tolist()]

    def reset(self, seed):
        o, _ = self.env.reset(seed=int(seed))
        self.env.action_space.seed(int(seed))
        return self._obs(o)

    def step(self, action):
        import numpy as np

        o, r, terminated, truncated, info = self.env.step(np.asarray(action, dtype=np.float64))
        return self._obs(o) + [float(r), bool(info.get("is_success", 0.0) > 0.5),
                               bool(terminated), bool(truncated)]

    def compute_reward(self, achieved, desired):
        """The env's own reward for goal pairs (rows), for checking ours."""
        import numpy as np

        a = np.asarray(achieved, dtype=np.float64)
        d = np.asarray(desired, dtype=np.float64)
        return [float(x) for x in self.env.unwrapped.compute_reward(a, d, {})]

    def bench(self, n, seed):
        """Seconds for n steps of a plain Python loop (zero actions, resets at the horizon)."""
        import time

        import numpy as np

        self.env.reset(seed=int(seed))
        a = np.zeros(self.env.action_space.shape)
        t0 = time.perf_counter()
        for _ in range(n):
            _, _, terminated, truncated, _ = self.env.step(a)
            if terminated or truncated:
                self.env.reset()
        return time.perf_counter() - t0

    def render(self, width, height):
        """An RGB frame of the env's own default camera: [bytes (row-major), width, height].
        The env's render callback (goal markers) runs on a copy of the state that is then put
        back, as in scene_poses."""
        import os

        import mujoco
        import numpy as np

        u = self.env.unwrapped
        r = u.mujoco_renderer
        m, d = u.model, u.data
        if getattr(self, "_frames", 0) == 0:
            r.width = min(int(width), int(m.vis.global_.offwidth))
            r.height = min(int(height), int(m.vis.global_.offheight))
        if getattr(self, "_saved", None) is None:
            self._saved = mujoco.MjData(m)
        mujoco.mj_copyData(self._saved, m, d)
        try:
            u._render_callback()
            img = r.render("rgb_array")
        except Exception as e:  # the GL backend is missing or broken
            gl = os.environ.get("MUJOCO_GL", "glfw")
            raise RuntimeError(
                f"headless MuJoCo rendering failed with MUJOCO_GL={gl}: {e}. It needs EGL "
                "(Debian: libegl1 libegl-mesa0 libgl1-mesa-dri, which `make setup` installs) or "
                "OSMesa (MUJOCO_GL=osmesa, Debian: libosmesa6)") from e
        finally:
            mujoco.mj_copyData(d, m, self._saved)
        self._frames = getattr(self, "_frames", 0) + 1
        img = np.ascontiguousarray(img, dtype=np.uint8)
        return [img.tobytes(), int(img.shape[1]), int(img.shape[0])]

    def close(self):
        self.env.close()

    def teleop_setup(self, names):
        """Maps a hand's joint targets onto this env's Shadow hand, for teleoperation. `names` are
        the retargeter's joints in its order, with Shadow's numbering (WRJ2, FFJ4 .. FFJ1, ...,
        THJ5 .. THJ1); Gymnasium-Robotics' hand numbers each finger's joints from 0 instead
        (robot0:FFJ3 is Shadow's FFJ4; the limits are the same). Each actuator drives one joint
        in absolute position (`relative_control` off), the distal joints following through the
        model's tendons. Returns what could not be mapped (empty when the env is teleoperable)."""
        import re

        import mujoco

        u = self.env.unwrapped
        m = u.model
        problems = []
        if getattr(u, "relative_control", False):
            problems.append("relative_control (actions move the joints relative to where they are)")
        self._names = list(names)
        self._qadr = []
        for n in names:
            mt = re.fullmatch(r"(?:[a-z]+_)?([A-Z]{2}J)(\d)", n)
            j = -1 if mt is None else mujoco.mj_name2id(
                m, mujoco.mjtObj.mjOBJ_JOINT, f"robot0:{mt.group(1)}{int(mt.group(2)) - 1}")
            if j < 0:
                problems.append(f"joint {n}")
            self._qadr.append(int(m.jnt_qposadr[j]) if j >= 0 else -1)
        index_of = {a: k for k, a in enumerate(self._qadr) if a >= 0}
        self._act = []
        for i in range(m.nu):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
            k = None
            if m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
                k = index_of.get(int(m.jnt_qposadr[m.actuator_trnid[i, 0]]))
            if k is None:
                problems.append(f"actuator {name} (no joint of the hand drives it)")
                continue
            lo, hi = (float(x) for x in m.actuator_ctrlrange[i])
            self._act.append((k, 0.5 * (lo + hi), 0.5 * (hi - lo)))
        obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object:joint")
        self._obj = int(m.jnt_qposadr[obj]) if obj >= 0 else -1
        return problems

    def targets_to_action(self, targets):
        """The normalised action whose actuator controls are these joint targets (clipped)."""
        return [min(1.0, max(-1.0, (targets[k] - c) / r)) if r > 0 else 0.0
                for k, c, r in self._act]

    def action_to_targets(self, action):
        """The joint targets a normalised action means: the actuated joints' controls, each
        distal J1 at its J2 (the tendon coupling), the rest where they are."""
        out = self.joint_positions()
        for (k, c, r), a in zip(self._act, action):
            out[k] = c + r * min(1.0, max(-1.0, float(a)))
        for k, n in enumerate(self._names):
            if n.endswith("J1") and n[:-1] + "2" in self._names and not n.startswith(("TH", "WR")):
                out[k] = out[self._names.index(n[:-1] + "2")]
        return out

    def joint_positions(self):
        d = self.env.unwrapped.data
        return [float(d.qpos[a]) if a >= 0 else 0.0 for a in self._qadr]

    def object_and_goal(self):
        """The object's pose ((x, y, z), (qx, qy, qz, qw)) and the goal's orientation
        (qx, qy, qz, qw); None where the env has no object."""
        u = self.env.unwrapped
        if self._obj < 0:
            return None
        q = u.data.qpos[self._obj:self._obj + 7]
        g = u.goal
        return ((float(q[0]), float(q[1]), float(q[2])),
                (float(q[4]), float(q[5]), float(q[6]), float(q[3])),
                (float(g[4]), float(g[5]), float(g[6]), float(g[3])))

    def _scene_of(self):
        """The scene of this env (built once)."""
        if getattr(self, "_scene", None) is None:
            u = self.env.unwrapped
            self._scene = _Scene(self.env_id, u.model)
        return self._scene


    def write_scene(self, root):
        """Writes the scene model under `root` (a cache folder) unless it is there already:
        `<root>/<id>-<hash16>/scene.urdf` with its `meshes/`, written into a temporary sibling and
        renamed into place. Returns [entry dir, urdf path, hash]."""
        import hashlib
        import os
        import shutil
        import tempfile

        sc = self._scene_of()
        h = hashlib.sha256(sc.urdf.encode())
        for f in sorted(sc.meshes):
            h.update(f.encode())
            h.update(sc.meshes[f])
        digest = h.hexdigest()
        entry = os.path.join(root, f"{link_name(self.env_id)}-{digest[:16]}")
        urdf = os.path.join(entry, "scene.urdf")
        if not os.path.isfile(urdf):
            os.makedirs(root, exist_ok=True)
            tmp = tempfile.mkdtemp(prefix=".scene-", dir=root)
            try:
                os.makedirs(os.path.join(tmp, "meshes"))
                for f, data in sc.meshes.items():
                    with open(os.path.join(tmp, f), "wb") as fh:
                        fh.write(data)
                with open(os.path.join(tmp, "scene.urdf"), "w") as fh:
                    fh.write(sc.urdf)
                try:
                    os.rename(tmp, entry)
                except OSError:
                    if not os.path.isfile(urdf):  # not another process's finished copy
                        raise
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        return [entry, urdf, digest]


    def scene_poses(self):
        """World poses of the scene's links now: [(link, (x, y, z), (qx, qy, qz, qw)), ...]. The env's
        render callback (which puts the target where the goal is) runs on a copy of the state that
        is then put back, so reading poses never changes the simulation."""
        import mujoco

        sc = self._scene_of()
        u = self.env.unwrapped
        m, d = u.model, u.data
        callback = getattr(u, "_render_callback", None)
        if callback is not None:
            if getattr(self, "_saved", None) is None:
                self._saved = mujoco.MjData(m)
            mujoco.mj_copyData(self._saved, m, d)
            callback()
        out = []
        for b, lname in sc.bodies:
            p, q = d.xpos[b], d.xquat[b]
            out.append((lname, (float(p[0]), float(p[1]), float(p[2])),
                        (float(q[1]), float(q[2]), float(q[3]), float(q[0]))))
        if callback is not None:
            mujoco.mj_copyData(d, m, self._saved)
        return out
