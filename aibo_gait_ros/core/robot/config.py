"""Robot descriptions: ``config/robots/<name>.yaml`` read into a frozen :class:`RobotConfig`.

The yaml keeps the sources' units (mm, degrees) with a source comment for every number;
:func:`load_robot` converts everything to SI (m, rad, kg, N, N·m, s). Legs and joints are always
ordered as :data:`LEGS` and :data:`JOINTS`; :data:`JOINT_NAMES` is leg-major.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from aibo_gait_ros.core.errors import RobotConfigError
from aibo_gait_ros.core.paths import config_dir

LEGS: tuple[str, ...] = ('lf', 'rf', 'lh', 'rh')
JOINTS: tuple[str, ...] = ('rotator', 'abductor', 'knee')
JOINT_NAMES: tuple[str, ...] = tuple(f'{leg}_{joint}' for leg in LEGS for joint in JOINTS)
ROBOT_NAMES: tuple[str, ...] = ('ers7', 'ers210')
FRAME_DT: float = 0.008

MM = 1e-3


def is_front(leg: str) -> bool:
    """True for the front legs ``lf``, ``rf``."""
    return leg[1] == 'f'


def is_left(leg: str) -> bool:
    """True for the left legs ``lf``, ``lh``."""
    return leg[0] == 'l'


def leg_mirror(leg: str) -> np.ndarray:
    """Signs (sx, sy, 1) that map the leg's own mirrored frame to the body frame and back."""
    return np.array([1.0 if is_front(leg) else -1.0, 1.0 if is_left(leg) else -1.0, 1.0])


@dataclass(frozen=True)
class ServoConfig:
    """PD position servo with a torque limit, and its encoder (SI units)."""

    kp: float                   # N·m/rad
    kv: float                   # N·m·s/rad
    torque_limit: float         # N·m
    armature: float             # kg·m²
    damping: float              # N·m·s/rad
    encoder_resolution: float   # rad (quantisation step)
    encoder_noise: float        # rad (std)


@dataclass(frozen=True)
class SensorConfig:
    """Paw switches, accelerometer and back switch."""

    paw_on_force: float         # N
    paw_off_force: float        # N
    paw_bounce_probability: float
    accel_position: tuple[float, float, float]  # m, body frame
    accel_noise: float          # m/s² (std)
    accel_range: float          # m/s² (clip)
    accel_time_constant: float  # s, first-order low-pass of the sensor's output (0: none)
    back_switch: bool


@dataclass(frozen=True)
class ContactConfig:
    """Paw/carpet contact: MuJoCo friction (slide, torsion, roll), solref, solimp; and the
    sliding friction of the plastic shell (cowling, knees, trunk) on the carpet (None: the
    paws' friction for every part)."""

    friction: tuple[float, float, float]
    solref: tuple[float, float]
    solimp: tuple[float, float, float]
    shell_friction: float | None = None


@dataclass(frozen=True)
class RobotConfig:
    """One Aibo model, SI units. Lengths in m, angles in rad, masses in kg.

    Leg geometry in each leg's mirrored frame (see ``kinematics`` module docstring):
    ``knee_in_upper`` is the knee joint relative to the hip point with all joints at zero,
    ``paw_in_lower[front|hind]`` the paw-ball centre relative to the knee.
    """

    name: str
    model: str
    hip_x: float
    hip_y: float
    upper_leg_length: float
    knee_offset: float
    lateral_offset: float
    front_lower_length: float
    front_lower_angle: float
    hind_lower_length: float
    hind_lower_angle: float
    paw_radius: float
    cowl_radius: float
    cowl_center_forward: float
    cowl_center_down: float
    cowl_arc_min: float
    cowl_arc_max: float
    cowl_width: float
    cowl_segments: int
    knee_radius: float
    trunk_length: float
    trunk_front: float
    trunk_width: float
    trunk_top: float
    trunk_bottom: float
    head_position: tuple[float, float, float]
    head_radius: float
    tail_position: tuple[float, float, float]
    tail_radius: float
    mass_trunk: float
    mass_head: float
    mass_tail: float
    mass_upper_leg: float
    mass_lower_leg: float
    joint_lower: np.ndarray     # (12,) rad, leg-major like JOINT_NAMES
    joint_upper: np.ndarray     # (12,) rad
    servo: ServoConfig
    sensors: SensorConfig
    contact: ContactConfig
    overload_time: float | None   # s; None: no overload power-off on this model
    power_off_time: float         # s

    @property
    def total_mass(self) -> float:
        """Sum of all body masses, kg."""
        return (self.mass_trunk + self.mass_head + self.mass_tail
                + 4 * (self.mass_upper_leg + self.mass_lower_leg))

    def hip_position(self, leg: str) -> np.ndarray:
        """Shoulder (front) or hip (hind) joint point in the body frame, m."""
        return leg_mirror(leg) * np.array([self.hip_x, self.hip_y, 0.0])

    @property
    def hip_positions(self) -> np.ndarray:
        """(4, 3) hip/shoulder points in leg order, m."""
        return np.stack([self.hip_position(leg) for leg in LEGS])

    def leg_limits(self, leg: str) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) limits, rad, of the leg's three joints."""
        i = LEGS.index(leg) * 3
        return self.joint_lower[i:i + 3].copy(), self.joint_upper[i:i + 3].copy()

    def knee_in_upper(self) -> np.ndarray:
        """Knee joint relative to the hip point, leg-mirrored frame, zero pose, m."""
        return np.array([self.knee_offset, 0.0, -self.upper_leg_length])

    def paw_in_lower(self, leg: str) -> np.ndarray:
        """Paw-ball centre relative to the knee, leg-mirrored frame, zero pose, m."""
        if is_front(leg):
            length, angle = self.front_lower_length, self.front_lower_angle
        else:
            length, angle = self.hind_lower_length, self.hind_lower_angle
        return np.array([length * math.sin(angle), self.lateral_offset,
                         -length * math.cos(angle)])


def _section(data: Mapping[str, Any], key: str, path: Path) -> Mapping[str, Any]:
    value = data.get(key)
    if not isinstance(value, Mapping):
        raise RobotConfigError(f'{path}: section {key!r} missing')
    return value


def _num(section: Mapping[str, Any], key: str, path: Path) -> float:
    try:
        return float(section[key])
    except (KeyError, TypeError, ValueError) as exc:
        raise RobotConfigError(f'{path}: {key!r} missing or not a number') from exc


def _vec(section: Mapping[str, Any], key: str, n: int, path: Path) -> tuple[float, ...]:
    value = section.get(key)
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise RobotConfigError(f'{path}: {key!r} must be a list of {n} numbers')
    return tuple(float(v) for v in value)


def load_robot(name: str, path: Path | None = None) -> RobotConfig:
    """Read ``config/robots/<name>.yaml`` (or ``path``) into a :class:`RobotConfig` in SI units."""
    if path is None:
        path = config_dir() / 'robots' / f'{name}.yaml'
    if not path.is_file():
        raise RobotConfigError(f'no robot description {path} (known: {", ".join(ROBOT_NAMES)})')
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f)
    if not isinstance(data, Mapping):
        raise RobotConfigError(f'{path}: not a mapping')
    geo = _section(data, 'geometry', path)
    mass = _section(data, 'mass', path)
    joints = _section(data, 'joints', path)
    servo = _section(data, 'servo', path)
    sensors = _section(data, 'sensors', path)
    contact = _section(data, 'contact', path)
    faults = _section(data, 'faults', path)

    def mm(key: str) -> float:
        return _num(geo, key, path) * MM

    def deg(key: str) -> float:
        return math.radians(_num(geo, key, path))

    lower, upper = [], []
    for _leg in LEGS:
        for joint in JOINTS:
            lo, hi = _vec(joints, joint, 2, path)
            if not lo < hi:
                raise RobotConfigError(f'{path}: joint range {joint} {lo}..{hi} is empty')
            lower.append(math.radians(lo))
            upper.append(math.radians(hi))
    on_force = _num(sensors, 'paw_on_force', path)
    off_force = _num(sensors, 'paw_off_force', path)
    if not 0.0 < off_force <= on_force:
        raise RobotConfigError(f'{path}: need 0 < paw_off_force <= paw_on_force')
    overload = faults.get('overload_time')
    joint_lower = np.array(lower)
    joint_upper = np.array(upper)
    joint_lower.setflags(write=False)
    joint_upper.setflags(write=False)
    cfg = RobotConfig(
        name=str(data.get('name', name)),
        model=str(data.get('model', name)),
        hip_x=mm('hip_x'), hip_y=mm('hip_y'),
        upper_leg_length=mm('upper_leg_length'), knee_offset=mm('knee_offset'),
        lateral_offset=mm('lateral_offset'),
        front_lower_length=mm('front_lower_length'), front_lower_angle=deg('front_lower_angle'),
        hind_lower_length=mm('hind_lower_length'), hind_lower_angle=deg('hind_lower_angle'),
        paw_radius=mm('paw_radius'),
        cowl_radius=mm('cowl_radius'), cowl_center_forward=mm('cowl_center_forward'),
        cowl_center_down=mm('cowl_center_down'),
        cowl_arc_min=deg('cowl_arc_min'), cowl_arc_max=deg('cowl_arc_max'),
        cowl_width=mm('cowl_width'), cowl_segments=int(_num(geo, 'cowl_segments', path)),
        knee_radius=mm('knee_radius'),
        trunk_length=mm('trunk_length'), trunk_front=mm('trunk_front'),
        trunk_width=mm('trunk_width'), trunk_top=mm('trunk_top'),
        trunk_bottom=mm('trunk_bottom'),
        head_position=tuple(v * MM for v in _vec(geo, 'head_position', 3, path)),
        head_radius=mm('head_radius'),
        tail_position=tuple(v * MM for v in _vec(geo, 'tail_position', 3, path)),
        tail_radius=mm('tail_radius'),
        mass_trunk=_num(mass, 'trunk', path), mass_head=_num(mass, 'head', path),
        mass_tail=_num(mass, 'tail', path), mass_upper_leg=_num(mass, 'upper_leg', path),
        mass_lower_leg=_num(mass, 'lower_leg', path),
        joint_lower=joint_lower, joint_upper=joint_upper,
        servo=ServoConfig(
            kp=_num(servo, 'kp', path), kv=_num(servo, 'kv', path),
            torque_limit=_num(servo, 'torque_limit', path),
            armature=_num(servo, 'armature', path), damping=_num(servo, 'damping', path),
            encoder_resolution=math.radians(_num(servo, 'encoder_resolution', path)),
            encoder_noise=math.radians(_num(servo, 'encoder_noise', path))),
        sensors=SensorConfig(
            paw_on_force=on_force, paw_off_force=off_force,
            paw_bounce_probability=_num(sensors, 'paw_bounce_probability', path),
            accel_position=tuple(v * MM for v in _vec(sensors, 'accel_position', 3, path)),  # type: ignore[arg-type]
            accel_noise=_num(sensors, 'accel_noise', path),
            accel_range=_num(sensors, 'accel_range', path),
            accel_time_constant=float(sensors.get('accel_time_constant', 0.0)),
            back_switch=bool(sensors.get('back_switch', True))),
        contact=ContactConfig(
            friction=_vec(contact, 'friction', 3, path),  # type: ignore[arg-type]
            solref=_vec(contact, 'solref', 2, path),  # type: ignore[arg-type]
            solimp=_vec(contact, 'solimp', 3, path),  # type: ignore[arg-type]
            shell_friction=(_num(contact, 'shell_friction', path)
                            if contact.get('shell_friction') is not None else None)),
        overload_time=None if overload is None else float(overload),
        power_off_time=_num(faults, 'power_off_time', path),
    )
    for key in ('upper_leg_length', 'front_lower_length', 'hind_lower_length', 'paw_radius',
                'cowl_radius', 'mass_trunk', 'mass_upper_leg', 'mass_lower_leg'):
        if getattr(cfg, key) <= 0.0:
            raise RobotConfigError(f'{path}: {key} must be positive')
    if cfg.servo.kp <= 0 or cfg.servo.torque_limit <= 0:
        raise RobotConfigError(f'{path}: servo kp and torque_limit must be positive')
    return cfg
