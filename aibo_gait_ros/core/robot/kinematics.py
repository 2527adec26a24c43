"""Leg kinematics of the Aibo (ERS-7, ERS-210): analytic forward and inverse, and the cowling.

Frames and units. SI (m, rad). The body frame is REP-103: x forward, y left, z up, origin at the
body centre, midway between the four shoulder/hip joints and at their height. The hip point of
a leg (shoulder for the front legs) is at ``(±hip_x, ±hip_y, 0)``.

Joint chain (Tekkotsu ``ERS-7.kin``/``ERS-210.kin``; the same chain in rUNSWift's
legsGeometry): body → **rotator** (J1, pitch about the lateral axis, at the hip point) →
**abductor** (J2, roll about the rotated longitudinal axis, same point) → upper leg → **knee**
(J3, pitch, 69.5 mm down the upper leg and 9 mm towards the leg's end of the body) → lower leg
→ paw-ball centre. The rotator is the joint nearest the body; the IK undoes it last.

Zero pose: every joint at 0 rad is the leg hanging straight down (upper leg vertical), knee
9 mm forward of the shoulder line (front) / backward of the hip line (hind), paw centre below
the knee: front paw 65.43 mm at −4.41° (5 mm behind the knee), hind paw 67.65 mm at −11.54°
(13.5 mm in front of the knee), 4.7 mm outward of the hip plane.

Signs (the Aibo's own, as Tekkotsu and Sony's model information use them — a real robot's
joint readings need no conversion):

- rotator positive swings the leg towards the leg's *own end* of the body: a front leg forward,
  a hind leg backward (``lf`` rotator +0.3 rad moves the paw +x; ``lh`` rotator +0.3 moves it −x);
- abductor positive swings the leg *outward*: left legs to +y, right legs to −y;
- knee positive bends the lower leg so that the paw moves towards the leg's own end: the front
  knee (elbow) folds with the paw going forward and up, the hind knee with the paw going back
  and up.

Mirror convention. Each leg has its own *mirrored frame*, ``p_m = S ⊙ p`` with
``S = (sx, sy, 1)``, sx = +1 front / −1 hind, sy = +1 left / −1 right (``robot.leg_mirror``).
In its mirrored frame every leg is a left front leg: hip at (hip_x, hip_y, 0), and
``p_m = hip + Ry(−q1) · Rx(q2) · (knee_in_upper + Ry(−q3) · c_m)`` with ``Ry``, ``Rx`` the
right-handed rotations about y and x, and ``c_m`` the lower-leg point (paw centre by default).
In the body frame the joint axes are therefore: rotator and knee −y (front) / +y (hind),
abductor +x (left) / −x (right) — exactly the MuJoCo hinge axes of the simulator.

The lower-leg frame: origin at the knee joint, axes those of the body frame when all joints
are zero (true axes, not mirrored). ``point`` arguments and :meth:`LegKinematics.cowling_point`
use it, so a point of the front leg's cowling can be fed straight to ``forward``/``inverse``.

Front cowling (rUNSWift legsGeometry: FRONT_LEG_COWL_RADIUS, fbCowlCurveCenter; reimplemented
from its description). Under each front lower leg is a convex arc of radius 65 mm centred 40 mm
forward and 40 mm down the lower leg; the robot walking on its "knees" touches the ground at
the arc's lowest point, which rolls along the arc as the lower leg turns. With the inclination
β of the lower leg (angle from pointing straight down, positive towards the leg's own end, so
a front shin lying horizontally and pointing forward has β = π/2), the lowest point is at arc
angle ``β − π/2``; arc angle 0 is the cowling's most backward point (25 mm behind, 40 mm below
the knee), positive towards the knee. The arc is clipped to its physical extent
(``cowl_arc_min``..``cowl_arc_max``); beyond it the contact stays at the arc's end.
"""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.robot.config import LEGS, RobotConfig, is_front, leg_mirror

_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    """Angle wrapped to [−π, π)."""
    return (a + math.pi) % _TWO_PI - math.pi


def _clip_unit(x: float) -> tuple[float, bool]:
    """x clipped to [−1, 1], and whether it was inside already."""
    if x > 1.0:
        return 1.0, False
    if x < -1.0:
        return -1.0, False
    return x, True


class LegKinematics:
    """Analytic forward/inverse kinematics of the four legs of one robot model."""

    #: a target is reachable when the clipped solution reproduces it within this distance (m)
    REACH_TOLERANCE = 1e-6

    def __init__(self, robot: RobotConfig) -> None:
        self.robot = robot
        self._knee = robot.knee_in_upper()
        self._hip_m = np.array([robot.hip_x, robot.hip_y, 0.0])
        self._mirror = {leg: leg_mirror(leg) for leg in LEGS}
        self._paw = {leg: robot.paw_in_lower(leg) * self._mirror[leg] for leg in LEGS}
        self._limits = {leg: robot.leg_limits(leg) for leg in LEGS}

    # ------------------------------------------------------------------ helpers
    def paw_point(self, leg: str) -> np.ndarray:
        """Paw-ball centre in the leg's lower-leg frame (true axes), m."""
        return self._paw[leg].copy()

    def limits(self, leg: str) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint limits of the leg, rad."""
        lo, hi = self._limits[leg]
        return lo.copy(), hi.copy()

    def _point_m(self, leg: str, point: np.ndarray | None) -> np.ndarray:
        if point is None:
            return self._paw[leg] * self._mirror[leg]
        p = np.asarray(point, dtype=float)
        if p.shape != (3,):
            raise ValueError(f'point must have shape (3,), got {p.shape}')
        return p * self._mirror[leg]

    # ------------------------------------------------------------------ forward
    def _forward_m(self, q1: float, q2: float, q3: float, c: np.ndarray) -> np.ndarray:
        """Mirrored-frame position of lower-leg point c (mirrored) relative to the hip."""
        c3, s3 = math.cos(q3), math.sin(q3)
        # w = knee + Ry(-q3) c
        wx = self._knee[0] + c3 * c[0] - s3 * c[2]
        wy = self._knee[1] + c[1]
        wz = self._knee[2] + s3 * c[0] + c3 * c[2]
        c2, s2 = math.cos(q2), math.sin(q2)
        # u = Rx(q2) w
        uy = c2 * wy - s2 * wz
        uz = s2 * wy + c2 * wz
        c1, s1 = math.cos(q1), math.sin(q1)
        # v = Ry(-q1) u
        return np.array([c1 * wx - s1 * uz, uy, s1 * wx + c1 * uz])

    def forward(self, leg: str, angles: np.ndarray, point: np.ndarray | None = None
                ) -> np.ndarray:
        """Body-frame position (m) of the paw centre, or of ``point`` given in the lower-leg frame."""
        q = np.asarray(angles, dtype=float)
        v = self._forward_m(float(q[0]), float(q[1]), float(q[2]), self._point_m(leg, point))
        return self._mirror[leg] * (self._hip_m + v)

    def forward_many(self, leg: str, angles: np.ndarray) -> np.ndarray:
        """(n, 3) body-frame paw centres (m) for (n, 3) joint angles: :meth:`forward` over
        rows, in numpy (the odometry's per-batch kinematics); the same operations in the same
        order as :meth:`forward`, so each row equals its single-frame result."""
        q = np.asarray(angles, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3:
            raise ValueError(f'angles must be (n, 3), got {q.shape}')
        c = self._point_m(leg, None)
        k = self._knee
        c3, s3 = np.cos(q[:, 2]), np.sin(q[:, 2])
        wx = k[0] + c3 * c[0] - s3 * c[2]
        wy = k[1] + c[1]
        wz = k[2] + s3 * c[0] + c3 * c[2]
        c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
        uy = c2 * wy - s2 * wz
        uz = s2 * wy + c2 * wz
        c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
        v = np.stack([c1 * wx - s1 * uz, uy, s1 * wx + c1 * uz], axis=1)
        return self._mirror[leg] * (self._hip_m + v)

    def knee(self, leg: str, angles: np.ndarray) -> np.ndarray:
        """Body-frame position (m) of the knee joint (front: elbow)."""
        return self.forward(leg, angles, point=np.zeros(3))

    def forward_all(self, angles: np.ndarray) -> np.ndarray:
        """(4, 3) paw centres in the body frame for 12 joint angles in JOINT_NAMES order."""
        q = np.asarray(angles, dtype=float).reshape(4, 3)
        return np.stack([self.forward(leg, q[i]) for i, leg in enumerate(LEGS)])

    # ------------------------------------------------------------------ inverse
    def inverse(self, leg: str, target: np.ndarray, point: np.ndarray | None = None
                ) -> tuple[np.ndarray, bool]:
        """Joint angles (3,) that put the paw centre (or ``point``) at ``target`` (body frame, m).

        Analytic: knee from the hip-to-point distance, abductor from the lateral component,
        rotator last. The preferred branch is the positive knee with the leg below the hip;
        the other branches are tried only when the preferred one cannot reach the target inside
        the joint limits. Out-of-reach targets give the branch with the smallest residual
        (stretched or folded towards the target), every angle is clipped into the joint
        limits, and the result is never NaN. ``reachable`` is True when the returned angles reproduce the target within
        :attr:`REACH_TOLERANCE`.
        """
        t = np.asarray(target, dtype=float)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f'target must be a finite (3,) vector, got {target!r}')
        c = self._point_m(leg, point)
        v = self._mirror[leg] * t - self._hip_m
        best_q, best_err = None, math.inf
        # preferred branches first: knee folded the Aibo's way (positive), abductor leg-down
        for knee_sign, abd_sign in self._BRANCHES:
            q, err = self._solve(leg, v, c, knee_sign, abd_sign)
            if err <= self.REACH_TOLERANCE:
                return q, True
            if err < best_err:
                best_q, best_err = q, err
        assert best_q is not None
        return best_q, False

    _BRANCHES = ((1.0, -1.0), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))

    def _solve(self, leg: str, v: np.ndarray, c: np.ndarray, knee_sign: float,
               abd_sign: float) -> tuple[np.ndarray, float]:
        """One branch of the analytic IK in the mirrored frame; angles clipped; residual (m)."""
        k = self._knee
        lo, hi = self._limits[leg]
        # knee: |v|^2 = |k|^2 + |c|^2 + 2 (A cos q3 + B sin q3) = ... + 2 r cos(q3 - phi)
        a = k[0] * c[0] + k[2] * c[2]
        b = k[2] * c[0] - k[0] * c[2]
        r = math.hypot(a, b)
        if r > 1e-12:
            arg, _ = _clip_unit((float(v @ v) - float(k @ k) - float(c @ c)) / (2.0 * r))
            q3 = math.atan2(b, a) + knee_sign * math.acos(arg)
        else:
            q3 = 0.0
        # The knee angle is clamped, not wrapped: the branch formula is continuous in the
        # target, and wrapping it first would flip a knee folded past its upper limit to the
        # lower one (+122° → −25° for the front cowling point: a 147° jump of the target).
        q3 = min(max(q3, lo[2]), hi[2])
        # abductor: v_y = w_y cos q2 - w_z sin q2 = rho cos(q2 + psi)
        c3, s3 = math.cos(q3), math.sin(q3)
        wx = k[0] + c3 * c[0] - s3 * c[2]
        wy = k[1] + c[1]
        wz = k[2] + s3 * c[0] + c3 * c[2]
        rho = math.hypot(wy, wz)
        if rho > 1e-12:
            arg, _ = _clip_unit(float(v[1]) / rho)
            q2 = -math.atan2(wz, wy) + abd_sign * math.acos(arg)
        else:
            q2 = 0.0
        q2 = min(max(_wrap(q2), lo[1]), hi[1])
        # rotator: turn (u_x, u_z) onto (v_x, v_z) in the sagittal plane
        uz = math.sin(q2) * wy + math.cos(q2) * wz
        if abs(v[0]) + abs(v[2]) > 1e-12 and abs(wx) + abs(uz) > 1e-12:
            q1 = math.atan2(float(v[2]), float(v[0])) - math.atan2(uz, wx)
        else:
            q1 = 0.0
        q1 = min(max(_wrap(q1), lo[0]), hi[0])
        e = self._forward_m(q1, q2, q3, c) - v
        return np.array([q1, q2, q3]), math.sqrt(float(e @ e))

    def inverse_preferred(self, leg: str, x: float, y: float, z: float,
                          point: np.ndarray | None = None) -> tuple[float, float, float]:
        """The preferred branch of :meth:`inverse` in plain floats (the walking engine's per-frame
        IK): positive knee, abductor leg-down, every angle clamped into its limits (the knee
        without wrapping). Returns (rotator, abductor, knee) in rad; no reachability check.
        """
        rb = self.robot
        m = self._mirror[leg]
        c = self._paw[leg] * m if point is None else np.asarray(point, dtype=float) * m
        vx = float(m[0]) * x - rb.hip_x
        vy = float(m[1]) * y - rb.hip_y
        vz = z
        cx, cy, cz = float(c[0]), float(c[1]), float(c[2])
        kx, ky, kz = float(self._knee[0]), float(self._knee[1]), float(self._knee[2])
        lo, hi = self._limits[leg]
        a = kx * cx + kz * cz
        b = kz * cx - kx * cz
        r = math.hypot(a, b)
        arg = (vx * vx + vy * vy + vz * vz - kx * kx - ky * ky - kz * kz
               - cx * cx - cy * cy - cz * cz) / (2.0 * r)
        arg = -1.0 if arg < -1.0 else (1.0 if arg > 1.0 else arg)
        q3 = math.atan2(b, a) + math.acos(arg)
        q3 = min(max(q3, float(lo[2])), float(hi[2]))
        c3, s3 = math.cos(q3), math.sin(q3)
        wx = kx + c3 * cx - s3 * cz
        wy = ky + cy
        wz = kz + s3 * cx + c3 * cz
        rho = math.hypot(wy, wz)
        arg2 = vy / rho
        arg2 = -1.0 if arg2 < -1.0 else (1.0 if arg2 > 1.0 else arg2)
        q2 = _wrap(-math.atan2(wz, wy) - math.acos(arg2))
        q2 = min(max(q2, float(lo[1])), float(hi[1]))
        uz = math.sin(q2) * wy + math.cos(q2) * wz
        q1 = _wrap(math.atan2(vz, vx) - math.atan2(uz, wx))
        q1 = min(max(q1, float(lo[0])), float(hi[0]))
        return q1, q2, q3

    def inverse_all(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """12 joint angles for (4, 3) paw-centre targets, and (4,) reachable flags."""
        t = np.asarray(targets, dtype=float).reshape(4, 3)
        out = np.zeros(12)
        ok = np.zeros(4, dtype=bool)
        for i, leg in enumerate(LEGS):
            out[3 * i:3 * i + 3], ok[i] = self.inverse(leg, t[i])
        return out, ok

    # ------------------------------------------------------------------ cowling
    def lower_leg_inclination(self, leg: str, angles: np.ndarray, body_pitch: float = 0.0,
                              body_roll: float = 0.0) -> float:
        """Inclination β (rad) of the lower leg, from pointing straight down, positive towards
        the leg's own end of the body; body pitch (REP-103: positive nose down) and roll included.

        β is the angle of the world's down direction as seen in the lower leg's sagittal plane,
        so abduction is accounted for exactly.
        """
        q = np.asarray(angles, dtype=float)
        m = self._mirror[leg]
        # world down expressed in the body frame
        cp, sp, cr, sr = math.cos(body_pitch), math.sin(body_pitch), math.cos(body_roll), \
            math.sin(body_roll)
        # body orientation R = Rz(yaw) Ry(pitch) Rx(roll); down_body = R^T (0, 0, -1)
        down_b = np.array([sp, -cp * sr, -cp * cr])
        d = m * down_b  # mirrored frame (reflection of a direction)
        # undo Ry(-q1), Rx(q2), Ry(-q3): d_lower = Ry(q3) Rx(-q2) Ry(q1) d
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        dx, dz = c1 * d[0] + s1 * d[2], -s1 * d[0] + c1 * d[2]
        dy = d[1]
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        dy, dz = c2 * dy + s2 * dz, -s2 * dy + c2 * dz
        c3, s3 = math.cos(q[2]), math.sin(q[2])
        dx, dz = c3 * dx + s3 * dz, -s3 * dx + c3 * dz
        # d_lower = (-sin β, ., -cos β)
        return math.atan2(-dx, -dz)

    def cowling_point(self, leg: str, inclination: float) -> np.ndarray:
        """Lowest point of a front leg's cowling arc, in the lower-leg frame (true axes), m.

        ``inclination`` is β of :meth:`lower_leg_inclination`. For a hind leg (no cowling) it
        returns the paw centre.
        """
        if not is_front(leg):
            return self.paw_point(leg)
        rb = self.robot
        ang = min(max(inclination - 0.5 * math.pi, rb.cowl_arc_min), rb.cowl_arc_max)
        pm = np.array([rb.cowl_center_forward - rb.cowl_radius * math.cos(ang),
                       rb.lateral_offset,
                       -rb.cowl_center_down + rb.cowl_radius * math.sin(ang)])
        return pm * self._mirror[leg]

    def cowling_arc(self, leg: str, n: int) -> np.ndarray:
        """(n, 3) points along a front leg's cowling arc from its paw end to its knee end,
        lower-leg frame (true axes), m — the simulator's collision geometry follows them."""
        rb = self.robot
        angs = np.linspace(rb.cowl_arc_min, rb.cowl_arc_max, n)
        pm = np.stack([rb.cowl_center_forward - rb.cowl_radius * np.cos(angs),
                       np.full(n, rb.lateral_offset),
                       -rb.cowl_center_down + rb.cowl_radius * np.sin(angs)], axis=1)
        return pm * self._mirror[leg]
