"""dexlfd for Python: its tasks as Gymnasium environments, its demo datasets as NumPy arrays,
and its hand retargeter.

    import gymnasium as gym
    import dexlfd

    env = gym.make("dexlfd/PointPush-v0", grip=True)
    data = dexlfd.Dataset("results/teleop/demos/teleop")
    joints = dexlfd.Retargeter().retarget(keypoints_21x3, t_secs=0.0).joints

The work is done by the Rust crates through the extension module ``dexlfd._native``, inside
this interpreter: the PyBullet tasks run on this interpreter's ``pybullet``.
"""

try:
    from . import _native
except ImportError as e:  # pragma: no cover - only without a build
    raise ImportError(
        f"dexlfd's extension module (dexlfd/_native.so) cannot be loaded ({e}); "
        "build and install it with `make python` in the dexlfd checkout"
    ) from e
from ._native import DatasetError, DexlfdError, EnvError, RetargetError
from .data import Dataset, Episode
from .envs import ENV_IDS, DexlfdGoalEnv, register_envs
from .retarget import Retargeted, Retargeter

__version__ = _native.__version__

__all__ = [
    "ENV_IDS",
    "Dataset",
    "DatasetError",
    "DexlfdError",
    "DexlfdGoalEnv",
    "EnvError",
    "Episode",
    "RetargetError",
    "Retargeted",
    "Retargeter",
    "register_envs",
    "tasks",
]


def tasks() -> list[str]:
    """The task names ``dexlfd`` knows (as ``dexlfd env`` and ``dexlfd train --task`` take)."""
    return list(_native.tasks())


register_envs()
