"""The walking engine node: gait parameters and requested motion in, joint targets out."""
from __future__ import annotations

import copy
import sys
from functools import partial
from pathlib import Path

from geometry_msgs.msg import Twist
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from aibo_gait_ros.conversions import (BATCH_STAMP_FIELDS, FRAME_NS, EngineMessages,
                                       InputMessageError, batch_stamps_ns, check_batch_stamps,
                                       float_to_stamp, msg_to_gait, ns_to_stamp, time_to_ns,
                                       twist_to_array)
from aibo_gait_ros.core.bridge.pacing import CLOCK_MODES
from aibo_gait_ros.core.engine.gait_table import load_gait_table
from aibo_gait_ros.core.engine.handoff import Handoff
from aibo_gait_ros.core.engine.walking import WalkingEngine
from aibo_gait_ros.core.errors import GaitParameterError
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.robot.config import FRAME_DT, JOINT_NAMES, ROBOT_NAMES, load_robot
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.msg import (FitnessProgress, FitnessReport, GaitParameters, SensorBatch,
                               StepPhase, StepPhaseBatch)
from trajectory_msgs.msg import JointTrajectory
from aibo_gait_ros.nodes.common import (EXECUTOR, STAMP_HORIZON, StampHorizon, Warnings,
                                        latched_qos, publish_frames_param, reliable_qos, run_node,
                                        subscribe_fields)
from aibo_gait_ros.nodes.parameters import Param, declare, documented
from aibo_gait_ros.nodes.startup import WAIT_FOR_READERS, StartGate, has_readers, readers

#: what paces the engine's frames in realtime mode (see the parameter pace)
PACES = ('sensor_batch', 'timer')
#: a sensor batch ending this far (ns) before the newest frame answered comes from a robot that
#: restarted behind the graph's time (see WalkingEngineNode._answer_restarted_robot)
ROBOT_RESTART_NS = 1_000_000_000

PARAMETERS = (
    EXECUTOR,
    Param('robot', 'ers7', 'the robot model (config/robots/<robot>.yaml)', choices=ROBOT_NAMES),
    Param('gait_file', '',
          "gait YAML to start with (the format of a learn run's best_gait.yaml); '': the "
          "robot's start gait in config/gaits/"),
    Param('gait_table', '',
          'a gait-table YAML (config/gait_tables/): its gait sets are blended by the requested '
          "direction at every step start until a gait_parameters message arrives; '': none"),
    Param('clock_mode', 'accelerated',
          'accelerated: sim time, in lock-step with the bridge (hold, start_time, wait_for_* '
          'apply); realtime: wall-clock time, frames paced by the robot (or pace timer)',
          choices=CLOCK_MODES),
    Param('pace', 'sensor_batch',
          "realtime mode: answer each sensor_batch (the robot's frames pace the engine, as "
          'OPEN-R asks for each buffer of joint commands), or timer: an own 8 ms steady-clock '
          'timer publishing joint_commands every frame (for a stack without the sensor bridge); '
          'accelerated mode always answers sensor_batch', choices=PACES),
    Param('cmd_vel_timeout', 0.0,
          's of node clock without cmd_vel after which the request falls back to standing; '
          '0: never', 0.0, 3600.0),
    Param('wait_for_gait', False,
          'accelerated mode: answer no frame before the first gait_parameters message, so that '
          'a learning run starts at the same sim time in every run'),
    Param('wait_for_cmd_vel', False,
          'accelerated mode: answer no frame before the first cmd_vel message'),
    Param('hold_for_next_gait', False,
          "accelerated mode, learning: once the current gait's fitness report is out (stamp "
          'T), answer no frame from T + handoff_delay until the next gait has arrived, and none '
          "stamped more than handoff_delay after the assessor's fitness/progress "
          '(core.engine.handoff): every gait takes over at the same sim time however loaded '
          'the machine is'),
    Param('handoff_delay', 1.0,
          "s of sim time from a fitness report to the next gait's take-over (the evolution "
          "manager's value)", 0.0, 60.0),
    Param('hold_timeout', 4.0,
          's on the steady clock after which a hold gives up and walks on (without a next gait: '
          "with the current one; without the assessor's progress: without waiting for it)",
          0.0, 3600.0),
    Param('batch_frames', 4,
          'frames answered per sensor_batch (the OPEN-R buffer of four 8 ms frames): the '
          "commands for the batch's last frame and the frames after it, fewer where a hold "
          'or start_time stops them; 1: every frame on its own', 1, 16),
    Param('lookahead', 1,
          'accelerated mode: batches answered ahead: the answer to a sensor batch ending at '
          'frame t covers the frames up to t + (1 + lookahead) × batch_frames − 1, so that the '
          'bridge steps one batch while the engine computes the next (each frame gets the same '
          'targets; only when they are computed changes); 0: just the batch from t', 0, 4),
    publish_frames_param('step_phase for every frame',
                         ' (the learn graph reads step_phase_batch)'),
    Param('start_time', 0.0,
          "accelerated mode: frames stamped before this sim time (s) are answered with the first "
          "frame's joint targets without advancing the gait or publishing step_phase (the learn "
          "graph's bridge restarts the robot at this time)", 0.0, 1e6),
    STAMP_HORIZON,
    WAIT_FOR_READERS,
)


@documented(PARAMETERS)
class WalkingEngineNode(Node):
    """Turns the gait parameter set and the requested motion into joint targets every 8 ms.

    Parameters:
        {PARAMETERS}

    Publishes:
        joint_command_batch (trajectory_msgs/JointTrajectory): the answer to a sensor_batch
            ending at frame t: the 12 joint targets (rad) of frames t, t + 8 ms, ... (one
            point each, time_from_start k × 8 ms), header.stamp t.
        step_phase_batch (aibo_gait_ros/StepPhaseBatch): the step clock of those frames: gait
            id, step index, phase, step start, the request as asked and as executed.
        joint_commands (sensor_msgs/JointState): pace timer: 12 joint targets every 8 ms.
        step_phase (aibo_gait_ros/StepPhase): every frame, with publish_frames (realtime mode).

    Subscribes:
        cmd_vel (geometry_msgs/Twist): requested motion, m/s and rad/s, body frame.
        gait_parameters (aibo_gait_ros/GaitParameters): the next parameter set, validated by
            the schema (a rejected set is logged with its reason, the current gait is kept);
            it takes over at the next step start at or after its header stamp (node clock;
            a zero stamp: the next step start), so that a learning run switches gaits at the
            same sim time in every run.
        sensor_batch (aibo_gait_ros/SensorBatch): the frames to answer (only their stamps
            are read); not with pace timer.
        fitness (aibo_gait_ros/FitnessReport), fitness/progress (aibo_gait_ros/FitnessProgress):
            with hold_for_next_gait only.
    """

    def __init__(self, **kw) -> None:
        super().__init__('walking_engine', **kw)
        v = declare(self, PARAMETERS)
        self.mode = v['clock_mode']
        self.cmd_timeout = float(v['cmd_vel_timeout'])
        self.robot = load_robot(v['robot'])
        path = Path(v['gait_file']) if v['gait_file'] else default_gait(v['robot'])
        gait = load_gait(path)
        self.table = load_gait_table(v['gait_table']) if v['gait_table'] else None
        self.engine = WalkingEngine(self.robot, gait)
        self.request = (0.0, 0.0, 0.0)
        self.last_cmd_time = None
        self.rejected = 0
        self._warnings = Warnings(self.get_logger())
        self._future = StampHorizon(self, float(v['stamp_horizon']), self._warnings)
        accelerated = self.mode == 'accelerated'
        self.answers_batches = accelerated or v['pace'] == 'sensor_batch'
        self.wait_gait = bool(v['wait_for_gait']) and accelerated
        self.wait_cmd = bool(v['wait_for_cmd_vel']) and accelerated
        self.batch_frames = int(v['batch_frames'])
        self.publish_frames = bool(v['publish_frames'])
        self.answered_ns = -1                # the newest frame answered (accelerated mode)
        self._last_targets = None            # ... and its joint targets
        # frames answered per sensor batch, counted from the batch's last frame
        self.horizon = self.batch_frames * (1 + int(v['lookahead']) if accelerated else 1)
        self.horizon_ns = -1                 # the last frame the newest sensor batch asks for
        self.handoff: Handoff[int] = Handoff(
            gait.gait_id, hold=bool(v['hold_for_next_gait']) and accelerated,
            handoff_ns=int(round(float(v['handoff_delay']) * 1e9)),
            hold_timeout=float(v['hold_timeout']))
        self._first_targets = None          # before start_time: the first frame's targets

        # command batches answering sensor batches, or (pace timer) a command a frame
        self.cmd_pub = (self.create_publisher(JointTrajectory, 'joint_command_batch',
                                              reliable_qos(10)) if self.answers_batches else
                        self.create_publisher(JointState, 'joint_commands', reliable_qos(10)))
        # 2 s of frames, as deep as its consumers' subscriptions (see sensor_bridge)
        self.phase_pub = self.create_publisher(StepPhaseBatch, 'step_phase_batch',
                                               reliable_qos(250))
        self.frame_phase_pub = (self.create_publisher(StepPhase, 'step_phase', reliable_qos(250))
                                if self.publish_frames else None)
        self.out_msgs = EngineMessages(JOINT_NAMES)     # published as CDR bytes
        self.start_ns = int(round(float(v['start_time']) * 1e9))
        names = readers(v)
        writers = [self.phase_pub] + ([self.frame_phase_pub] if self.frame_phase_pub else [])
        self.gate = (StartGate(self, {f'step_phase read by {", ".join(names)}':
                                      partial(has_readers, self, writers, names)})
                     if names and accelerated else None)
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd_vel, 10)
        self.create_subscription(GaitParameters, 'gait_parameters', self._on_gait, latched_qos())
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.handoff.hold:
            self.create_subscription(FitnessReport, 'fitness', self._on_report, reliable_qos(10))
            self.create_subscription(FitnessProgress, 'fitness/progress', self._on_progress,
                                     latched_qos())
            self.create_timer(0.05, self._check_hold, clock=self.steady)
        if self.answers_batches:
            subscribe_fields(self, SensorBatch, 'sensor_batch', self._on_batch, reliable_qos(10),
                             BATCH_STAMP_FIELDS)
        else:
            self.create_timer(FRAME_DT, self._on_timer, clock=self.steady)
        self.get_logger().info(
            f'{self.robot.name}: gait {gait.gait_id} from {path}, {self.mode} clock, '
            + (f'answering sensor_batch with {self.batch_frames} frame(s)'
               if self.answers_batches else 'own 8 ms timer'))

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
        not_before = time_to_ns(msg.header.stamp)
        # the manager stamps a gait handoff_delay after the report it follows
        if not self._future.ok(not_before * 1e-9, 'gait_parameters',
                               extra=self.handoff.handoff_ns * 1e-9):
            self.rejected += 1
            return
        self.table = None
        dropped = self.handoff.dropped
        late = self.handoff.on_gait(gait, gait.gait_id, not_before)
        if self.handoff.dropped > dropped:
            self._warnings.warn(f'{self.handoff.dropped} gait(s) dropped unwalked: more than '
                                f'{self.handoff.max_pending} waited for their take-over stamps')
        if late is not None:
            self.get_logger().warning(
                f'gait {gait.gait_id} arrived {late:.3f} s of sim time after its take-over '
                f'stamp: this switch is not reproducible')
        self._first_targets = None
        self.wait_gait = False
        self.get_logger().info(f'gait {gait.gait_id} takes over at the first step start '
                               f'from {not_before * 1e-9:.3f} s')
        self._release_hold()

    def _on_report(self, msg: FitnessReport) -> None:
        """The current gait's report: the next gait takes over handoff_delay later."""
        if not self._future.ok(time_to_ns(msg.header.stamp) * 1e-9, 'fitness report'):
            return
        self.handoff.on_report(msg.gait_id, time_to_ns(msg.header.stamp))
        self._release_hold()

    def _on_progress(self, msg: FitnessProgress) -> None:
        """The assessor's frontier, with its newest report (the report may come second)."""
        if not (self._future.ok(time_to_ns(msg.header.stamp) * 1e-9, 'fitness/progress')
                and self._future.ok(time_to_ns(msg.last_report_stamp) * 1e-9,
                                    'fitness/progress report')):
            return
        if msg.last_report_gait_id:
            self.handoff.on_report(msg.last_report_gait_id, time_to_ns(msg.last_report_stamp))
        if self.handoff.on_progress(time_to_ns(msg.header.stamp)):
            self.get_logger().info('fitness/progress again: waiting for the assessor again')
        self._release_hold()

    def _release_hold(self) -> None:
        frame_ns = self.handoff.release()
        if frame_ns is not None:
            self._answer(frame_ns)

    def _check_hold(self) -> None:
        h = self.handoff
        settled = h.settled_ns
        given_up = h.check_timeout(self.steady.now().nanoseconds * 1e-9)
        if given_up == 'gait':
            self.get_logger().warning(f'no next gait {h.hold_timeout} s after the report of '
                                      f'{h.latest_id}: walking on with it')
        elif given_up == 'progress':
            self.get_logger().warning(
                f'no fitness/progress past {(settled or 0) * 1e-9:.3f} s for '
                f'{h.hold_timeout} s: walking on without waiting for the assessor')
        if given_up is not None:
            self._release_hold()

    def _step(self, now_ns: int):
        """One frame of the engine: the gaits due take over, the request, the gait table."""
        for gait in self.handoff.due(now_ns):
            self.engine.set_gait(gait)              # takes over at the next step start
        if self.cmd_timeout > 0 and self.last_cmd_time is not None:
            age = (self.get_clock().now() - self.last_cmd_time).nanoseconds * 1e-9
            if age > self.cmd_timeout:
                self.engine.set_request(0.0, 0.0, 0.0)
        out = self.engine.step()
        if self.table is not None and out.step_start:
            self.engine.set_gait(self.table.gait_for(self.request))
        return out

    def _on_batch(self, msg: SensorBatch) -> None:
        """Lock-step (docs/design.md): a sensor batch ending at frame t is answered with the
        commands of t (or of the first frame after those already answered) up to frame
        t + (1 + lookahead) × batch_frames − 1."""
        if self.wait_gait or self.wait_cmd or (self.gate is not None and not self.gate.is_open):
            return
        try:
            stamps = batch_stamps_ns(msg)
            check_batch_stamps(stamps, 'sensor_batch')
        except InputMessageError as exc:
            self._warnings.warn(f'ignored a sensor batch: {exc}')
            return
        if not self._future.ok(stamps[-1] * 1e-9, 'sensor_batch'):
            return
        if self.answered_ns - stamps[-1] > ROBOT_RESTART_NS and self._last_targets is not None:
            self._answer_restarted_robot()
            return
        self.horizon_ns = stamps[-1] + (self.horizon - 1) * FRAME_NS
        self._answer(stamps[-1])

    def _answer_restarted_robot(self) -> None:
        """A robot whose frames lie far behind those answered: a new bridge process (its clock
        starts at 0). It gets one command, the last targets, for the frame after the newest
        answered, without stepping the gait: a bridge restarts its robot there on its first
        command, so the graph's sim time goes on from where it was (every frontier of the
        odometry, the assessor and the hold is there)."""
        self.cmd_pub.publish(self.out_msgs.command_batch(
            [self._last_targets], stamp=ns_to_stamp(self.answered_ns + FRAME_NS)))

    def _answer(self, first_ns: int) -> None:
        """Commands for frame ``first_ns`` (or the first frame after those already answered)
        and the frames after it, up to the newest batch's horizon (at least batch_frames), a
        hold or start_time; nothing if none is left (the bridge holds its command)."""
        if first_ns < self.start_ns:
            if first_ns > self.answered_ns:
                self._answer_before_start(first_ns)
            return
        last_ns = max(self.horizon_ns, first_ns + (self.batch_frames - 1) * FRAME_NS)
        if first_ns <= self.answered_ns:              # answered ahead: go on from there
            first_ns, last_ns = self.answered_ns + FRAME_NS, self.horizon_ns
        stamps, targets, outs = [], [], []
        for ns in range(first_ns, last_ns + 1, FRAME_NS):
            if not self.handoff.may_step(ns):
                if ns == first_ns:
                    self.handoff.hold_frame(ns, ns, self.steady.now().nanoseconds * 1e-9)
                break
            out = self._step(ns)
            stamps.append(ns_to_stamp(ns))
            targets.append(out.joint_targets)
            outs.append(out)
        if not outs:
            return
        self.answered_ns = first_ns + (len(outs) - 1) * FRAME_NS
        self._last_targets = targets[-1]
        self.cmd_pub.publish(self.out_msgs.command_batch(targets, stamp=stamps[0]))
        self.phase_pub.publish(self.out_msgs.phase_batch(outs, stamps))
        if self.frame_phase_pub is not None:
            for out, stamp in zip(outs, stamps):
                self.frame_phase_pub.publish(self.out_msgs.phase(out, stamp=stamp))

    def _answer_before_start(self, now_ns: int) -> None:
        """The first frame's targets, computed on a copy of the engine (its gait clock has not
        started) once per request and gait set: a new cmd_vel or gait computes them anew."""
        if self._first_targets is None:
            first = copy.deepcopy(self.engine)
            for not_before, gait in self.handoff.pending:
                if not_before <= self.start_ns:
                    first.set_gait(gait)
            self._first_targets = first.step().joint_targets
        self.handoff.last_frame_ns = now_ns
        self.answered_ns = now_ns
        self.cmd_pub.publish(self.out_msgs.command_batch([self._first_targets],
                                                         stamp=ns_to_stamp(now_ns)))

    def _on_timer(self) -> None:
        """Pace timer: a frame on the engine's own 8 ms timer."""
        now_ns = self.get_clock().now().nanoseconds
        stamp = float_to_stamp(now_ns * 1e-9)
        out = self._step(time_to_ns(stamp))
        self.cmd_pub.publish(self.out_msgs.command(out.joint_targets, stamp=stamp))
        self.phase_pub.publish(self.out_msgs.phase_batch([out], [stamp]))
        if self.frame_phase_pub is not None:
            self.frame_phase_pub.publish(self.out_msgs.phase(out, stamp=stamp))


def main(args=None) -> int:
    return run_node(WalkingEngineNode, args)


if __name__ == '__main__':
    sys.exit(main())
