"""A stand-in sensor bridge for walking-engine tests: lock-step joint_states frames."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from aibo_gait_ros.conversions import time_to_ns as stamp_ns  # the engine tests import it here
from aibo_gait_ros.core.robot.config import JOINT_NAMES
from aibo_gait_ros.msg import StepPhase


class FakeFrames:
    """Publishes joint_states frames 8 ms apart, each only after the previous was answered."""

    def __init__(self, ros):
        self.node = ros.node('frames')
        self.pub = self.node.create_publisher(JointState, 'joint_states', 10)
        self.commands: list[JointState] = []
        self.phases: list[StepPhase] = []
        self.node.create_subscription(JointState, 'joint_commands', self._on_cmd, 50)
        self.node.create_subscription(StepPhase, 'step_phase', self.phases.append, 50)
        self.t_ns = 0
        self.node.create_timer(0.05, self._kick)      # until the engine is up

    def _send(self) -> None:
        self.pub.publish(JointState(header=self._hdr(), name=list(JOINT_NAMES),
                                    position=[0.0] * 12))

    def _hdr(self):
        return Header(stamp=Time(sec=self.t_ns // 10**9, nanosec=self.t_ns % 10**9))

    def _kick(self) -> None:
        if not self.commands:
            self._send()

    def _on_cmd(self, msg: JointState) -> None:
        if stamp_ns(msg.header.stamp) != self.t_ns:
            return
        self.commands.append(msg)
        self.t_ns += 8_000_000
        self._send()
