"""The settled block of shadow-block-rotate-z (99 steps, joint gain 0.02, no target rotation
asked) as PyBullet Euler angles (roll, pitch, yaw; pybullet.getEulerFromQuaternion), 20 seeds:
whether the palm's tilt shows as pitch, the angle the thesis's own task ignores
(REPRODUCTION.md, "teleop"). Run: .venv/bin/python scripts/block_euler_probe.py
"""
import numpy as np, pybullet as p, dexlfd, json
env = dexlfd.DexlfdGoalEnv("shadow-block-rotate-z", horizon=99, position_gain=0.02)
rows = []
for s in range(20):
    o, _ = env.reset(seed=s)
    q = o["achieved_goal"][3:]  # w, x, y, z
    e = p.getEulerFromQuaternion([q[1], q[2], q[3], q[0]])
    rows.append(np.degrees(e))
rows = np.array(rows)
print("roll, pitch, yaw (deg) of the settled block, 20 episodes")
for r in rows: print("%7.1f %7.1f %7.1f" % tuple(r))
print("median |roll| %.1f |pitch| %.1f" % (np.median(abs(rows[:,0])), np.median(abs(rows[:,1]))))
