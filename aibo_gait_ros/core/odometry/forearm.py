"""The body's speed from the front legs' cowling: a measurement beside the paper's hind feet.

The simulated ERS-7 walks on its forearms. Its front paws never touch the carpet in the
PWalk-style gaits (docs/odometry.md). What touches the carpet is
the lowest point of each front lower leg's cowling arc, and that point is known from the
joint angles (:meth:`~aibo_gait_ros.core.robot.kinematics.LegKinematics.cowling_point`, the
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
the paper's method. :class:`Forearms` is the adapter the odometry estimator uses to put the
measurement into every step result (``StepResult.measured_forearm``); the odometry choices
``swing_forearm`` and ``exact_forearm`` (core.odometry.step_speeds) average it with the hind
feet's x and y.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.odometry.feet import leg_angles
from aibo_gait_ros.core.odometry.formulas import trimmed_mean
from aibo_gait_ros.core.robot.config import JOINT_NAMES, JOINTS, LEGS
from aibo_gait_ros.core.robot.kinematics import LegKinematics

__all__ = ['DIAGONAL', 'FRONT_LEGS', 'Forearms', 'forearm_speed']

#: each front leg and the hind leg that moves with it in a trot
DIAGONAL = {'lf': 'rh', 'rf': 'lh'}
#: the order of the front legs in a (2, 3) array of front angles
FRONT_LEGS = ('lf', 'rf')


class Forearms:
    """The front legs' measured angles → the body's speed (the odometry estimator's adapter).

    ``angles`` picks the front legs' (2, 3) angles (``FRONT_LEGS`` order) out of a mapping
    joint name → rad or a (12,) array in ``JOINT_NAMES`` order; ``speed`` is the module's
    measurement over a stretch of frames, gated by the hind paws' switches (left = lh,
    right = rh).
    """

    def __init__(self, kinematics: LegKinematics) -> None:
        self._kin = kinematics

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The six joint names whose angles :meth:`angles` reads."""
        return tuple(f'{leg}_{j}' for leg in FRONT_LEGS for j in JOINTS)

    def angles(self, angles: Mapping[str, float] | np.ndarray | Sequence[float]) -> np.ndarray:
        """(2, 3) front-leg angles, rad."""
        return leg_angles(angles, FRONT_LEGS)

    def angles_many(self, angles: np.ndarray) -> np.ndarray:
        """(n, 2, 3) front-leg angles, rad, of (n, 12) angles in ``JOINT_NAMES`` order."""
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(JOINT_NAMES):
            raise ValueError(f'angles must be (n, {len(JOINT_NAMES)}), got {a.shape}')
        first = [JOINT_NAMES.index(f'{leg}_{JOINTS[0]}') for leg in FRONT_LEGS]
        return np.stack([a[:, i:i + 3] for i in first], axis=1)

    def speed(self, stamps: np.ndarray | Sequence[float], front: np.ndarray,
              hind_left: np.ndarray | Sequence[bool], hind_right: np.ndarray | Sequence[bool]
              ) -> np.ndarray:
        """(vx, vy) m/s over frames (T,): ``front`` (T, 2, 3) angles, the hind switches (T,).
        NaN without a frame pair whose diagonal hind switch is closed in both frames."""
        return _speed(self._pairs(stamps, front, hind_left, hind_right))

    def contacts(self, stamps: np.ndarray | Sequence[float], front: np.ndarray,
                 hind_left: np.ndarray | Sequence[bool], hind_right: np.ndarray | Sequence[bool],
                 trim: float = 0.2) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """Each front leg's contact over frames (T,), for a rigid fit with the hind paws
        (core.odometry.rigid_motion): the body-frame velocity (2,) of its cowling point (held
        fixed in the lower leg over each frame pair, as in :meth:`speed`) as the
        ``trimmed_mean`` over the pairs gated by the diagonal hind switch, the point's
        time-mean position (2,) and the pairs' time (s; 0 and NaN without a pair)."""
        return _contacts(self._pairs(stamps, front, hind_left, hind_right), trim)

    def measure(self, stamps: np.ndarray | Sequence[float], front: np.ndarray,
                hind_left: np.ndarray | Sequence[bool], hind_right: np.ndarray | Sequence[bool],
                trim: float = 0.2
                ) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, float]]]:
        """:meth:`speed` and :meth:`contacts` of the same frames, from one pass of the
        kinematics over the gated frame pairs (the odometry estimator's call per step)."""
        pairs = self._pairs(stamps, front, hind_left, hind_right)
        return _speed(pairs), _contacts(pairs, trim)

    def _pairs(self, stamps: np.ndarray | Sequence[float], front: np.ndarray,
               hind_left: np.ndarray | Sequence[bool], hind_right: np.ndarray | Sequence[bool]
               ) -> _Pairs:
        """Per front leg (FRONT_LEGS order), over the frame pairs (t, t+1) whose diagonal hind
        switch is closed in both frames: Δt (n,) and the body-frame (x, y) of the cowling point
        c_t at t and at t+1, (n, 2) each (c_t held fixed in the lower leg over the pair)."""
        t = np.asarray(stamps, dtype=float)
        q = np.asarray(front, dtype=float)
        hind = {'lh': np.asarray(hind_left, dtype=bool), 'rh': np.asarray(hind_right, dtype=bool)}
        if q.shape != (len(t), 2, 3) or any(h.shape != t.shape for h in hind.values()):
            raise ValueError(f'front must be ({len(t)}, 2, 3) and the switches ({len(t)},), '
                             f'got {q.shape}, {hind["lh"].shape}, {hind["rh"].shape}')
        kin = self._kin
        out = []
        for k, leg in enumerate(FRONT_LEGS):
            g = hind[DIAGONAL[leg]]
            idx = [i for i in np.flatnonzero(g[:-1] & g[1:]) if t[i + 1] - t[i] > 0.0]
            pa, pb = np.zeros((len(idx), 2)), np.zeros((len(idx), 2))
            for j, i in enumerate(idx):
                a, b = q[i, k], q[i + 1, k]
                c = kin.cowling_point(leg, kin.lower_leg_inclination(leg, a))
                pa[j], pb[j] = kin.forward(leg, a, c)[:2], kin.forward(leg, b, c)[:2]
            out.append((np.array([t[i + 1] - t[i] for i in idx], dtype=float), pa, pb))
        return out


_Pairs = list[tuple[np.ndarray, np.ndarray, np.ndarray]]


def _speed(pairs: _Pairs) -> np.ndarray:
    moved = np.zeros(2)
    time = 0.0
    for dt, pa, pb in pairs:
        for j in range(len(dt)):       # pair by pair, in frame order (the fitness's sums)
            moved -= pb[j] - pa[j]
            time += dt[j]
    return moved / time if time > 0.0 else np.full(2, math.nan)


def _contacts(pairs: _Pairs, trim: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    out = []
    for dt, pa, pb in pairs:
        time = float(dt.sum())
        if time > 0.0:
            mid = (0.5 * (pa + pb) * dt[:, None]).sum(axis=0) / time
            out.append((trimmed_mean((pb - pa) / dt[:, None], trim), mid, time))
        else:
            out.append((np.full(2, math.nan), np.full(2, math.nan), 0.0))
    return out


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
    front = np.stack([leg_angles(row, FRONT_LEGS) for row in q])
    return Forearms(kinematics).speed(t, front, g[:, LEGS.index('lh')], g[:, LEGS.index('rh')])
