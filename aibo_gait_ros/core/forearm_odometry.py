"""The body's speed from the front legs' cowling: a measurement beside the paper's hind feet.

The simulated ERS-7 walks on its forearms. Its front paws never touch the carpet in the
PWalk-style gaits (docs/NOTES-odometry-fitness.md, session 6). What touches the carpet is
the lowest point of each front lower leg's cowling arc, and that point is known from the
joint angles (:meth:`~aibo_gait_ros.core.kinematics.LegKinematics.cowling_point`, the
geometry the engine's inverse kinematics uses). No switch senses that contact. In a trot,
though, a front leg is on the ground while its diagonal hind leg is (lf with rh, rf with lh),
and the hind paws have switches.

So, for each frame pair (t, t+1) in which the diagonal hind paw's switch is closed in both
frames:
- c_t is the cowling's lowest point at t, a point fixed to the lower leg.
- The body moves by minus that point's motion in the body frame:
  v = −(FK(q_{t+1}, c_t) − FK(q_t, c_t)) / Δt. The contact rolls along the arc, so the
  point is held fixed in the lower leg over the pair; its own motion along the arc is not
  the body's.

:func:`forearm_speed` is the time-weighted mean of v over the pairs of a window.

Measured, the 100 perturbations of ``bench fitness-validity`` (seed 0 and seed 1),
ρ(measured speed, true speed):
- forearms alone: 0.791 and 0.878, reading 0.95 of the true speed;
- the paper's swing odometry: 0.766 and 0.740;
- the mean of the two: 0.866 and 0.882.

The two errors are nearly independent: their residuals correlate at 0.01–0.11. This is not
the paper's method, and no fitness choice uses it yet. The bench reports it so that the
numbers can be reproduced.
"""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.kinematics import LegKinematics
from aibo_gait_ros.core.robot import JOINT_NAMES, LEGS

__all__ = ['DIAGONAL', 'forearm_speed']

#: each front leg and the hind leg that moves with it in a trot
DIAGONAL = {'lf': 'rh', 'rf': 'lh'}


def _angles(joints: np.ndarray, leg: str) -> np.ndarray:
    i = JOINT_NAMES.index(f'{leg}_rotator')
    return joints[i:i + 3]


def forearm_speed(kinematics: LegKinematics, stamps: np.ndarray | list[float],
                  joints: np.ndarray, paws: np.ndarray) -> np.ndarray:
    """(vx, vy) m/s of the body over frames (T,): ``joints`` (T, 12) measured angles in
    JOINT_NAMES order, ``paws`` (T, 4) paw switches in LEGS order. NaN without a frame pair
    whose diagonal hind switch is closed in both frames."""
    t = np.asarray(stamps, dtype=float)
    q = np.asarray(joints, dtype=float)
    g = np.asarray(paws, dtype=bool)
    if q.shape != (len(t), len(JOINT_NAMES)) or g.shape != (len(t), len(LEGS)):
        raise ValueError(f'joints must be ({len(t)}, {len(JOINT_NAMES)}) and paws '
                         f'({len(t)}, {len(LEGS)}), got {q.shape} and {g.shape}')
    moved = np.zeros(2)
    time = 0.0
    for front, hind in DIAGONAL.items():
        h = LEGS.index(hind)
        for i in np.flatnonzero(g[:-1, h] & g[1:, h]):
            dt = t[i + 1] - t[i]
            if not dt > 0.0:
                continue
            a, b = _angles(q[i], front), _angles(q[i + 1], front)
            c = kinematics.cowling_point(front, kinematics.lower_leg_inclination(front, a))
            moved -= (kinematics.forward(front, b, c) - kinematics.forward(front, a, c))[:2]
            time += dt
    return moved / time if time > 0.0 else np.full(2, math.nan)
