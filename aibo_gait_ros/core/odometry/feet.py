"""Joint angles to hind-paw positions: the forward-kinematics adapter of the odometry."""
from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.robot.config import JOINT_NAMES, JOINTS


class HindFeet:
    """Adapter from measured joint angles to hind-paw positions (forward kinematics).

    ``forward(leg, angles (3,)) -> (3,)`` is any callable with the signature of
    ``LegKinematics(robot).forward``, ``forward_many`` optionally its batch form
    (``LegKinematics.forward_many``: (n, 3) angles → (n, 3) positions) for
    :meth:`positions_many`; ``legs`` the (left, right) pair, default the hind legs
    (``lh``, ``rh``). Angles come as a mapping joint name → rad
    (``lh_rotator`` …) or a (12,) array ordered as ``JOINT_NAMES``.
    """

    def __init__(self, forward: Callable[[str, np.ndarray], np.ndarray],
                 legs: tuple[str, str] = ('lh', 'rh'),
                 forward_many: Callable[[str, np.ndarray], np.ndarray] | None = None) -> None:
        if len(legs) != 2 or legs[0] == legs[1]:
            raise OdometryError(f'legs must be two different legs (left, right), got {legs}')
        self._forward = forward
        self._forward_many = forward_many
        self.legs = tuple(legs)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The six joint names whose angles :meth:`positions` reads."""
        return tuple(f'{leg}_{j}' for leg in self.legs for j in JOINTS)

    def positions(self, angles: Mapping[str, float] | np.ndarray | Sequence[float]
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(left (3,), right (3,)) paw positions in the body frame, m."""
        q = leg_angles(angles, self.legs)
        return (np.asarray(self._forward(self.legs[0], q[0]), dtype=float),
                np.asarray(self._forward(self.legs[1], q[1]), dtype=float))


    def positions_many(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(left (n, 3), right (n, 3)) paw positions, m, for (n, 12) angles in
        ``JOINT_NAMES`` order: a whole batch of frames at once (each row equals
        :meth:`positions` of that frame)."""
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(JOINT_NAMES):
            raise OdometryError(f'angles must be (n, {len(JOINT_NAMES)}), got {a.shape}')
        out = []
        for leg in self.legs:
            i = JOINT_NAMES.index(f'{leg}_{JOINTS[0]}')
            if self._forward_many is not None:
                out.append(self._forward_many(leg, a[:, i:i + 3]))
            else:                  # only the per-frame callable: frame by frame
                out.append(np.array([self._forward(leg, row) for row in a[:, i:i + 3]],
                                    dtype=float).reshape(-1, 3))
        return out[0], out[1]


def leg_angles(angles: Mapping[str, float] | np.ndarray | Sequence[float],
               legs: Sequence[str]) -> np.ndarray:
    """(len(legs), 3) joint angles (rad) of ``legs`` out of a mapping joint name → rad
    (``lh_rotator`` …) or a (12,) array in ``JOINT_NAMES`` order; OdometryError if one is
    missing or the array has another shape."""
    if isinstance(angles, Mapping):
        try:
            return np.array([[angles[f'{leg}_{j}'] for j in JOINTS] for leg in legs],
                            dtype=float)
        except KeyError as exc:
            raise OdometryError(f'joint angle {exc.args[0]} missing') from None
    a = np.asarray(angles, dtype=float)
    if a.shape != (len(JOINT_NAMES),):
        raise OdometryError(f'angles must be ({len(JOINT_NAMES)},), got {a.shape}')
    first = [JOINT_NAMES.index(f'{leg}_{JOINTS[0]}') for leg in legs]
    return np.stack([a[i:i + 3] for i in first])
