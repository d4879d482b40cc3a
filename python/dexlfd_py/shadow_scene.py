"""The PyBullet scene of dexlfd's Shadow hand tasks: the hand (dexlfd's generated URDF) on a
fixed mount, optionally a free block, position-controlled joints, an offscreen camera.

Loaded by the embedded interpreter (sim::shadow). It only builds the scene, steps physics and
reports states: task logic (goal sampling, rewards, observations) is in Rust.
"""

from dexlfd_common import import_pybullet


class ShadowScene:
    def __init__(self, urdf_path, joint_names, base_pos, base_orn_xyzw, cfg):
        p = import_pybullet()
        self.p = p
        self.cid = p.connect(p.DIRECT)
        c = self.cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=cfg["timestep"],
            numSolverIterations=int(cfg["solver_iterations"]),
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        flags = p.URDF_USE_INERTIA_FROM_FILE
        self.hand = p.loadURDF(urdf_path, base_pos, base_orn_xyzw, useFixedBase=True,
                               flags=flags, physicsClientId=c)
        index = {}
        for i in range(p.getNumJoints(self.hand, physicsClientId=c)):
            info = p.getJointInfo(self.hand, i, physicsClientId=c)
            index[info[1].decode()] = i
        missing = [n for n in joint_names if n not in index]
        if missing:
            raise KeyError("joints missing from the URDF as PyBullet loaded it: %s" % missing)
        self.joints = [index[n] for n in joint_names]
        # PyBullet gives every joint a velocity motor by default; switch them off so only our
        # position motors act.
        p.setJointMotorControlArray(self.hand, self.joints, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self.joints), physicsClientId=c)
        for j in self.joints:
            p.changeDynamics(self.hand, j, jointDamping=cfg["joint_damping"],
                             lateralFriction=cfg["hand_friction"], physicsClientId=c)
        for link in range(-1, p.getNumJoints(self.hand, physicsClientId=c)):
            p.changeDynamics(self.hand, link, lateralFriction=cfg["hand_friction"],
                             physicsClientId=c)
        self.forces = list(cfg["max_forces"])
        self.kp = list(cfg["position_gains"])
        self.kd = list(cfg["velocity_gains"])
        self.block = None
        if cfg.get("block_half_extents_m"):
            h = cfg["block_half_extents_m"]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=h, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=h, rgbaColor=[0.9, 0.55, 0.2, 1],
                                      physicsClientId=c)
            self.block = p.createMultiBody(cfg["block_mass_kg"], col, vis, [0, 0, 1],
                                           physicsClientId=c)
            p.changeDynamics(self.block, -1, lateralFriction=cfg["block_friction"],
                             spinningFriction=cfg["block_spinning_friction"],
                             rollingFriction=cfg["block_rolling_friction"],
                             linearDamping=0.0, angularDamping=0.01, physicsClientId=c)
        self.goal_marker = None

    def reset(self, q, targets, block_pos, block_orn_xyzw):
        p, c = self.p, self.cid
        for j, v in zip(self.joints, q):
            p.resetJointState(self.hand, j, v, 0.0, physicsClientId=c)
        self.set_targets(targets)
        if self.block is not None:
            p.resetBasePositionAndOrientation(self.block, block_pos, block_orn_xyzw,
                                              physicsClientId=c)
            p.resetBaseVelocity(self.block, [0, 0, 0], [0, 0, 0], physicsClientId=c)

    def set_targets(self, targets):
        self.p.setJointMotorControlArray(
            self.hand, self.joints, self.p.POSITION_CONTROL, targetPositions=targets,
            forces=self.forces, positionGains=self.kp, velocityGains=self.kd,
            physicsClientId=self.cid)

    def step(self, targets, substeps):
        self.set_targets(targets)
        for _ in range(substeps):
            self.p.stepSimulation(physicsClientId=self.cid)

    def state(self):
        """Joint positions and velocities, then the block's position, orientation (x, y, z, w),
        linear and angular velocity (zeros without a block), as one flat list."""
        p, c = self.p, self.cid
        js = p.getJointStates(self.hand, self.joints, physicsClientId=c)
        out = [s[0] for s in js] + [s[1] for s in js]
        if self.block is not None:
            pos, orn = p.getBasePositionAndOrientation(self.block, physicsClientId=c)
            lin, ang = p.getBaseVelocity(self.block, physicsClientId=c)
            out += list(pos) + list(orn) + list(lin) + list(ang)
        else:
            out += [0.0] * 13
        return out

    def link_positions(self, link_indices):
        """World positions of URDF link frames (getLinkState()[4])."""
        states = self.p.getLinkStates(self.hand, link_indices, computeForwardKinematics=True,
                                      physicsClientId=self.cid)
        return [list(s[4]) for s in states]

    def link_index(self, name):
        p, c = self.p, self.cid
        for i in range(p.getNumJoints(self.hand, physicsClientId=c)):
            if p.getJointInfo(self.hand, i, physicsClientId=c)[12].decode() == name:
                return i
        raise KeyError("no link named %s" % name)

    def render(self, width, height, eye, target, up, fov_deg):
        """An RGB image (bytes, row-major, 3 per pixel) from PyBullet's TinyRenderer."""
        p, c = self.p, self.cid
        view = p.computeViewMatrix(eye, target, up, physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(fov_deg, width / height, 0.01, 5.0,
                                            physicsClientId=c)
        _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj,
                                            renderer=p.ER_TINY_RENDERER, physicsClientId=c)
        import numpy as np
        a = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        return a[:, :, :3].tobytes()

    def bench(self, targets, substeps, n):
        """Seconds for n steps of a plain Python loop over this scene (set targets, step the
        physics, read the state, as an env step does): the anchor of dexlfd's overhead."""
        import time

        t0 = time.perf_counter()
        for _ in range(n):
            self.step(targets, substeps)
            self.state()
        return time.perf_counter() - t0

    def close(self):
        try:
            self.p.disconnect(physicsClientId=self.cid)
        except Exception:
            pass
