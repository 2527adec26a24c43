"""A stand-in sensor bridge for walking-engine tests: the batched lock-step over real DDS.

It publishes a sensor_batch of the frames stepped since the last one (its frames 8 ms apart),
takes the engine's joint_command_batch answering the batch's last frame, "steps" one frame per
command and publishes the next batch — the sensor bridge's protocol without a robot. Every
answered frame is kept as a per-frame command (stamp, joint names, targets), and every
step_phase_batch frame as a per-frame step phase, so the tests read them frame by frame.
"""
from __future__ import annotations

from dataclasses import dataclass

from builtin_interfaces.msg import Time
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from aibo_gait_ros.conversions import step_phase_batch_to_samples
from aibo_gait_ros.conversions import time_to_ns as stamp_ns  # the engine tests import it here
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS
from aibo_gait_ros.msg import SensorBatch, StepPhaseBatch


def _time(ns: int) -> Time:
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


@dataclass
class Command:
    """One answered frame: what the per-frame joint_commands message would hold."""

    header: Header
    name: list[str]
    position: list[float]


@dataclass
class Phase:
    """One frame of a step_phase_batch, with the per-frame StepPhase's fields."""

    header: Header
    gait_id: str
    step_index: int
    phase: float
    step_start: bool


class FakeFrames:
    """Publishes sensor batches, each only after the previous batch's last frame was answered."""

    def __init__(self, ros):
        self.node = ros.node('frames')
        self.pub = self.node.create_publisher(SensorBatch, 'sensor_batch', 10)
        self.commands: list[Command] = []
        self.phases: list[Phase] = []
        self.batches: list[list[int]] = []           # the frame stamps of each batch sent
        self.node.create_subscription(JointTrajectory, 'joint_command_batch', self._on_cmd, 50)
        self.node.create_subscription(StepPhaseBatch, 'step_phase_batch', self._on_phase, 50)
        self.waiting = 0                              # the frame waiting for its answer
        self.node.create_timer(0.05, self._kick)      # until the engine is up

    def _send(self, frames: list[int]) -> None:
        n = len(frames)
        m = SensorBatch(header=Header(stamp=_time(frames[-1])), stamps=[_time(f) for f in frames],
                        joint_names=list(JOINT_NAMES), positions=[0.0] * (12 * n),
                        paw_names=list(LEGS), paw_contacts=[False] * (4 * n),
                        accelerations=[0.0, 0.0, 9.81] * n, back_switch=[False] * n)
        self.batches.append(frames)
        self.pub.publish(m)

    def _kick(self) -> None:
        if not self.commands:
            self._send([0])

    def _on_cmd(self, msg: JointTrajectory) -> None:
        if stamp_ns(msg.header.stamp) != self.waiting:
            return
        frames = []
        for k, pt in enumerate(msg.points):
            t = self.waiting + k * 8_000_000
            self.commands.append(Command(Header(stamp=_time(t)), list(msg.joint_names),
                                         list(pt.positions)))
            frames.append(t + 8_000_000)
        self.waiting = frames[-1]
        self._send(frames)

    def _on_phase(self, msg: StepPhaseBatch) -> None:
        for s in step_phase_batch_to_samples(msg):
            ns = int(round(s.stamp * 1e9))
            self.phases.append(Phase(Header(stamp=_time(ns)), s.gait_id, s.step_index, s.phase,
                                     s.step_start))
