"""What a robot backend is: the sensor bridge's view of a robot, simulated or real.

A backend advances in 8 ms frames: it takes the 12 joint target positions (rad,
``JOINT_NAMES`` order) and returns the next :class:`SensorFrame`; only a simulator adds its
:class:`GroundTruth`. :class:`RobotBackend` is the protocol, :class:`BackendSpec` how a backend
registers with the bridge (``core.bridge.backends``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

import numpy as np

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.config import RobotConfig


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulator knows. World frame: x along the field, z up, origin at its centre.

    ``paw_contact``/``paw_slip``/``contact_fraction`` are per leg in LEGS order and count the
    paw ball only; ``leg_contact``/``leg_slip`` count any part of the lower leg (the front
    legs' cowling and knee included). Slip is the horizontal speed (m/s) of the touching point
    over the ground at the end of the frame, averaged over the leg's touching points (0 when
    not in contact).
    Contact fractions are running means since the last ``reset_statistics``.
    """

    pose: np.ndarray               # (3,) x, y (m), yaw (rad)
    twist: np.ndarray              # (3,) vx, vy (m/s, body-heading frame), wz (rad/s)
    position: np.ndarray           # (3,) trunk origin, world, m
    orientation: np.ndarray        # (4,) quaternion w, x, y, z
    body_height: float             # m, trunk origin above the floor
    pitch: float                   # rad, REP-103 (positive nose down)
    roll: float                    # rad
    paw_contact: np.ndarray        # (4,) bool, true physical paw contact
    paw_force: np.ndarray          # (4,) N, normal force on the paw ball (frame mean)
    paw_slip: np.ndarray           # (4,) m/s
    leg_contact: np.ndarray        # (4,) bool
    leg_slip: np.ndarray           # (4,) m/s
    contact_fraction: np.ndarray   # (4,) paw contact fraction since reset_statistics
    leg_contact_fraction: np.ndarray  # (4,)
    fallen: bool
    joint_torques: np.ndarray      # (12,) N·m actuator torques


@dataclass(frozen=True)
class SensorFrame:
    """One 8 ms frame of what the robot reports (plus ground truth when simulated).

    ``acceleration`` is the specific force in the body frame (REP-103), m/s², gravity
    included like a real accelerometer: about (0, 0, +9.81) standing level. While the robot
    is powered off ``alive`` is False and the other readings are the last ones (a bridge
    publishes nothing for such frames).
    """

    stamp: float                   # s, time at the end of the frame
    joint_positions: np.ndarray    # (12,) rad, JOINT_NAMES order, encoder noise/quantisation
    paw_contacts: np.ndarray       # (4,) bool, paw switches, LEGS order
    acceleration: np.ndarray       # (3,) m/s²
    back_switch: bool
    alive: bool = True
    truth: GroundTruth | None = field(default=None)


@runtime_checkable
class RobotBackend(Protocol):
    """A robot the bridge can drive frame by frame."""

    robot: RobotConfig

    def reset(self, pose: np.ndarray | None = None) -> SensorFrame:
        """Start (or restart) standing in the joint ``pose`` (12,), returning the first frame."""
        ...

    def step(self, command_positions: np.ndarray) -> SensorFrame:
        """Send 12 joint targets (rad) and advance one 8 ms frame."""
        ...

    def close(self) -> None:
        """Release resources (sockets, simulator)."""
        ...


@dataclass(frozen=True)
class BackendSpec:
    """One backend: its options dataclass and ``create(robot, options, seed) -> backend``."""

    name: str
    description: str
    options: type
    create: Callable[[RobotConfig, Any, int], RobotBackend]

    def parse_options(self, values: Mapping[str, Any]) -> Any:
        """The options dataclass from a flat mapping; an unknown key is a clear error."""
        names = {f.name for f in dataclasses.fields(self.options)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise BackendError(f'unknown option {unknown[0]!r} for backend {self.name!r} '
                               f'(known: {", ".join(sorted(names))})')
        return self.options(**values)
