"""The walking engine node: gait parameters and requested motion in, joint targets out."""
from __future__ import annotations

import copy
import sys
from functools import partial
from pathlib import Path

from geometry_msgs.msg import Twist
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from aibo_gait_ros.conversions import (STAMP_FIELDS, EngineMessages, float_to_stamp,
                                       msg_to_gait, time_to_ns, twist_to_array)
from aibo_gait_ros.core.engine import WalkingEngine
from aibo_gait_ros.core.errors import AiboGaitError, GaitParameterError
from aibo_gait_ros.core.gait_table import load_gait_table
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot import FRAME_DT, JOINT_NAMES, load_robot
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.msg import FitnessProgress, FitnessReport, GaitParameters, StepPhase
from aibo_gait_ros.nodes._common import (StartGate, declare_readers, has_readers, latched_qos,
                                         reliable_qos, run_node, subscribe_fields)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

DEFAULT_GAITS = {'ers7': 'ers7_initial.yaml', 'ers210': 'ers210_table1_initial.yaml'}


def gait_parameters_qos() -> QoSProfile:
    """Reliable, transient-local, depth 1: a late-joining engine still gets the current gait."""
    return latched_qos()


class WalkingEngineNode(Node):
    """Turns the gait parameter set and the requested motion into joint targets every 8 ms.

    Parameters:
        executor (str, 'single_threaded'): ``events`` spins the node on rclpy's
            EventsExecutor (nodes/_common.py; the learn graph's choice).
        robot (str, 'ers7'): ``ers7`` or ``ers210`` (config/robots/).
        gait_file (str, ''): gait YAML to start with (the format evolution_manager exports as
            best_gait.yaml); '' = the robot's starting gait in config/gaits/.
        gait_table (str, ''): a gait-table YAML (config/gait_tables/): the engine blends its
            sets by the requested direction at every step start until a gait_parameters
            message arrives.
        clock_mode (str, 'accelerated'): ``accelerated`` — answer each ``joint_states`` frame
            with the command for the next frame, carrying that frame's stamp (lock-step with the
            bridge); ``realtime`` — run on an own 8 ms timer (steady clock).
        cmd_vel_timeout (float, 0.0): s of node clock without ``cmd_vel`` after which the
            request falls back to standing; 0 disables.
        wait_for_gait (bool, false), wait_for_cmd_vel (bool, false): accelerated mode: answer
            no frame before the first gait_parameters / cmd_vel message has arrived, so that a
            learning run starts at the same sim time in every run (deterministic replays).
        hold_for_next_gait (bool, false): accelerated mode, learning: once the ``fitness``
            report of the current gait is out (stamp T), answer no frame from T +
            ``handoff_delay`` until the next gait has arrived (sim time waits for the
            evolution manager). And so that this does not depend on when the report is
            computed: answer no frame stamped more than ``handoff_delay`` after the
            assessor's ``fitness/progress`` (sim time waits for the assessor; without it,
            a report computed late under load let the engine walk past T + handoff with the
            old gait, and the next gait took over later than in another run). Each wait
            lasts at most ``hold_timeout`` s on the steady clock.
        handoff_delay (float, 1.0): s of sim time, the evolution manager's value.
        start_time (float, 0.0): accelerated mode: frames stamped before this sim time (s) are
            answered with the first frame's joint targets without advancing the gait or
            publishing step_phase. The learn graph's bridge restarts the robot on the first
            command with its clock at this time (core.bridge.START_TIME); the free-run frames
            it publishes until that command arrives are answered, but the gait's clock starts
            at the restart, however long the command took to arrive.
        wait_for_readers (str[], ['']): accelerated mode: answer no frame until the nodes of
            these names subscribe to ``step_phase`` and the writer has matched them (the learn
            graph: the odometry estimator and the fitness assessor, which subscribe to it
            last: ``_common.StartGate``), so that sim time starts only once the graph is
            connected. [''] or empty: no gate.
        hold_timeout (float, 4.0): s (steady) after which a hold gives up and walks on (a
            missing assessor: until its next fitness/progress message).

    Publishes:
        joint_commands (sensor_msgs/JointState): 12 joint targets, rad.
        step_phase (aibo_gait_ros/StepPhase): every frame: gait id, step index, phase, step start,
            the request as asked and as executed.

    Subscribes:
        cmd_vel (geometry_msgs/Twist): requested motion, m/s and rad/s, body frame.
        gait_parameters (aibo_gait_ros/GaitParameters): the next parameter set, validated by
            the schema (a rejected set is logged with its reason, the current gait is kept);
            it takes over at the next step start at or after its header stamp (node clock;
            a zero stamp: the next step start), so that a learning run switches gaits at the
            same sim time in every run.
        joint_states (sensor_msgs/JointState): accelerated mode only: the frames to answer.
        fitness (aibo_gait_ros/FitnessReport), fitness/progress (aibo_gait_ros/FitnessProgress):
            with hold_for_next_gait only.
    """

    def __init__(self, **kw) -> None:
        super().__init__('walking_engine', **kw)
        p = self.declare_parameter
        robot_name = p('robot', 'ers7').value
        gait_file = p('gait_file', '').value
        table_file = p('gait_table', '').value
        self.mode = p('clock_mode', 'accelerated').value
        self.cmd_timeout = float(p('cmd_vel_timeout', 0.0).value)
        if self.mode not in ('accelerated', 'realtime'):
            raise AiboGaitError(f"clock_mode must be 'accelerated' or 'realtime', got {self.mode!r}")
        self.robot = load_robot(robot_name)
        path = Path(gait_file) if gait_file else config_dir() / 'gaits' / DEFAULT_GAITS[robot_name]
        gait = load_gait(path)
        self.table = load_gait_table(table_file) if table_file else None
        self.engine = WalkingEngine(self.robot, gait)
        self.request = (0.0, 0.0, 0.0)
        self.last_cmd_time = None
        self.rejected = 0
        self.wait_gait = bool(p('wait_for_gait', False).value) and self.mode == 'accelerated'
        self.wait_cmd = bool(p('wait_for_cmd_vel', False).value) and self.mode == 'accelerated'
        self.pending: list[tuple[int, object]] = []    # (not-before ns, GaitSet), in arrival order
        self.last_frame_ns = 0
        self.hold = bool(p('hold_for_next_gait', False).value) and self.mode == 'accelerated'
        self.handoff_ns = int(round(float(p('handoff_delay', 1.0).value) * 1e9))
        self.hold_timeout = float(p('hold_timeout', 4.0).value)
        self.latest_id = gait.gait_id       # the newest gait received
        self.hold_at: int | None = None     # sim time (ns) from which frames wait for a gait
        self.held_frame: JointState | None = None
        self.held_since = 0.0
        self.settled_ns: int | None = None  # fitness/progress: every report up to it is out
        self.progress_lost = False          # hold_timeout without progress: do not wait for it
        self.given_up: str | None = None    # the gait whose hold for a successor timed out
        self._first_targets = None          # before start_time: the first frame's targets

        self.cmd_pub = self.create_publisher(JointState, 'joint_commands', reliable_qos(10))
        # 2 s of frames, as deep as its consumers' subscriptions (see sensor_bridge)
        self.phase_pub = self.create_publisher(StepPhase, 'step_phase', reliable_qos(250))
        self.out_msgs = EngineMessages(JOINT_NAMES)     # both published as CDR bytes
        self.start_ns = int(round(float(p('start_time', 0.0).value) * 1e9))
        readers = declare_readers(self)
        self.gate = (StartGate(self, {f'step_phase read by {", ".join(readers)}':
                                      partial(has_readers, self, self.phase_pub, readers)})
                     if readers and self.mode == 'accelerated' else None)
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd_vel, 10)
        self.create_subscription(GaitParameters, 'gait_parameters', self._on_gait,
                                 gait_parameters_qos())
        if self.hold:
            self.create_subscription(FitnessReport, 'fitness', self._on_report, reliable_qos(10))
            self.create_subscription(FitnessProgress, 'fitness/progress', self._on_progress,
                                     latched_qos())
            self.steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(0.05, self._check_hold, clock=self.steady)
        if self.mode == 'accelerated':
            subscribe_fields(self, JointState, 'joint_states', self._on_frame, reliable_qos(10),
                             STAMP_FIELDS)
        else:
            self.create_timer(FRAME_DT, self._on_timer,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'{self.robot.name}: gait {gait.gait_id} from {path}, '
                               f'{self.mode} clock')

    def _on_cmd_vel(self, msg: Twist) -> None:
        v = twist_to_array(msg)
        if not all(map(lambda x: x == x and abs(x) < 1e6, v)):
            self.get_logger().warning(f'ignored cmd_vel with non-finite values {v.tolist()}',
                                      throttle_duration_sec=1.0)
            return
        request = (float(v[0]), float(v[1]), float(v[2]))
        if request != self.request:
            self._first_targets = None
        self.request = request
        self.last_cmd_time = self.get_clock().now()
        self.engine.set_request(*self.request)
        self.wait_cmd = False

    def _on_gait(self, msg: GaitParameters) -> None:
        try:
            gait = msg_to_gait(msg)
        except GaitParameterError as exc:
            self.rejected += 1
            self.get_logger().error(f'rejected gait: {exc}; keeping {self.engine.gait.gait_id}')
            return
        self.table = None
        not_before = time_to_ns(msg.header.stamp)
        if not_before and self.last_frame_ns >= not_before:
            self.get_logger().warning(
                f'gait {gait.gait_id} arrived {(self.last_frame_ns - not_before) * 1e-9:.3f} s '
                f'of sim time after its take-over stamp: this switch is not reproducible')
        self.pending.append((not_before, gait))
        self._first_targets = None
        self.latest_id = gait.gait_id
        self.hold_at = None
        self.wait_gait = False
        self.get_logger().info(f'gait {gait.gait_id} takes over at the first step start '
                               f'from {not_before * 1e-9:.3f} s')
        self._release_hold()

    def _on_report(self, msg: FitnessReport) -> None:
        """The current gait's report: the next gait takes over handoff_delay later."""
        self._reported(msg.gait_id, time_to_ns(msg.header.stamp))
        self._release_hold()

    def _on_progress(self, msg: FitnessProgress) -> None:
        """The assessor's frontier, with its newest report (the report may come second)."""
        if msg.last_report_gait_id:
            self._reported(msg.last_report_gait_id, time_to_ns(msg.last_report_stamp))
        upto = time_to_ns(msg.header.stamp)
        if self.settled_ns is None or upto > self.settled_ns:
            self.settled_ns = upto
        if self.progress_lost:
            self.progress_lost = False
            self.get_logger().info('fitness/progress again: waiting for the assessor again')
        self._release_hold()

    def _reported(self, gait_id: str, stamp: int) -> None:
        if gait_id == self.latest_id and gait_id != self.given_up:
            self.hold_at = stamp + self.handoff_ns

    def _may_step(self, ns: int) -> bool:
        """Whether frame ``ns`` can be answered now (hold_for_next_gait)."""
        if self.hold_at is not None:
            return ns < self.hold_at          # the next gait takes over at hold_at
        if self.settled_ns is None:
            self.settled_ns = ns              # nothing can be reported before the first frame
        # a report not out yet is stamped after settled_ns: its hold starts after this frame
        return self.progress_lost or ns - self.handoff_ns <= self.settled_ns

    def _release_hold(self) -> None:
        frame = self.held_frame
        if frame is not None and self._may_step(time_to_ns(frame.header.stamp)):
            self.held_frame = None
            self._step(frame.header.stamp)

    def _check_hold(self) -> None:
        if self.held_frame is None or (
                self.steady.now().nanoseconds * 1e-9 - self.held_since <= self.hold_timeout):
            return
        if self.hold_at is not None:
            self.get_logger().warning(f'no next gait {self.hold_timeout} s after the report of '
                                      f'{self.latest_id}: walking on with it')
            self.hold_at = None
            self.given_up = self.latest_id
        else:
            self.get_logger().warning(
                f'no fitness/progress past {(self.settled_ns or 0) * 1e-9:.3f} s for '
                f'{self.hold_timeout} s: walking on without waiting for the assessor')
            self.progress_lost = True
        self._release_hold()

    def _step(self, stamp) -> None:
        now_ns = time_to_ns(stamp)
        self.last_frame_ns = now_ns
        while self.pending and self.pending[0][0] <= now_ns:
            self.engine.set_gait(self.pending.pop(0)[1])   # takes over at the next step start
        if self.cmd_timeout > 0 and self.last_cmd_time is not None:
            age = (self.get_clock().now() - self.last_cmd_time).nanoseconds * 1e-9
            if age > self.cmd_timeout:
                self.engine.set_request(0.0, 0.0, 0.0)
        out = self.engine.step()
        if self.table is not None and out.step_start:
            self.engine.set_gait(self.table.gait_for(self.request))
        self.cmd_pub.publish(self.out_msgs.command(out.joint_targets, stamp=stamp))
        self.phase_pub.publish(self.out_msgs.phase(out, stamp=stamp))

    def _on_frame(self, msg: JointState) -> None:
        # Lock-step: the answer to frame t carries stamp t (DESIGN.md §2).
        if self.wait_gait or self.wait_cmd or (self.gate is not None and not self.gate.is_open):
            return
        ns = time_to_ns(msg.header.stamp)
        if ns < self.start_ns:
            self._answer_before_start(msg.header.stamp, ns)
            return
        if self.hold and not self._may_step(ns):
            self.held_frame = msg
            self.held_since = self.steady.now().nanoseconds * 1e-9
            return
        self._step(msg.header.stamp)

    def _answer_before_start(self, stamp, now_ns: int) -> None:
        """The first frame's targets, computed on a copy of the engine (its gait clock has not
        started) once per request and gait set: a new cmd_vel or gait computes them anew."""
        if self._first_targets is None:
            first = copy.deepcopy(self.engine)
            for not_before, gait in self.pending:
                if not_before <= self.start_ns:
                    first.set_gait(gait)
            self._first_targets = first.step().joint_targets
        self.last_frame_ns = now_ns
        self.cmd_pub.publish(self.out_msgs.command(self._first_targets, stamp=stamp))

    def _on_timer(self) -> None:
        self._step(float_to_stamp(self.get_clock().now().nanoseconds * 1e-9))


def main(args=None) -> int:
    return run_node(WalkingEngineNode, args)


if __name__ == '__main__':
    sys.exit(main())
