"""dexlfd's hand retargeter: human hand keypoints -> Shadow hand joint targets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _native


@dataclass
class Retargeted:
    """One retargeted frame."""

    #: The 24 joint positions in model order (``Retargeter.joint_names()``), radians.
    joints: np.ndarray
    #: The 20 actuated joints normalised to [-1, 1] over their limits (the env action).
    action: np.ndarray
    loss: float
    iterations: int
    converged: bool
    #: The previous solution, held over a frame without a (valid) hand.
    held: bool


class Retargeter:
    """The filter -> retarget pipeline of ``dexlfd retarget`` and ``dexlfd record``.

    ``method``: ``vector``, ``dexpilot`` or ``position``; ``scale``: human -> robot length
    scale (``calibrate`` estimates it); ``filter``: ``one-euro``, ``low-pass`` or ``none``
    (applied over the frames' timestamps); ``wrist``: ``neutral`` or ``from-orientation``;
    ``hand``: ``right`` or ``left``; ``hold_missing``: a frame without a valid hand returns
    the last solution (marked ``held``) instead of raising. The same settings give the same
    numbers as ``dexlfd retarget`` on the same frames.
    """

    def __init__(
        self,
        method: str = "vector",
        scale: float = 1.2,
        filter: str = "one-euro",
        wrist: str = "neutral",
        hand: str = "right",
        hold_missing: bool = True,
    ):
        self._native = _native.Retargeter(method, float(scale), filter, wrist, hand, bool(hold_missing))

    @staticmethod
    def joint_names() -> list[str]:
        return list(_native.Retargeter.joint_names())

    @staticmethod
    def _flat(keypoints) -> list[float]:
        k = np.asarray(keypoints, dtype=np.float64)
        if k.shape != (21, 3) and k.shape != (63,):
            raise ValueError(f"keypoints must have shape (21, 3), not {k.shape}")
        return k.ravel().tolist()

    def retarget(self, keypoints, t_secs: float) -> Retargeted:
        """One frame: 21 x 3 keypoints (metres, MediaPipe's order), or ``None`` for a frame
        without a hand; ``t_secs``, the frame's time (the filter's clock)."""
        flat = None if keypoints is None else self._flat(keypoints)
        j, a, loss, it, conv, held = self._native.retarget(flat, float(t_secs))
        return Retargeted(np.asarray(j), np.asarray(a), loss, it, conv, held)

    def calibrate(self, frames) -> tuple[float, int]:
        """Estimates the scale and the wrist reference from frames of an open, flat hand
        (N x 21 x 3); returns (scale, frames used)."""
        return self._native.calibrate([self._flat(f) for f in frames])

    def reset(self) -> None:
        """Forgets the previous solution and the filter state (a new take)."""
        self._native.reset()
