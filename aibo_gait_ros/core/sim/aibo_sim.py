"""``AiboSim``: the MuJoCo Aibo as a frame-by-frame robot backend.

Each :meth:`AiboSim.step` takes 12 joint targets (rad, JOINT_NAMES order, clipped to the joint
limits), holds them on the position servos for one 8 ms frame of ``substeps`` physics steps
(each ≤ 2 ms), and returns a :class:`SensorFrame`. Readings are sampled at the end of the
frame like the robot's own sensor frame; the accelerometer is the specific force through a
first-order low-pass updated every physics step (time constant ``accel_time_constant`` of the
robot yaml: the sensor's bandwidth), sampled at the end of the frame. Deterministic: one thread, identical inputs,
and all noise drawn from one ``numpy.random.Generator`` seeded by ``seed``.
"""
from __future__ import annotations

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


def _quat_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def _euler(q: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of quaternion w, x, y, z (ZYX, REP-103)."""
    w, x, y, z = q.tolist()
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
        self.model = build_model(robot, timestep=FRAME_DT / o.substeps)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self._dadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES])
        self._lower = robot.joint_lower.copy()
        self._upper = robot.joint_upper.copy()
        self._trunk = m.body('trunk').id
        self._floor = m.geom('floor').id
        self._accel_adr = m.sensor_adr[m.sensor('accel').id]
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
        self._gain0 = m.actuator_gainprm.copy()
        self._bias0 = m.actuator_biasprm.copy()
        self._total_mass = float(m.body_subtreemass[self._trunk])
        # accelerometer output low-pass (first order, exact per physics step; robot yaml)
        tau = robot.sensors.accel_time_constant
        self._accel_alpha = 1.0 - math.exp(-m.opt.timestep / tau) if tau > 0.0 else 1.0
        self._accel_state = np.zeros(3)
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
        self._accel_state = np.array(self.data.sensordata[self._accel_adr:self._accel_adr + 3])
        contact = self._contacts()
        self.paw_switches.reset(contact[0])
        frame = self._make_frame(contact, self.data.sensordata[
            self._accel_adr:self._accel_adr + 3].copy(), switches=self.paw_switches.state.copy())
        self._last = frame
        return frame

    def close(self) -> None:
        """Nothing to release (kept for the backend protocol)."""

    # ------------------------------------------------------------------ statistics
    def reset_statistics(self) -> None:
        """Restart the contact-fraction and slip accumulators."""
        self._n_stat = 0
        self._paw_count = np.zeros(4)
        self._leg_count = np.zeros(4)
        self._slip_sum = np.zeros(4)

    def contact_fraction(self) -> np.ndarray:
        """(4,) fraction of frames since reset_statistics with the paw ball on the floor."""
        return self._paw_count / max(self._n_stat, 1)

    def leg_contact_fraction(self) -> np.ndarray:
        """(4,) fraction of frames with any part of the lower leg on the floor."""
        return self._leg_count / max(self._n_stat, 1)

    def mean_slip(self) -> np.ndarray:
        """(4,) mean paw slip speed (m/s) over the frames the paw was in contact."""
        return self._slip_sum / np.maximum(self._paw_count, 1)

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
        if cmd.shape != (12,) or not math.isfinite(float(cmd.sum())):
            raise BackendError(f'command must be 12 finite joint angles, got {cmd!r}')
        m, d = self.model, self.data
        o = self.options
        self._cmd = np.minimum(np.maximum(cmd, self._lower), self._upper)
        if self._alive or self._restart_until > 0:
            d.ctrl[:] = self._cmd if self._alive else self._stand
        f = o.faults
        if f.fall_at is not None and not self._fall_done and d.time >= f.fall_at - 1e-9:
            self._fall_done = True
            self.push(f.fall_torque, f.fall_duration)
        adr = self._accel_adr
        acc = self._accel_state
        al = self._accel_alpha
        hold = self.field.holding
        push = d.time < self._push_until
        if hold or push:
            for _ in range(o.substeps):
                d.xfrc_applied[self._trunk] = 0.0
                if hold:
                    self._apply_hand()
                if d.time < self._push_until:
                    r = d.xmat[self._trunk].reshape(3, 3)
                    d.xfrc_applied[self._trunk, 3:6] += r[:, 0] * self._push_torque
                mujoco.mj_step(m, d)
                acc += al * (d.sensordata[adr:adr + 3] - acc)
            d.xfrc_applied[self._trunk] = 0.0
        else:
            for _ in range(o.substeps):
                mujoco.mj_step(m, d)
                acc += al * (d.sensordata[adr:adr + 3] - acc)
        accel = acc.copy()
        self._frame += 1
        d.time = self._frame * FRAME_DT   # no float drift in the stamps
        contact = self._contacts()
        switches = self.paw_switches.update(contact[0], self.rng)
        # field protocol and faults act on ground truth at the end of the frame
        if o.field.enabled:
            yaw = _euler(d.qpos[3:7])[2]
            self.field.update(d.time, FRAME_DT, d.qpos[0:3].copy(), yaw, d.qvel[0:3])
        self._update_power(m, d)
        frame = self._make_frame(contact, accel, switches=switches)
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
        """The field protocol's hand: PD to the scripted pose plus gravity compensation."""
        o = self.options
        d = self.data
        p, yaw = self.field.target(d.time)
        target_q = np.zeros(4)
        mujoco.mju_mulQuat(target_q, _quat_yaw(yaw - self.field._start_yaw),
                           self._hold_quat())
        force = o.hand_stiffness * (p - d.qpos[0:3]) - o.hand_damping * d.qvel[0:3]
        force[2] += self._total_mass * GRAVITY
        err = np.zeros(3)
        mujoco.mju_subQuat(err, target_q, d.qpos[3:7])   # in the trunk's local frame
        r = d.xmat[self._trunk].reshape(3, 3)
        omega_world = r @ d.qvel[3:6]
        torque = o.hand_rot_stiffness * (r @ err) - o.hand_rot_damping * omega_world
        # the hand holds the trunk at its origin; xfrc acts at the centre of mass
        rx, ry, rz = (d.qpos[0:3] - d.xipos[self._trunk]).tolist()
        fx, fy, fz = force.tolist()
        torque += (ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)
        d.xfrc_applied[self._trunk, 0:3] += force
        d.xfrc_applied[self._trunk, 3:6] += torque

    def _hold_quat(self) -> np.ndarray:
        """Orientation when the hand took the robot: level, with the start yaw."""
        return _quat_yaw(self.field._start_yaw)

    # ------------------------------------------------------------------ readings
    def _contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per leg: paw normal force, paw contact, paw slip, leg contact, leg slip."""
        m, d = self.model, self.data
        paw_f = np.zeros(4)
        paw_c = np.zeros(4, dtype=bool)
        leg_c = np.zeros(4, dtype=bool)
        paw_slip = np.zeros(4)
        paw_n = np.zeros(4)
        leg_slip = np.zeros(4)
        leg_n = np.zeros(4)
        ncon = d.ncon
        if ncon:
            con = d.contact
            geoms = con.geom[:ncon]
            dist = con.dist[:ncon]
            pos = con.pos[:ncon]
            floor = self._floor
            f6 = self._f6
            vel = self._vel6
            for i in range(ncon):
                g1, g2 = int(geoms[i, 0]), int(geoms[i, 1])
                g = g2 if g1 == floor else (g1 if g2 == floor else -1)
                if g < 0 or dist[i] > 0.0:   # not the floor, or inside the margin only
                    continue
                leg = int(self._geom_leg[g])
                if leg < 0:
                    continue
                b = int(self._lower_body[leg])
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
                # horizontal velocity of the touching point: v + w x (p - body origin)
                o = d.xpos[b]
                rx, ry, rz = pos[i, 0] - o[0], pos[i, 1] - o[1], pos[i, 2] - o[2]
                wx, wy, wz = vel[0], vel[1], vel[2]
                slip = math.hypot(vel[3] + wy * rz - wz * ry, vel[4] + wz * rx - wx * rz)
                leg_c[leg] = True
                leg_slip[leg] += slip
                leg_n[leg] += 1
                if self._geom_paw[g]:
                    mujoco.mj_contactForce(m, d, i, f6)
                    paw_f[leg] += abs(f6[0])
                    paw_c[leg] = True
                    paw_slip[leg] += slip
                    paw_n[leg] += 1
        if paw_n.any():
            paw_slip /= np.maximum(paw_n, 1)
        if leg_n.any():
            leg_slip /= np.maximum(leg_n, 1)
        return paw_f, paw_c, paw_slip, leg_c, leg_slip

    def _make_frame(self, contact: tuple[np.ndarray, ...], accel: np.ndarray, *,
                    switches: np.ndarray) -> SensorFrame:
        d = self.data
        paw_f, paw_c, paw_slip, leg_c, leg_slip = contact
        self._n_stat += 1
        self._paw_count += paw_c
        self._leg_count += leg_c
        self._slip_sum += paw_slip   # zero where not in contact
        qp = d.qpos
        x, y, z = float(qp[0]), float(qp[1]), float(qp[2])
        quat = qp[3:7].copy()
        roll, pitch, yaw = _euler(quat)
        r2 = d.xmat[self._trunk, 6:9]     # third row of the trunk rotation
        qv = d.qvel
        wz = float(r2[0] * qv[3] + r2[1] * qv[4] + r2[2] * qv[5])
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx, vy = float(qv[0]), float(qv[1])
        n = max(self._n_stat, 1)
        truth = GroundTruth(
            pose=np.array([x, y, yaw]),
            twist=np.array([cy * vx + sy * vy, -sy * vx + cy * vy, wz]),
            position=np.array([x, y, z]), orientation=quat, body_height=z,
            pitch=pitch, roll=roll, paw_contact=paw_c, paw_force=paw_f, paw_slip=paw_slip,
            leg_contact=leg_c, leg_slip=leg_slip, contact_fraction=self._paw_count / n,
            leg_contact_fraction=self._leg_count / n,
            fallen=bool(r2[2] < self.options.fallen_up_z),
            joint_torques=d.actuator_force.copy())
        return SensorFrame(
            stamp=round(self._frame * FRAME_DT, 9),
            joint_positions=self.encoders.read(qp[self._qadr], self.rng),
            paw_contacts=switches,
            acceleration=self.accelerometer.read(accel, self.rng),
            back_switch=self.field.switch_pressed and self.robot.sensors.back_switch,
            alive=self._alive,
            truth=truth)
