"""``AiboSim``: the MuJoCo Aibo as a frame-by-frame robot backend.

Each :meth:`AiboSim.step` takes 12 joint targets (rad, JOINT_NAMES order, clipped to the joint
limits), holds them on the position servos for one 8 ms frame of ``substeps`` physics steps
(each ≤ 2 ms), and returns a :class:`SensorFrame`. Readings are sampled at the end of the
frame like the robot's own sensor frame; the accelerometer is the specific force through a
first-order low-pass updated every physics step (time constant ``accel_time_constant`` of the
robot yaml: the sensor's bandwidth), sampled at the end of the frame. Deterministic: one
thread, identical inputs, and all noise drawn from one ``numpy.random.Generator`` seeded by
``seed``.

Per frame the Python around MuJoCo is about as costly as the physics itself, so it works on
Python floats wherever it handles a handful of values (the accelerometer filter, the contact
scan, the paw switches, the ground truth): each numpy element operation it stands for is the
same IEEE double operation in the same order, so every output is bit for bit what elementwise
numpy gives. Matrix products stay numpy's (their summation order is the BLAS kernel's).
MuJoCo's data arrays are views of buffers that live as long as ``data``; they are looked up
once.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from dataclasses import field as dc_field

import mujoco
import numpy as np

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.backend import GroundTruth, SensorFrame
from aibo_gait_ros.core.robot.config import FRAME_DT, JOINT_NAMES, LEGS, RobotConfig, leg_mirror
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.sim.field import FieldOptions, FieldProtocol
from aibo_gait_ros.core.sim.model import build_model
from aibo_gait_ros.core.sim.sensors import Accelerometer, Encoders, NoiseOptions, PawSwitches

GRAVITY = 9.81
_mj_step = mujoco.mj_step
_OBJ_BODY = mujoco.mjtObj.mjOBJ_BODY
# MuJoCo's sensor history (its last samples kept in MjData.history): with it a frame's physics
# steps are one mj_step call, the accelerometer low-pass reading each step's sample afterwards
_SENSOR_HISTORY = hasattr(mujoco, 'mj_initSensorHistory')


_new = object.__new__


def _check_fields(cls: type, names: str) -> None:
    """``cls`` is a plain frozen dataclass with exactly the fields ``names`` (in order).

    The frames are built by filling a new instance's ``__dict__`` (see ``_make_frame``): a
    frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``, a few µs
    of every frame for the 16 fields of a GroundTruth. The instance is the same (attributes,
    equality, repr, pickling) as long as the class has no ``__post_init__``, no slots and no
    other fields; this check makes a change of the class fail at import."""
    fields = tuple(f.name for f in dataclasses.fields(cls))
    if fields != tuple(names.split()) or hasattr(cls, '__post_init__') or \
            hasattr(cls, '__slots__'):
        raise TypeError(f'{cls.__name__} changed (fields {fields}): update AiboSim._make_frame')


_check_fields(GroundTruth, 'pose twist position orientation body_height pitch roll paw_contact '
              'paw_force paw_slip leg_contact leg_slip contact_fraction leg_contact_fraction '
              'fallen joint_torques')
_check_fields(SensorFrame, 'stamp joint_positions paw_contacts acceleration back_switch alive '
              'truth')


@dataclass(frozen=True)
class FaultOptions:
    """Faults to inject (all off by default).

    ``fall_at``: sim time (s after reset) at which a push about the body's x axis tips the
    robot over. ``overload``: enable the ERS-7's overload power-off — a leg with a joint at its
    torque limit for ``overload_time`` s (None: the robot yaml's value) powers the robot off
    for ``power_off_time`` s (None: yaml), after which it restarts standing.
    """

    fall_at: float | None = None
    fall_torque: float = 1.5        # N·m about the body x axis
    fall_duration: float = 0.25     # s
    overload: bool = False
    overload_time: float | None = None
    power_off_time: float | None = None
    overload_fraction: float = 0.98  # |torque| ≥ this × limit counts as "at the limit"


@dataclass(frozen=True)
class SimOptions:
    """Simulator options; robot-specific numbers live in the robot yaml, not here."""

    substeps: int = 4                # physics steps per 8 ms frame (4 → 2 ms)
    settle_time: float = 1.0         # s of settling after reset (not part of the stream)
    drop_height: float = 0.003       # m, lowest geom above the floor when placed
    fallen_up_z: float = 0.5         # trunk up-axis z below this: fallen (60° tilt)
    noise: NoiseOptions = dc_field(default_factory=NoiseOptions)
    field: FieldOptions = dc_field(default_factory=FieldOptions)
    faults: FaultOptions = dc_field(default_factory=FaultOptions)
    hand_stiffness: float = 2000.0   # N/m, the field protocol's hand
    hand_damping: float = 120.0      # N·s/m
    hand_rot_stiffness: float = 4.0  # N·m/rad
    hand_rot_damping: float = 0.25   # N·m·s/rad


def standing_pose(robot: RobotConfig, height: float = 0.105) -> np.ndarray:
    """12 joint angles with every paw centre ``height`` below its hip, under the hip point."""
    kin = LegKinematics(robot)
    q = np.zeros(12)
    for i, leg in enumerate(LEGS):
        t = robot.hip_position(leg) + leg_mirror(leg) * np.array(
            [0.0, robot.lateral_offset, -height])
        q[3 * i:3 * i + 3], _ = kin.inverse(leg, t)
    return q


def _finite_command(cmd: np.ndarray, values: list[float]) -> bool:
    """Whether ``cmd.sum()`` is finite (the check of a command: no NaN, no infinity).

    Decided on the Python floats when every value lies within ±1e300 and their sum is finite:
    then no order of summation overflows and numpy's sum is finite too. Otherwise (a NaN, an
    infinity, an enormous value) numpy's sum decides, as it always did."""
    if math.isfinite(sum(values)) and -1e300 < min(values) and max(values) < 1e300:
        return True
    return math.isfinite(cmd.sum())


def _quat_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def _euler(q: np.ndarray | list[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of quaternion w, x, y, z (ZYX, REP-103)."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


class AiboSim:
    """The simulated Aibo. Implements ``core.robot.backend.RobotBackend``.

    Extras beyond the protocol (a real robot cannot give them): ``SensorFrame.truth``
    (:class:`GroundTruth`), :meth:`reset_statistics`, :meth:`contact_fraction`,
    :meth:`power_off`, :meth:`push`, and the MuJoCo ``model``/``data`` themselves.
    """

    def __init__(self, robot: RobotConfig, *, seed: int = 0,
                 options: SimOptions | None = None) -> None:
        self.robot = robot
        self.options = options or SimOptions()
        o = self.options
        if o.substeps < 1 or FRAME_DT / o.substeps > 0.002 + 1e-12:
            raise BackendError(f'substeps={o.substeps}: physics steps must be ≤ 2 ms')
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.model = build_model(robot, timestep=FRAME_DT / o.substeps,
                                 accel_history=o.substeps if _SENSOR_HISTORY else 0)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self._dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES])
        self._lower = robot.joint_lower.copy()
        self._upper = robot.joint_upper.copy()
        # the commands are clipped on Python floats unless a limit is zero (numpy's SIMD
        # maximum and minimum may tell -0.0 from 0.0 differently than a comparison does)
        self._limits = None if np.any(self._lower == 0.0) or np.any(self._upper == 0.0) \
            else list(zip(self._lower.tolist(), self._upper.tolist()))
        self._trunk = m.body('trunk').id
        self._floor = m.geom('floor').id
        self._accel_id = m.sensor('accel').id
        self._accel_adr = m.sensor_adr[self._accel_id]
        # geom -> leg index for lower-leg geoms; paw geoms flagged
        self._geom_leg = np.full(m.ngeom, -1)
        self._geom_paw = np.zeros(m.ngeom, dtype=bool)
        self._lower_body = np.array([m.body(f'{leg}_lower').id for leg in LEGS])
        for g in range(m.ngeom):
            b = m.geom_bodyid[g]
            if b in self._lower_body:
                self._geom_leg[g] = int(np.nonzero(self._lower_body == b)[0][0])
        for i, leg in enumerate(LEGS):
            self._geom_paw[m.geom(f'{leg}_paw').id] = True
        self._collide = np.nonzero(m.geom_contype > 0)[0]
        self._f6 = np.zeros(6)
        self._vel6 = np.zeros(6)
        # the contact scan's table: per geom None, or (leg index, is the paw ball)
        self._geom_role = [None if leg < 0 else (int(leg), bool(paw))
                           for leg, paw in zip(self._geom_leg, self._geom_paw)]
        self._lower_body_list = [int(v) for v in self._lower_body]
        d = self.data
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._ctrl = d.ctrl
        self._xpos = d.xpos
        self._accel_view = d.sensordata[self._accel_adr:self._accel_adr + 3]
        # the accelerometer's history, MuJoCo's layout: user slot, cursor (the newest sample),
        # substeps times, substeps x 3 values
        self._accel_history = None
        if _SENSOR_HISTORY:
            h = int(m.sensor_historyadr[self._accel_id])
            self._accel_history = d.history[h:h + 2 + 4 * o.substeps]
        self._trunk_z_row = d.xmat[self._trunk, 6:9]   # third row of the trunk rotation
        self._trunk_rot = d.xmat[self._trunk].reshape(3, 3)
        self._trunk_com = d.xipos[self._trunk]
        self._trunk_wrench = d.xfrc_applied[self._trunk]   # (6,) force, torque
        self._quat = d.qpos[3:7]
        self._omega = d.qvel[3:6]
        self._body_vel = d.qvel[0:6]   # the free joint's velocity
        self._target_q = np.zeros(4)   # the hand's buffers for mju_mulQuat, mju_subQuat
        self._rot_err = np.zeros(3)
        self._actuator_force = d.actuator_force
        q = self._qadr
        if not np.all(np.diff(q) == 1):
            raise BackendError('the model\'s joint angles must be consecutive in qpos')
        self._joint_start = int(q[0])   # qpos[start:start + 12]: the joints, JOINT_NAMES order
        self._fallen_up_z = o.fallen_up_z
        self._back_switch = robot.sensors.back_switch
        self._gain0 = m.actuator_gainprm.copy()
        self._bias0 = m.actuator_biasprm.copy()
        self._total_mass = float(m.body_subtreemass[self._trunk])
        self._weight = self._total_mass * GRAVITY   # the hand's gravity compensation
        self._hold_yaw = math.nan
        self._hold_q = np.zeros(4)
        # accelerometer output low-pass (first order, exact per physics step; robot yaml)
        tau = robot.sensors.accel_time_constant
        self._accel_alpha = 1.0 - math.exp(-m.opt.timestep / tau) if tau > 0.0 else 1.0
        self._accel = (0.0, 0.0, 0.0)   # the filter's state, Python floats
        n = o.noise
        s = robot.servo
        sens = robot.sensors
        on = n.enabled
        self.encoders = Encoders(
            (n.encoder_noise if n.encoder_noise is not None else s.encoder_noise) if on else 0.0,
            n.encoder_resolution if n.encoder_resolution is not None else s.encoder_resolution)
        self.paw_switches = PawSwitches(
            sens.paw_on_force, sens.paw_off_force,
            (n.paw_bounce_probability if n.paw_bounce_probability is not None
             else sens.paw_bounce_probability) if on else 0.0)
        self.accelerometer = Accelerometer(
            (n.accel_noise if n.accel_noise is not None else sens.accel_noise) if on else 0.0,
            sens.accel_range)
        self.field = FieldProtocol(o.field)
        f = o.faults
        self._overload_time = f.overload_time if f.overload_time is not None \
            else robot.overload_time
        self._power_off_time = f.power_off_time if f.power_off_time is not None \
            else robot.power_off_time
        self._frame = 0
        self._last: SensorFrame | None = None
        self._cmd = np.zeros(12)
        self._stand = standing_pose(robot)
        self.power_offs = 0
        self._placements = 0
        self.reset()

    # ------------------------------------------------------------------ placement
    def _lowest_point(self) -> float:
        """Lowest z of all collision geometry (after mj_kinematics)."""
        m, d = self.model, self.data
        low = math.inf
        for g in self._collide:
            if g == self._floor:
                continue
            pos = d.geom_xpos[g]
            size = m.geom_size[g]
            t = m.geom_type[g]
            if t == mujoco.mjtGeom.mjGEOM_SPHERE:
                z = pos[2] - size[0]
            elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
                axis_z = d.geom_xmat[g].reshape(3, 3)[2, 2]
                z = pos[2] - abs(axis_z) * size[1] - size[0]
            elif t == mujoco.mjtGeom.mjGEOM_BOX:
                r = d.geom_xmat[g].reshape(3, 3)
                z = pos[2] - float(np.abs(r[2, :]) @ size[:3])
            else:
                continue
            low = min(low, z)
        return low

    def _place(self, pose: np.ndarray, x: float, y: float, yaw: float) -> None:
        """Put the robot in joint pose ``pose`` just above the floor at (x, y, yaw), at rest."""
        m, d = self.model, self.data
        d.qpos[0:3] = (x, y, 0.0)
        d.qpos[3:7] = _quat_yaw(yaw)
        d.qpos[self._qadr] = pose
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.xfrc_applied[:] = 0.0
        d.ctrl[:] = pose
        mujoco.mj_kinematics(m, d)
        d.qpos[2] = self.options.drop_height - self._lowest_point()
        mujoco.mj_forward(m, d)
        self._placements += 1

    def _restart_history(self) -> None:
        """Refill the accelerometer's history with samples before the clock's time.

        MuJoCo keeps a history sorted by time and inserts a step's sample as the newest only
        if it is later than the newest kept; after the clock is set back (reset) the samples
        of the next steps would land among the old ones. The values do not matter: every
        frame reads only the samples of its own steps."""
        if self._accel_history is None:
            return
        n = self.options.substeps
        times = self.data.time + (np.arange(n) - n) * self.model.opt.timestep
        mujoco.mj_initSensorHistory(self.model, self.data, self._accel_id, times,
                                    np.zeros((n, 3)), float(self._accel_history[0]))

    def _settle(self, seconds: float) -> None:
        n = int(round(seconds / self.model.opt.timestep))
        if n > 0:
            mujoco.mj_step(self.model, self.data, n)

    def reset(self, pose: np.ndarray | None = None, *, x: float = 0.0, y: float = 0.0,
              yaw: float = 0.0, seed: int | None = None) -> SensorFrame:
        """Start standing in joint ``pose`` (default :func:`standing_pose`) at (x, y, yaw):
        dropped from just above the floor and settled for ``settle_time`` (not streamed).
        ``seed`` reseeds the noise. Returns the frame at stamp 0."""
        if seed is not None:
            self.seed = seed
            self.rng = np.random.default_rng(seed)
        q = self._stand if pose is None else np.clip(np.asarray(pose, float), self._lower,
                                                     self._upper)
        if q.shape != (12,):
            raise BackendError(f'pose must have 12 joint angles, got shape {q.shape}')
        mujoco.mj_resetData(self.model, self.data)
        self._restore_servos()
        self._place(q, x, y, yaw)
        self._settle(self.options.settle_time)
        self.data.time = 0.0
        self._restart_history()
        self._cmd = q.copy()
        self._frame = 0
        self._alive = True
        self._off_until = -1.0
        self._restart_until = -1.0
        self._at_limit = np.zeros(4)
        self._push_until = -1.0
        self._push_torque = 0.0
        self._fall_done = False
        self.field.reset()
        self.reset_statistics()
        self._accel = tuple(self._accel_view.tolist())
        contact = self._contacts()
        switches = self.paw_switches.reset(contact[0]).tolist()
        frame = self._make_frame(contact, self._accel, switches=switches, state=self._state())
        self._last = frame
        return frame

    def close(self) -> None:
        """Nothing to release (kept for the backend protocol)."""

    # ------------------------------------------------------------------ statistics
    def reset_statistics(self) -> None:
        """Restart the contact-fraction and slip accumulators."""
        self._n_stat = 0
        self._paw_count = [0.0] * 4   # float counts (the fractions divide them)
        self._leg_count = [0.0] * 4
        self._slip_sum = [0.0] * 4

    def contact_fraction(self) -> np.ndarray:
        """(4,) fraction of frames since reset_statistics with the paw ball on the floor."""
        return np.array(self._paw_count) / max(self._n_stat, 1)

    def leg_contact_fraction(self) -> np.ndarray:
        """(4,) fraction of frames with any part of the lower leg on the floor."""
        return np.array(self._leg_count) / max(self._n_stat, 1)

    def mean_slip(self) -> np.ndarray:
        """(4,) mean paw slip speed (m/s) over the frames the paw was in contact."""
        return np.array(self._slip_sum) / np.maximum(np.array(self._paw_count), 1)

    # ------------------------------------------------------------------ faults
    def power_off(self, seconds: float | None = None) -> None:
        """Switch the robot off now for ``seconds`` (default: power_off_time), as an overload
        does; it then restarts standing."""
        self._alive = False
        self.power_offs += 1
        self._off_until = self.data.time + (self._power_off_time if seconds is None
                                            else seconds)
        self.model.actuator_gainprm[:, 0] = 0.0
        self.model.actuator_biasprm[:, 1:3] = 0.0

    def _restore_servos(self) -> None:
        self.model.actuator_gainprm[:] = self._gain0
        self.model.actuator_biasprm[:] = self._bias0

    def push(self, torque: float, duration: float) -> None:
        """Apply ``torque`` (N·m) about the body's x axis for ``duration`` s (a shove)."""
        self._push_torque = torque
        self._push_until = self.data.time + duration

    # ------------------------------------------------------------------ stepping
    def step(self, command_positions: np.ndarray) -> SensorFrame:
        """Advance one 8 ms frame with joint targets ``command_positions`` (12,) rad."""
        cmd = np.asarray(command_positions, dtype=float)
        values = cmd.tolist() if cmd.shape == (12,) else None
        if values is None or not _finite_command(cmd, values):
            raise BackendError(f'command must be 12 finite joint angles, got {cmd!r}')
        m, d = self.model, self.data
        o = self.options
        # clipped to the joint limits: np.minimum(np.maximum(cmd, lower), upper) per element
        # (no NaN gets here)
        if self._limits is None:
            self._cmd = np.minimum(np.maximum(cmd, self._lower), self._upper)
        else:
            self._cmd = [hi if (c := lo if v < lo else v) > hi else c
                         for v, (lo, hi) in zip(values, self._limits)]
        if self._alive or self._restart_until > 0:
            self._ctrl[:] = self._cmd if self._alive else self._stand
        f = o.faults
        if f.fall_at is not None and not self._fall_done and d.time >= f.fall_at - 1e-9:
            self._fall_done = True
            self.push(f.fall_torque, f.fall_duration)
        # the accelerometer low-pass, per physics step: a += alpha * (s - a) per axis
        sd = self._accel_view
        al = self._accel_alpha
        a0, a1, a2 = self._accel
        hold = self.field.holding
        if hold or d.time < self._push_until:
            wrench = self._trunk_wrench
            for _ in range(o.substeps):
                wrench[:] = 0.0
                if hold:
                    self._apply_hand()
                if d.time < self._push_until:
                    wrench[3:6] += self._trunk_rot[:, 0] * self._push_torque
                _mj_step(m, d)
                s0, s1, s2 = sd.tolist()
                a0 += al * (s0 - a0)
                a1 += al * (s1 - a1)
                a2 += al * (s2 - a2)
            wrench[:] = 0.0
        elif self._accel_history is None:
            for _ in range(o.substeps):
                _mj_step(m, d)
                s0, s1, s2 = sd.tolist()
                a0 += al * (s0 - a0)
                a1 += al * (s1 - a1)
                a2 += al * (s2 - a2)
        else:   # one call; then each step's sample, oldest first, from the history
            n = o.substeps
            _mj_step(m, d, n)
            h = self._accel_history.tolist()
            newest = int(h[1])
            for i in range(newest + 1, newest + 1 + n):
                j = 2 + n + 3 * (i % n)
                a0 += al * (h[j] - a0)
                a1 += al * (h[j + 1] - a1)
                a2 += al * (h[j + 2] - a2)
        accel = self._accel = (a0, a1, a2)
        self._frame += 1
        t = d.time = self._frame * FRAME_DT   # no float drift in the stamps
        contact = self._contacts()
        switches = self.paw_switches.update_values(contact[0], self.rng)
        # field protocol and faults act on ground truth at the end of the frame
        state = self._state()
        if o.field.enabled:
            qp, qv, rpy = state
            self.field.update(t, FRAME_DT, qp[0:3], rpy[2], qv[0:3])
        if not self._alive or f.overload:
            placed = self._placements
            self._update_power(m, d)
            if self._placements != placed:
                state = self._state()
        frame = self._make_frame(contact, accel, switches=switches, state=state)
        if not self._alive:
            last = self._last if self._last is not None else frame
            frame = SensorFrame(stamp=frame.stamp, joint_positions=last.joint_positions,
                                paw_contacts=last.paw_contacts, acceleration=last.acceleration,
                                back_switch=last.back_switch, alive=False, truth=frame.truth)
        else:
            self._last = frame
        return frame

    def _update_power(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        f = self.options.faults
        t = d.time
        if self._alive and not f.overload:
            return
        if self._alive:
            if f.overload and self._overload_time is not None:
                lim = self.robot.servo.torque_limit * f.overload_fraction
                at = np.abs(d.actuator_force).reshape(4, 3).max(axis=1) >= lim
                self._at_limit = np.where(at, self._at_limit + FRAME_DT, 0.0)
                if np.any(self._at_limit >= self._overload_time - 1e-9):
                    self._at_limit[:] = 0.0
                    self.power_off()
            return
        if self._restart_until < 0 and t >= self._off_until - 1e-9:
            # restart standing where it lies: placed upright, servos on, settle (not streamed)
            x, y = float(d.qpos[0]), float(d.qpos[1])
            yaw = _euler(d.qpos[3:7])[2]
            self._restore_servos()
            self._place(self._stand, x, y, yaw)
            d.time = t
            self._restart_until = t + self.options.settle_time
        elif self._restart_until > 0 and t >= self._restart_until - 1e-9:
            self._restart_until = -1.0
            self._alive = True
            self._cmd = self._stand.copy()

    def _apply_hand(self) -> None:
        """The field protocol's hand: PD to the scripted pose plus gravity compensation.

        Added to the trunk's ``xfrc_applied`` (zeroed before each physics step while the hand
        holds). The element arithmetic is on Python floats; the two rotations stay numpy's
        matrix products."""
        o = self.options
        d = self.data
        fp = self.field
        px, py, pz, yaw = fp.target_values(d.time)
        target_q = self._target_q
        if self._hold_yaw != fp._start_yaw:   # the hand's start orientation, per pick-up
            self._hold_yaw = fp._start_yaw
            self._hold_q = self._hold_quat()
        mujoco.mju_mulQuat(target_q, _quat_yaw(yaw - fp._start_yaw), self._hold_q)
        x, y, z = self._qpos[0:3].tolist()
        vx, vy, vz = self._qvel[0:3].tolist()
        k, c = o.hand_stiffness, o.hand_damping
        fx = k * (px - x) - c * vx
        fy = k * (py - y) - c * vy
        fz = k * (pz - z) - c * vz
        fz += self._weight
        err = self._rot_err
        mujoco.mju_subQuat(err, target_q, self._quat)   # in the trunk's local frame
        r = self._trunk_rot
        wx, wy, wz = (r @ self._omega).tolist()   # angular velocity, world frame
        ex, ey, ez = (r @ err).tolist()
        k, c = o.hand_rot_stiffness, o.hand_rot_damping
        tx = k * ex - c * wx
        ty = k * ey - c * wy
        tz = k * ez - c * wz
        # the hand holds the trunk at its origin; xfrc acts at the centre of mass
        cx, cy, cz = self._trunk_com.tolist()
        rx, ry, rz = x - cx, y - cy, z - cz
        tx += ry * fz - rz * fy
        ty += rz * fx - rx * fz
        tz += rx * fy - ry * fx
        self._trunk_wrench += (fx, fy, fz, tx, ty, tz)

    def _hold_quat(self) -> np.ndarray:
        """Orientation when the hand took the robot: level, with the start yaw."""
        return _quat_yaw(self.field._start_yaw)

    # ------------------------------------------------------------------ readings
    def _contacts(self) -> tuple[list[float], list[bool], list[float], list[bool], list[float]]:
        """Per leg (lists of 4): paw normal force, paw contact, paw slip, leg contact, leg slip.

        One pass over MuJoCo's contacts on Python floats. A lower leg's velocity is asked of
        MuJoCo once per frame, at its first contact, and reused for its other contacts (it is
        a function of the state)."""
        paw_f = [0.0] * 4
        paw_c = [False] * 4
        paw_slip = [0.0] * 4
        leg_c = [False] * 4
        leg_slip = [0.0] * 4
        d = self.data
        if not d.ncon:
            return paw_f, paw_c, paw_slip, leg_c, leg_slip
        m = self.model
        con = d.contact
        floor = self._floor
        role = self._geom_role
        f6 = self._f6
        vel = self._vel6
        hypot = math.hypot
        paw_n = [0] * 4
        leg_n = [0] * 4
        legs: list[list[float] | None] = [None] * 4   # per leg: velocity and origin
        seen = []
        xpos: list[list[float]] | None = None
        for i, ((g1, g2), dist, (px, py, pz)) in enumerate(
                zip(con.geom.tolist(), con.dist.tolist(), con.pos.tolist())):
            if dist > 0.0:   # inside the margin only
                continue
            r = role[g2] if g1 == floor else (role[g1] if g2 == floor else None)
            if r is None:    # not a lower leg on the floor
                continue
            leg, paw = r
            lv = legs[leg]
            if lv is None:
                b = self._lower_body_list[leg]
                mujoco.mj_objectVelocity(m, d, _OBJ_BODY, b, vel, 0)
                if xpos is None:
                    xpos = self._xpos.tolist()
                lv = legs[leg] = vel.tolist() + xpos[b]
                seen.append(leg)
            wx, wy, wz, vx, vy, _, ox, oy, oz = lv
            # horizontal velocity of the touching point: v + w x (p - body origin)
            rx, ry, rz = px - ox, py - oy, pz - oz
            slip = hypot(vx + wy * rz - wz * ry, vy + wz * rx - wx * rz)
            leg_c[leg] = True
            leg_slip[leg] += slip
            leg_n[leg] += 1
            if paw:
                mujoco.mj_contactForce(m, d, i, f6)
                paw_f[leg] += abs(f6.item(0))
                paw_c[leg] = True
                paw_slip[leg] += slip
                paw_n[leg] += 1
        for k in seen:   # the mean over the leg's touching points
            if paw_n[k] > 1:
                paw_slip[k] /= paw_n[k]
            if leg_n[k] > 1:
                leg_slip[k] /= leg_n[k]
        return paw_f, paw_c, paw_slip, leg_c, leg_slip

    def _state(self) -> tuple[list[float], list[float], tuple[float, float, float]]:
        """The free joint's state as Python floats: qpos (all), qvel[0:6], roll-pitch-yaw."""
        qp = self._qpos.tolist()
        return qp, self._body_vel.tolist(), _euler(qp[3:7])

    def _make_frame(self, contact: tuple[list, ...], accel: tuple[float, float, float], *,
                    switches: list[bool],
                    state: tuple[list[float], list[float], tuple[float, float, float]]
                    ) -> SensorFrame:
        """The frame of the current MuJoCo state; ``state``: :meth:`_state` of it.

        The encoders' and the accelerometer's noise come from one draw of 15 standard
        normals: the generator's normal stream does not depend on how it is split into calls
        (12 then 3 give the same values). The frame's small vectors are views of two arrays
        made per frame, one of floats and one of flags: building an array from a Python list
        costs far more than its values, a view little. Each frame has arrays of its own."""
        paw_f, paw_c, paw_slip, leg_c, leg_slip = contact
        self._n_stat += 1
        n = self._n_stat
        pc, lc, ss = self._paw_count, self._leg_count, self._slip_sum
        fractions = [0.0] * 8
        for i in range(4):
            pc[i] += paw_c[i]
            lc[i] += leg_c[i]
            ss[i] += paw_slip[i]   # zero where not in contact
            fractions[i] = pc[i] / n
            fractions[4 + i] = lc[i] / n
        qp, (vx, vy, _, w0, w1, w2), (roll, pitch, yaw) = state
        x, y, z = qp[0], qp[1], qp[2]
        r20, r21, r22 = self._trunk_z_row.tolist()   # third row of the trunk rotation
        wz = r20 * w0 + r21 * w1 + r22 * w2
        cy, sy = math.cos(yaw), math.sin(yaw)
        noise = self.rng.standard_normal(15).tolist()
        v = np.fromiter([x, y, yaw, cy * vx + sy * vy, -sy * vx + cy * vy, wz, x, y, z,
                         *qp[3:7], *paw_f, *paw_slip, *leg_slip, *fractions,
                         *self.accelerometer.values(accel, noise[12:15]),
                         *self.encoders.values(qp[self._joint_start:self._joint_start + 12],
                                               noise[0:12])], np.float64, 48)
        flags = np.array(paw_c + leg_c + switches)
        truth = _new(GroundTruth)   # GroundTruth(...) without its __init__ (_check_fields)
        truth.__dict__.update(
            pose=v[0:3], twist=v[3:6], position=v[6:9], orientation=v[9:13], body_height=z,
            pitch=pitch, roll=roll, paw_contact=flags[0:4], paw_force=v[13:17],
            paw_slip=v[17:21], leg_contact=flags[4:8], leg_slip=v[21:25],
            contact_fraction=v[25:29], leg_contact_fraction=v[29:33],
            fallen=r22 < self._fallen_up_z, joint_torques=self._actuator_force.copy())
        frame = _new(SensorFrame)
        frame.__dict__.update(
            stamp=round(self._frame * FRAME_DT, 9), joint_positions=v[36:48],
            paw_contacts=flags[8:12], acceleration=v[33:36],
            back_switch=self.field.phase != 'walk' and self._back_switch, alive=self._alive,
            truth=truth)
        return frame
