"""Joint angles to hind-paw positions: the forward-kinematics adapter of the odometry."""
from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.robot.config import JOINT_NAMES, JOINTS


class HindFeet:
    """Adapter from measured joint angles to hind-paw positions (forward kinematics).

    ``forward(leg, angles (3,)) -> (3,)`` is any callable with the signature of
    ``LegKinematics(robot).forward``; ``legs`` the (left, right) pair, default the hind legs
    (``lh``, ``rh``). Angles come as a mapping joint name → rad
    (``lh_rotator`` …) or a (12,) array ordered as ``JOINT_NAMES``.
    """

    def __init__(self, forward: Callable[[str, np.ndarray], np.ndarray],
                 legs: tuple[str, str] = ('lh', 'rh')) -> None:
        if len(legs) != 2 or legs[0] == legs[1]:
            raise OdometryError(f'legs must be two different legs (left, right), got {legs}')
        self._forward = forward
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
