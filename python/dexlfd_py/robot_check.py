"""Reference kinematics from PyBullet and MuJoCo, for checking dexlfd's own.

Loaded by the embedded interpreter (sim::robot). Plain lists in, plain lists out; no logic
beyond asking each simulator for its frames.
"""


from dexlfd_common import import_pybullet


def pybullet_link_frames(urdf_path, joint_names, configs, link_names):
    """URDF link frames [x, y, z, qx, qy, qz, qw] per configuration and link.

    PyBullet reports a link's world frame (the URDF link frame) as getLinkState()[4:6];
    the base is reported at its inertial frame, so its link frame is recovered from the
    local inertial frame of getDynamicsInfo().
    """
    p = import_pybullet()
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(urdf_path, useFixedBase=True, physicsClientId=cid)
        joint_index = {}
        link_index = {p.getBodyInfo(body, physicsClientId=cid)[0].decode(): -1}
        for i in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, i, physicsClientId=cid)
            joint_index[info[1].decode()] = i
            link_index[info[12].decode()] = i
        missing = [n for n in joint_names if n not in joint_index]
        missing += [n for n in link_names if n not in link_index]
        if missing:
            raise KeyError("not in the URDF as PyBullet loaded it: %s" % missing)
        out = []
        for q in configs:
            for name, value in zip(joint_names, q):
                p.resetJointState(body, joint_index[name], value, physicsClientId=cid)
            frames = []
            for name in link_names:
                idx = link_index[name]
                if idx == -1:
                    com_pos, com_orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
                    dyn = p.getDynamicsInfo(body, -1, physicsClientId=cid)
                    inv_pos, inv_orn = p.invertTransform(dyn[3], dyn[4])
                    pos, orn = p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
                else:
                    state = p.getLinkState(body, idx, computeForwardKinematics=True,
                                           physicsClientId=cid)
                    pos, orn = state[4], state[5]
                frames.append(list(pos) + list(orn))
            out.append(frames)
        return out
    finally:
        p.disconnect(cid)


def mujoco_frames(mjcf_path, joint_names, configs, body_names, site_names):
    """World positions of bodies and sites, and body orientations (w, x, y, z), per config."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(mjcf_path)
    data = mujoco.MjData(model)
    addr = [model.jnt_qposadr[model.joint(n).id] for n in joint_names]
    out = []
    for q in configs:
        for a, value in zip(addr, q):
            data.qpos[a] = value
        mujoco.mj_kinematics(model, data)
        bodies = [list(data.body(n).xpos) + list(data.body(n).xquat) for n in body_names]
        sites = [list(data.site(n).xpos) for n in site_names]
        out.append({"bodies": bodies, "sites": sites})
    return out
