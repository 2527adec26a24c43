"""The PWalk-style walking engine: a gait parameter set and a requested motion → joint targets.

Every 8 ms frame :meth:`WalkingEngine.step` advances the step phase, computes the ground-contact
point of each leg on its locus, and turns it into the leg's three joint angles with the analytic
inverse kinematics of :mod:`aibo_gait_ros.core.robot.kinematics` (the same geometry that odometry's
forward kinematics and the MuJoCo model use). The 26 parameters of
``config/gait_parameters.yaml`` are the GermanTeam engine's (Röfer 2004, section 4 and Table 1);
this module documents, next to the code that uses it, what each one does here.

Reading of Table 1 (the engine's choices where docs/design.md leaves room; checked on the simulator,
see docs/engine.md):

* **Walking frame.** Loci live in a ground-aligned frame W: origin at the body centre, z up
  (vertical), x forward along the floor. The body is pitched nose-down against W by the body
  pitch ``beta = asin((rear_z_offset − front_z_offset − knee_drop) / (2·hip_x))`` — the pitch
  that puts the hind paws and the front forearms on one floor (below). The ground phase moves
  a foot along that floor, not along the tilted body's x axis.
* **Locus point = the paw** (the GermanTeam engine's foot, as in rUNSWift's PWalk, whose
  ``hf``/``ffo`` are the paw's height/forward offset from the shoulder): the bottom of the paw
  ball, front and hind. **z offsets** are the height of the shoulder (front) / hip (rear) joint
  above that point. The front legs walk on their "knees" (paper section 4.1, Fig. 4: "the feet
  never have contact to the ground"): with the paw at Table 1's depth the forearm (cowling arc
  or elbow ball) hangs lower than the paw, by ``knee_drop`` (10 mm for the initial set, 23 mm
  for the best, at the locus centre), so the forearm carries the front and the paw stays clear.
  :data:`FRONT_FLOOR` = ``'forearm'`` takes that into account for the body pitch (a fixed point
  over the neutral pose, computed once per gait); ``'paw'`` would assume the paws' floor.
* **x offsets** are the forward distance of a locus centre from its own shoulder / hip joint,
  measured in W — rUNSWift PWalk's reading ("ffo: distance from shoulder ground to the home
  position of the front paws", 55–59 mm, next to Table 1's 55.88; "bfo" −50…−55 from the hip).
  (From the body centre, as docs/design.md suggests, the front paw would sit 9 mm behind the
  shoulder at 77 mm depth: the elbow then sits far back and the forearm would need the knee
  beyond its 122° limit to lie on the floor.) :data:`X_OFFSET_ORIGIN` switches the reading.
* **y offsets** are the lateral distance of the locus centre from the body centre line (both
  sides positive, mirrored for the right legs).
* **step heights** lift the contact point above the ground line during the air phase
  (a half-ellipse: the paper's "half-ellipsoidal locus").
* **tilts** rotate the whole locus of a leg pair (stroke and ellipse) about the lateral axis
  through its centre, in W; positive tilt is nose-down (the locus' front end lower), so a
  negative tilt (Table 1) raises the front end of the stroke and lowers its rear end.
* **phases** split one step cycle of a leg (fractions of ``step_duration``): ground (the foot
  moves backwards along the floor with the body), lift (the foot rises at the rear end of the
  stroke), air (it swings forward), lowering (it descends at the front end);
  air = 1 − ground − lift − lowering. The height is one half-sine over lift + air + lowering
  (the "half-ellipsoidal locus"), so the foot leaves the floor when the ground phase ends.
  A *negative* lift or lowering phase makes that height window overlap the ground phase: with
  lowering −0.02 the foot touches down 2 % of a cycle after its stroke began (it touches down
  moving), with a negative lift the foot starts rising before its stroke ends. The horizontal
  motion is unchanged, so the stance speed and the stroke stay those of the request. If lift +
  lowering leave less than :data:`MIN_AIR_PHASE` for the air phase, their positive parts are
  scaled down until it is left.
* **step size** (mm) is the largest stroke of a foot along x during its ground phase; a stance
  foot moving with the floor at body speed v covers v·ground·duration, so it caps the forward
  request at ``step_size / (duration · max(front_ground, rear_ground · x_ratio))``
  (:func:`kinematic_top_speed`). **sideways step size** (mm) caps the y stroke likewise, and
  **rotation step size** (rad) the turn of the body during a ground phase. A request beyond
  these limits is scaled down as a whole (its direction kept), then rate-limited so that the
  strokes change smoothly (:data:`REQUEST_RAMP_TIME`).
* **speed ratios** scale the hind feet's x (y) stroke against the front feet's; with a ratio of
  1.1 the hind feet move 10 % faster than the body would need (the paper: "this value modifies
  the amplitudes of the motion of the hind feet").
* **timing**: diagonal legs are in phase (lf with rh, rf with lh, half a cycle apart) in the
  sense that a diagonal pair *lifts off together*: a hind ground phase ends when its diagonal
  front leg's ends (with Table 1's best set, rear ground 0.34 against front 0.64, the hind foot
  touches down 0.30 of a cycle after the front knee; start-aligned, the rear would hang with no
  hind foot down right after the front touchdown and the robot rolls onto its swinging hind
  foot — measured 0.15 vs 0.28 m/s, docs/engine.md). The hind legs' cycle is further
  delayed against the front legs' by ``rear_phase_shift`` (fraction of a step). Step phase 0 is
  the touchdown of ``lf``.
* **body shift**: the body sways against the feet, synchronous to the step: along x by
  ``body_shift_x_ratio`` × 10 mm with twice the step frequency (both half-cycles of a trot push
  alike), along y by ``body_shift_y_ratio`` × 10 mm once per step (towards one diagonal pair,
  then the other), both delayed by ``body_shift_phase_offset`` (fraction of a step).

Motion overlay (docs/design.md, eqs. 2–5): a stance foot at (p_x, p_y) (its locus centre in W) must
move relative to the body by ``(−x_r + θ_r·p_y, −y_r − θ_r·p_x)`` to stay on the floor while the
body moves at (x_r, y_r, θ_r); for the hind feet with p_x = −r, p_y = ±r this is exactly
eqs. (2)–(5), for the front feet their counterpart with p_x = +r. The stroke of a leg during its
ground phase is that velocity × ground phase × duration (hind x/y components × speed ratios).

Gait switch: :meth:`WalkingEngine.set_gait` takes over at the next step start; from then on the
step phase runs at the new step duration and the new gait id is reported, while for one whole
step the joint targets blend from the old gait's (evaluated at the same phase) to the new one's
with a smoothstep weight, so that no joint target jumps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS, RobotConfig, is_front, is_left
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.schema import GaitSet, load_schema

__all__ = [
    'EngineOutput', 'GaitGeometry', 'WalkingEngine', 'kinematic_top_speed', 'request_limits',
    'locus_profile', 'X_OFFSET_ORIGIN', 'FRONT_FLOOR', 'MIN_AIR_PHASE', 'REQUEST_RAMP_TIME',
]

#: where the (front, rear) x offsets are measured from: ``'joint'`` (the leg's own shoulder/hip)
#: or ``'centre'`` (the body centre, docs/design.md's reading). See the module docstring.
X_OFFSET_ORIGIN: tuple[str, str] = ('joint', 'joint')
#: what the front legs stand on: ``'forearm'`` (the cowling / elbow below the paw locus sets the
#: body pitch, see :class:`GaitGeometry`) or ``'paw'`` (the paw locus' floor, Table 1 taken literally)
FRONT_FLOOR = 'forearm'
#: the smallest air phase (fraction of a step) the engine keeps when lift + lowering eat it up
MIN_AIR_PHASE = 0.05
#: seconds in which the executed request may go from 0 to a gait's top speed (per axis)
REQUEST_RAMP_TIME = 0.4

_MM = 1e-3
# Phase offsets of the legs' cycles: diagonal pairs in phase, the pairs half a cycle apart.
_LEG_PHASE = {'lf': 0.0, 'rh': 0.0, 'rf': 0.5, 'lh': 0.5}


@dataclass(frozen=True)
class EngineOutput:
    """One frame of the engine's output (SI units, body frame)."""

    joint_targets: np.ndarray   # (12,) rad, leg-major per robot.JOINT_NAMES
    gait_id: str
    step_index: int
    phase: float                # 0..1 of the current step
    step_start: bool            # True on the first frame of a step
    requested: np.ndarray       # (3,) x m/s, y m/s, theta rad/s, as asked
    executed: np.ndarray        # (3,) after the gait's limits and the ramp
    foot_targets: np.ndarray    # (4, 3) m, each leg's ground-contact point target, body frame


def locus_profile(psi: float, ground: float, lift: float, lowering: float
                  ) -> tuple[float, float]:
    """Horizontal position u ∈ [−½, ½] along the stroke and height fraction e ∈ [0, 1].

    ``psi`` is the leg's phase in [0, 1). In stroke coordinates (the stroke vector points the way
    the stance foot moves relative to the body) u runs from −½ (touchdown) to +½ (end of the
    stroke) during the ground phase, waits during the lift
    phase, swings back with a cosine profile during the air phase and waits during the lowering
    phase. e is the half-ellipse's height, sin(π s) over the air phase; with a negative lift or
    lowering phase its window overlaps the ground phase (see the module docstring).
    """
    lift_p = max(lift, 0.0)
    low_p = max(lowering, 0.0)
    swing = 1.0 - ground - lift_p - low_p
    if swing < MIN_AIR_PHASE:
        extra = lift_p + low_p
        scale = max(0.0, (1.0 - ground - MIN_AIR_PHASE) / extra) if extra > 0 else 0.0
        lift_p *= scale
        low_p *= scale
        lift = lift_p if lift >= 0 else lift
        lowering = low_p if lowering >= 0 else lowering
        swing = max(1.0 - ground - lift_p - low_p, MIN_AIR_PHASE)
    # horizontal
    if psi < ground:
        u = -0.5 + psi / ground
    elif psi < ground + lift_p:
        u = 0.5
    elif psi < ground + lift_p + swing:
        s = (psi - ground - lift_p) / swing
        u = 0.5 - 0.5 * (1.0 - math.cos(math.pi * s))
    else:
        u = -0.5
    # vertical: the foot is off the floor from the start of the lift phase to the end of the
    # lowering phase (it is lifted, swung, lowered); a negative lift / lowering phase widens
    # the window into the ground phase (rises before the stroke ends / touches down moving)
    start = ground + min(lift, 0.0)
    window = 1.0 - start - min(lowering, 0.0)
    s = (psi - start) % 1.0
    e = math.sin(math.pi * s / window) if s < window else 0.0
    return u, e


def request_limits(values: Mapping[str, float]) -> tuple[float, float, float]:
    """The largest executable (x m/s, y m/s, θ rad/s) of a gait, each alone (see module doc)."""
    t = values['step_duration']
    gf, gr = values['front_ground_phase'], values['rear_ground_phase']
    gx = max(gf, gr * values['rear_front_x_speed_ratio'])
    gy = max(gf, gr * values['rear_front_y_speed_ratio'])
    vx = values['step_size'] * _MM / (t * gx)
    vy = values['sideways_step_size'] * _MM / (t * gy)
    w = values['rotation_step_size'] / (t * max(gf, gr))
    return vx, vy, w


def kinematic_top_speed(gait: GaitSet | Mapping[str, float]) -> float:
    """Forward speed (m/s) the locus gives without slip at the largest stroke (docs/design.md).

    ``step_size / (duration · ground)``, with the ground phase of the leg whose stroke is the
    largest (hind ground phases count × the x speed ratio).
    """
    values = gait.values if isinstance(gait, GaitSet) else gait
    return request_limits(values)[0]


def _clip_request(req: tuple[float, float, float], limits: tuple[float, float, float]
                  ) -> tuple[float, float, float]:
    """The request scaled down as a whole into the ellipsoid of the limits (direction kept)."""
    q = 0.0
    out = list(req)
    for i in range(3):
        if limits[i] <= 0.0:
            out[i] = 0.0
        else:
            q += (out[i] / limits[i]) ** 2
    q = math.sqrt(q)
    if q > 1.0:
        out = [v / q for v in out]
    return out[0], out[1], out[2]


class GaitGeometry:
    """One parameter set converted into the engine's SI quantities (the per-frame work is
    plain float arithmetic)."""

    def __init__(self, robot: RobotConfig, gait: GaitSet,
                 kinematics: LegKinematics | None = None) -> None:
        kin = kinematics or LegKinematics(robot)
        v = dict(gait.values)
        self.gait = gait
        self.gait_id = gait.gait_id
        self.values = v
        ref = load_schema().body_shift_reference_mm * _MM
        fz, rz = v['front_z_offset'] * _MM, v['rear_z_offset'] * _MM
        self.duration = v['step_duration']
        self.limits = request_limits(v)
        self.body_shift_x = v['body_shift_x_ratio'] * ref
        self.body_shift_y = v['body_shift_y_ratio'] * ref
        self.body_shift_offset = v['body_shift_phase_offset']
        self._robot = robot
        self._kin = kin
        self._setup(fz, rz, 0.0)
        # The front legs rest on their forearm (cowling / elbow), which hangs lower than the paw:
        # the robot's real floor under the shoulders is ``knee_drop`` below the paw's locus. The
        # body pitch is the one that puts the hind paws and the front forearms on one floor, so
        # that the strokes run parallel to the real floor (fixed point, 4 iterations ≈ 0.01 mm).
        self.knee_drop = 0.0
        if FRONT_FLOOR == 'forearm':
            for _ in range(4):
                self.knee_drop = max(0.0, self._forearm_drop())
                self._setup(fz, rz, self.knee_drop)

    def _setup(self, fz: float, rz: float, drop: float) -> None:
        """Pitch and per-leg locus centres for front/rear z offsets and the forearm drop (m)."""
        robot, v = self._robot, self.values
        # body pitch (nose down positive, REP-103): shoulders fz + drop and hips rz above one floor
        self.pitch = math.asin(max(-1.0, min(1.0, (rz - fz - drop) / (2.0 * robot.hip_x))))
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        self.cos_pitch, self.sin_pitch = cp, sp
        self.ground_z = -0.5 * (fz + drop + rz)          # floor in W, below the body centre
        self.leg: dict[str, dict[str, float]] = {}
        for leg in LEGS:
            front = is_front(leg)
            pre = 'front_' if front else 'rear_'
            sx = 1.0 if front else -1.0
            sy = 1.0 if is_left(leg) else -1.0
            # the shoulder / hip joint in W
            jx = sx * robot.hip_x * cp
            jz = -sx * robot.hip_x * sp
            xo = v[pre + 'x_offset'] * _MM
            origin = X_OFFSET_ORIGIN[0 if front else 1]
            nx = (jx + xo) if origin == 'joint' else xo
            self.leg[leg] = {
                'nx': nx, 'ny': sy * v[pre + 'y_offset'] * _MM,
                'nz': jz - (fz if front else rz),
                'joint_z': jz,
                'height': v[pre + 'step_height'] * _MM,
                'cos_tilt': math.cos(v[pre + 'tilt']), 'sin_tilt': math.sin(v[pre + 'tilt']),
                'ground': v[pre + 'ground_phase'], 'lift': v[pre + 'lift_phase'],
                'lowering': v[pre + 'lowering_phase'],
                # hind legs: the ground phase *ends* with the diagonal front leg's (the pair
                # lifts off together), then delayed by rear_phase_shift (see module docstring)
                'shift': _LEG_PHASE[leg] - (0.0 if front else v['rear_phase_shift']
                                            - (v['rear_ground_phase']
                                               - v['front_ground_phase'])),
                'kx': 1.0 if front else v['rear_front_x_speed_ratio'],
                'ky': 1.0 if front else v['rear_front_y_speed_ratio'],
            }

    def _forearm_drop(self) -> float:
        """How far (m) the front forearm's lowest point (cowling arc or elbow ball) hangs below
        the paw ball's bottom in the neutral pose (locus centre), along W's vertical."""
        kin, robot = self._kin, self._robot
        p = self.leg['lf']
        ux, uy, uz = self.up_in_body()
        pb = self.to_body((p['nx'], p['ny'], p['nz']))
        r = robot.paw_radius
        q = np.array(kin.inverse_preferred('lf', pb[0] + r * ux, pb[1] + r * uy, pb[2] + r * uz))
        up = np.array((ux, uy, uz))
        beta = kin.lower_leg_inclination('lf', q, body_pitch=self.pitch)
        cowl = kin.forward('lf', q, point=kin.cowling_point('lf', beta))
        knee = kin.knee('lf', q)
        paw_bottom = float(up @ kin.forward('lf', q)) - r
        lowest = min(float(up @ cowl), float(up @ knee) - robot.knee_radius)
        return paw_bottom - lowest

    def contact_points_w(self, phase: float, req: tuple[float, float, float]
                         ) -> dict[str, tuple[float, float, float]]:
        """Each leg's ground-contact target in W (m) at step phase ``phase``, request ``req``."""
        x, y, th = req
        t = self.duration
        # body sway: the body moves by (bx, by) against the feet
        ph = 2.0 * math.pi * (phase + self.body_shift_offset)
        bx = self.body_shift_x * math.sin(2.0 * ph)
        by = self.body_shift_y * math.sin(ph)
        out: dict[str, tuple[float, float, float]] = {}
        for leg, p in self.leg.items():
            psi = (phase + p['shift']) % 1.0
            u, e = locus_profile(psi, p['ground'], p['lift'], p['lowering'])
            g = p['ground']
            # stance-foot velocity relative to the body (eqs. 2-5), times the ground phase
            sx = (-x + th * p['ny']) * p['kx'] * g * t
            sy = (-y - th * p['nx']) * p['ky'] * g * t
            dx = sx * u
            dz = p['height'] * e
            ct, st = p['cos_tilt'], p['sin_tilt']
            out[leg] = (p['nx'] + ct * dx + st * dz - bx,
                        p['ny'] + sy * u - by,
                        p['nz'] - st * dx + ct * dz)
        return out

    def to_body(self, pw: tuple[float, float, float]) -> tuple[float, float, float]:
        """A point of W in the body frame (the body is pitched by ``pitch`` against W)."""
        c, s = self.cos_pitch, self.sin_pitch
        return (c * pw[0] - s * pw[2], pw[1], s * pw[0] + c * pw[2])

    def up_in_body(self) -> tuple[float, float, float]:
        """W's vertical in the body frame."""
        return (-self.sin_pitch, 0.0, self.cos_pitch)


class WalkingEngine:
    """Turns a gait parameter set and a requested motion into 12 joint targets per 8 ms frame.

    ``set_gait`` takes over at the next step start; ``set_request`` may change every frame;
    ``step`` advances one frame and returns an :class:`EngineOutput`.
    """

    def __init__(self, robot: RobotConfig, gait: GaitSet, *,
                 kinematics: LegKinematics | None = None, dt: float = FRAME_DT) -> None:
        self.robot = robot
        self.kin = kinematics or LegKinematics(robot)
        self.dt = dt
        self._geo = GaitGeometry(robot, gait, self.kin)
        self._pending: GaitGeometry | None = None
        self._old: GaitGeometry | None = None      # gait being blended out
        self._blend = 1.0                          # 0..1 progress of the blend
        self._phase = 0.0
        self._step_index = 0
        self._first = True
        self._requested = (0.0, 0.0, 0.0)
        self._executed = [0.0, 0.0, 0.0]
        self._paw_r = robot.paw_radius

    # ---------------------------------------------------------------- inputs
    @property
    def gait(self) -> GaitSet:
        """The parameter set in use (the pending one takes over at the next step start)."""
        return self._geo.gait

    @property
    def geometry(self) -> GaitGeometry:
        return self._geo

    def set_gait(self, gait: GaitSet) -> None:
        """Use ``gait`` from the next step start on (blended in over one step)."""
        self._pending = GaitGeometry(self.robot, gait, self.kin)

    def set_request(self, x: float, y: float, theta: float) -> None:
        """Requested motion of the body: x, y in m/s, theta in rad/s (body frame, REP-103)."""
        self._requested = (float(x), float(y), float(theta))

    # ---------------------------------------------------------------- IK
    def _leg_angles(self, geo: GaitGeometry, leg: str, pw: tuple[float, float, float]
                    ) -> tuple[np.ndarray, tuple[float, float, float]]:
        """Joint angles that put the leg's contact point at ``pw`` (W); and the body-frame target."""
        pb = geo.to_body(pw)
        ux, uy, uz = geo.up_in_body()
        r = self._paw_r
        q = self.kin.inverse_preferred(leg, pb[0] + r * ux, pb[1] + r * uy, pb[2] + r * uz)
        return q, pb

    def _targets(self, geo: GaitGeometry, phase: float,
                 req: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        pts = geo.contact_points_w(phase, req)
        q = np.empty(12)
        feet = np.empty((4, 3))
        for i, leg in enumerate(LEGS):
            qi, pb = self._leg_angles(geo, leg, pts[leg])
            q[3 * i] = qi[0]
            q[3 * i + 1] = qi[1]
            q[3 * i + 2] = qi[2]
            feet[i] = pb
        return q, feet

    # ---------------------------------------------------------------- frame
    def step(self) -> EngineOutput:
        """Advance one frame and return the joint targets."""
        step_start = False
        if self._first:
            self._first = False
            step_start = True
        else:
            self._phase += self.dt / self._geo.duration
            if self._phase >= 1.0:
                self._phase -= 1.0
                self._step_index += 1
                step_start = True
                if self._pending is not None:
                    self._old, self._geo, self._pending = self._geo, self._pending, None
                    self._blend = 0.0
                elif self._old is not None and self._blend >= 1.0:
                    self._old = None
        # executed request: clipped into the gait's reach, then rate-limited
        target = _clip_request(self._requested, self._geo.limits)
        for i in range(3):
            lim = self._geo.limits[i]
            rate = lim * self.dt / REQUEST_RAMP_TIME if lim > 0 else 0.0
            d = target[i] - self._executed[i]
            if d > rate:
                d = rate
            elif d < -rate:
                d = -rate
            self._executed[i] += d
        req = (self._executed[0], self._executed[1], self._executed[2])
        q, feet = self._targets(self._geo, self._phase, req)
        if self._old is not None:
            self._blend = min(1.0, self._blend + self.dt / self._geo.duration)
            w = self._blend * self._blend * (3.0 - 2.0 * self._blend)
            if w < 1.0:
                q_old, feet_old = self._targets(self._old, self._phase,
                                                _clip_request(req, self._old.limits))
                q = (1.0 - w) * q_old + w * q
                feet = (1.0 - w) * feet_old + w * feet
            else:
                self._old = None
        return EngineOutput(
            joint_targets=q, gait_id=self._geo.gait_id, step_index=self._step_index,
            phase=self._phase, step_start=step_start,
            requested=np.array(self._requested), executed=np.array(req),
            foot_targets=feet)
