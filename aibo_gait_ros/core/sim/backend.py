"""The ``sim`` backend of the sensor bridge: the MuJoCo Aibo with the bridge's options.

:class:`SimBridgeOptions` are the sim's flat bridge parameters (noise, the field protocol, fault
injection, the start pose); :class:`SimBackend` is an :class:`~aibo_gait_ros.core.sim.aibo_sim.
AiboSim` that starts every run at that pose with the bridge's noise seed, so that a restart on
the first command replays the same noise whatever happened before it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.backend import BackendSpec, SensorFrame
from aibo_gait_ros.core.robot.config import RobotConfig
from aibo_gait_ros.core.sim.aibo_sim import AiboSim, FaultOptions, SimOptions
from aibo_gait_ros.core.sim.field import FieldOptions
from aibo_gait_ros.core.sim.sensors import NoiseOptions

_TIME = (-1.0, 1e6)


def _doc(text: str, low: float | None = None, high: float | None = None) -> dict:
    return {'doc': text, **({'range': (low, high)} if low is not None else {})}


@dataclass(frozen=True)
class SimBridgeOptions:
    """The simulated robot's options, declared by the sensor bridge as parameters."""

    noise: bool = field(default=True, metadata=_doc(
        'simulate encoder and accelerometer noise'))
    field_protocol: bool = field(default=True, metadata=_doc(
        "the paper's field protocol: the robot is picked up (back switch pressed) and turned "
        'at the ends of the 4.2 m x 2.7 m field'))
    fall_at: float = field(default=-1.0, metadata=_doc(
        's of sim time at which the robot is pushed over; < 0: never', *_TIME))
    overload: bool = field(default=False, metadata=_doc(
        'servo overload: a joint held at its limit switches its servos off'))
    overload_time: float = field(default=-1.0, metadata=_doc(
        's at the limit before the servos switch off; < 0: the robot yaml\'s value', *_TIME))
    power_off_time: float = field(default=-1.0, metadata=_doc(
        's the robot stays off after an overload; < 0: the robot yaml\'s value', *_TIME))
    start_pose: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0], metadata=_doc(
        'x, y (m, field frame, origin at the centre, x along its length) and yaw (rad) '
        'where the robot starts'))

    def __post_init__(self) -> None:
        pose = [float(v) for v in self.start_pose]
        if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
            raise BackendError(f'start_pose must be [x, y, yaw], got {list(self.start_pose)}')
        object.__setattr__(self, 'start_pose', pose)

    def sim_options(self) -> SimOptions:
        """The simulator's options."""
        faults = FaultOptions(
            fall_at=self.fall_at if self.fall_at >= 0 else None,
            overload=self.overload,
            overload_time=self.overload_time if self.overload_time >= 0 else None,
            power_off_time=self.power_off_time if self.power_off_time >= 0 else None)
        return SimOptions(noise=NoiseOptions(enabled=self.noise),
                          field=FieldOptions(enabled=self.field_protocol), faults=faults)


class SimBackend:
    """The MuJoCo Aibo as a bridge backend: every reset starts at the options' start pose and
    reseeds the noise with the bridge's seed."""

    def __init__(self, robot: RobotConfig, options: SimBridgeOptions, seed: int) -> None:
        self.robot = robot
        self.sim = AiboSim(robot, seed=seed, options=options.sim_options())
        x, y, yaw = options.start_pose
        self._start = {'x': x, 'y': y, 'yaw': yaw, 'seed': seed}

    def reset(self, pose: np.ndarray | None = None) -> SensorFrame:
        return self.sim.reset(pose, **self._start)

    def step(self, command_positions: np.ndarray) -> SensorFrame:
        return self.sim.step(command_positions)

    def close(self) -> None:
        self.sim.close()


SIM_BACKEND = BackendSpec('sim', 'the MuJoCo-simulated Aibo (ERS-7, ERS-210)',
                          SimBridgeOptions, SimBackend)
