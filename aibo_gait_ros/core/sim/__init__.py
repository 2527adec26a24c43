"""The MuJoCo Aibo: model generation from the robot yaml, the simulator, sensors, field protocol.

``AiboSim(robot, seed=..., options=SimOptions(...))`` is the simulator; :mod:`.backend` makes it
the sensor bridge's ``sim`` backend (``core.bridge.backends``).
"""
from __future__ import annotations

from aibo_gait_ros.core.sim.aibo_sim import AiboSim, FaultOptions, SimOptions, standing_pose
from aibo_gait_ros.core.sim.field import FieldOptions, FieldProtocol
from aibo_gait_ros.core.sim.model import build_mjcf, build_model
from aibo_gait_ros.core.sim.sensors import NoiseOptions

__all__ = ['AiboSim', 'FaultOptions', 'FieldOptions', 'FieldProtocol', 'NoiseOptions',
           'SimOptions', 'build_mjcf', 'build_model', 'standing_pose']
