"""The sensor_bridge node (sim backend) over real DDS: lock-step, bad commands, pause calls."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool
from nav_msgs.msg import Odometry

from aibo_gait_ros.conversions import time_to_ns
from aibo_gait_ros.core.robot.config import JOINT_NAMES, load_robot
from aibo_gait_ros.core.sim import standing_pose

NS_PER_FRAME = 8_000_000     # docs/design.md: one frame every 8 ms of sim time


class Answerer:
    """A test node that answers each joint_states frame with a command of the same stamp."""

    def __init__(self, ros, pose: np.ndarray):
        self.node = ros.node('answerer')
        self.pose = pose
        self.frames: list[JointState] = []
        self.clock: list[int] = []
        self.answer = True
        self.override = None          # callable(frame_index) -> JointState | None
        self.pub = self.node.create_publisher(JointState, 'joint_commands', 10)
        self.node.create_subscription(JointState, 'joint_states', self._on_frame, 50)
        self.node.create_subscription(Clock, 'clock', lambda m: self.clock.append(time_to_ns(m.clock)), 50)

    def _on_frame(self, msg: JointState) -> None:
        self.frames.append(msg)
        if not self.answer:
            return
        cmd = self.override(len(self.frames)) if self.override else None
        if cmd is None:
            cmd = JointState(name=list(JOINT_NAMES), position=[float(v) for v in self.pose])
        cmd.header.stamp = msg.header.stamp
        self.pub.publish(cmd)


def test_accelerated_lockstep_frames_8ms_apart(ros, start_node):
    """Frames come 8 ms of sim time apart, with the clock, and only as fast as answered."""
    robot = load_robot('ers7')
    bridge = start_node('sensor_bridge', ros_args=['-p', 'field_protocol:=false',
                                                   '-p', 'lockstep_timeout:=3.0',
                                                   '-p', 'publish_frames:=true'])
    a = Answerer(ros, standing_pose(robot))
    # The bridge's first frame may be published before we subscribed: then it waits for
    # the 3 s timeout once, and from then on runs in lock-step with our answers.
    assert ros.spin_until(lambda: len(a.frames) >= 150, 30.0), bridge.output()
    stamps = [time_to_ns(f.header.stamp) for f in a.frames[-120:]]
    assert all(b - s == NS_PER_FRAME for s, b in zip(stamps, stamps[1:])), stamps[:10]
    assert set(stamps[:-1]) <= set(a.clock)            # every frame's time was on `clock`
    # Stop answering: sim time is frozen (nothing for 1 s, well under the 3 s timeout).
    a.answer = False
    ros.spin_for(0.3)
    n = len(a.frames)
    ros.spin_for(1.0)
    assert len(a.frames) == n
    a.answer = True
    a.pub.publish(JointState(name=list(JOINT_NAMES), position=[float(v) for v in a.pose],
                             header=a.frames[-1].header))
    assert ros.spin_until(lambda: len(a.frames) >= n + 50, 20.0)


def test_bad_commands_rejected_last_valid_held(ros, start_node):
    """Unknown/missing names, NaN, unequal lengths, out-of-limit targets: rejected with the
    joint named, the last valid command held (the legs stay in the standing pose)."""
    robot = load_robot('ers7')
    pose = standing_pose(robot)
    bridge = start_node('sensor_bridge', ros_args=['-p', 'field_protocol:=false',
                                                   '-p', 'lockstep_timeout:=3.0',
                                                   '-p', 'noise:=false', '-p', 'publish_frames:=true'])
    a = Answerer(ros, pose)
    assert ros.spin_until(lambda: len(a.frames) >= 100, 30.0), bridge.output()
    far = pose + 0.4                                   # where a wrongly accepted command leads
    names = list(JOINT_NAMES)
    knee = names.index('lf_knee')
    bad = [
        JointState(name=names[:-1] + ['lf_tail'], position=list(far)),     # unknown name
        JointState(name=names[:-1], position=list(far[:-1])),              # missing joint
        JointState(name=names, position=list(far[:-1])),                   # unequal lengths
        JointState(name=names, position=[math.nan] + list(far[1:])),       # NaN
        JointState(name=names, position=[v if i != knee else 3.0           # beyond the limit
                                         for i, v in enumerate(far)]),
    ]
    start = len(a.frames)
    a.override = lambda i: bad[(i - start) % len(bad)]
    assert ros.spin_until(lambda: len(a.frames) >= start + 150, 30.0), bridge.output()
    measured = np.array(a.frames[-1].position)
    np.testing.assert_allclose(measured, pose, atol=0.05)   # held, not moved towards `far`
    bridge.stop()
    log = bridge.output()
    for reason in ("unknown joint 'lf_tail'", "missing joint 'rh_knee'", '12 names but 11 values',
                   "joint 'lf_rotator' is not finite", "joint 'lf_knee' target 3 rad"):
        assert reason in log, reason


def test_clock_and_back_switch_periods(ros, start_node):
    """clock_period 0.04 s: `clock` every 5th frame, each at a frame's stamp; back_switch_period
    1 s: the unchanged switch about once a second of sim time (learn-graph settings, on the
    EventsExecutor)."""
    robot = load_robot('ers7')
    bridge = start_node('sensor_bridge', ros_args=[
        '-p', 'field_protocol:=false', '-p', 'lockstep_timeout:=3.0', '-p', 'clock_period:=0.04',
        '-p', 'back_switch_period:=1.0', '-p', 'executor:=events', '-p', 'publish_frames:=true'])
    a = Answerer(ros, standing_pose(robot))
    switch: list[bool] = []
    a.node.create_subscription(Bool, 'back_switch', lambda m: switch.append(m.data), 100)
    assert ros.spin_until(lambda: len(a.frames) >= 400, 40.0), bridge.output()
    a.answer = False                 # sim time stops: the last frames' messages arrive
    ros.spin_for(0.5)
    # from the restart on the first command (sim time 10 s): before it the bridge ran free
    frames = {time_to_ns(f.header.stamp) for f in a.frames} & set(range(10 * 10**9, 10**12, NS_PER_FRAME))
    clock = [c for c in a.clock if min(frames) <= c <= max(frames)]
    assert set(clock) <= frames
    assert all(b - c == 5 * NS_PER_FRAME for c, b in zip(clock, clock[1:])), clock[:10]
    seconds = (max(frames) - min(frames)) * 1e-9
    assert 1 <= len(switch) <= seconds + 2 and not any(switch), (len(switch), seconds)


LEARN_GRAPH_ARGS = {   # what graph.build_graph sets in accelerated mode (beyond the defaults)
    'sensor_bridge': ['-p', 'executor:=events', '-p', 'clock_period:=0.04',
                      '-p', 'back_switch_period:=1.0'],
    'walking_engine': ['-p', 'executor:=events'],
    'motion_requester': ['-p', 'executor:=events'],
}


@pytest.mark.parametrize('settings', ['defaults', 'learn_graph'])
def test_field_end_presses_switch_and_calls_pause(ros, start_node, settings):
    """At the field end the robot is picked up, turned ~180° and set down; the bridge calls
    fitness_assessor/pause with true, then false (with the nodes' defaults, and with the learn
    graph's EventsExecutor, clock and back-switch periods)."""
    extra = LEARN_GRAPH_ARGS if settings == 'learn_graph' else {}
    start_node('sensor_bridge', ros_args=['-p', 'start_pose:=[1.55, 0.0, 0.0]', '-p', 'seed:=3',
                                          '-p', 'publish_frames:=true',
                                          *extra.get('sensor_bridge', [])])
    start_node('walking_engine', ros_args=extra.get('walking_engine', []))
    node = ros.node('field_watch')
    calls: list[bool] = []
    switch: list[bool] = []
    yaw: list[float] = []

    def on_pause(req, resp):
        calls.append(req.data)
        resp.success = True
        return resp

    node.create_service(SetBool, 'fitness_assessor/pause', on_pause)
    node.create_subscription(Bool, 'back_switch', lambda m: switch.append(m.data), 100)

    def on_truth(m: Odometry) -> None:
        q = m.pose.pose.orientation
        yaw.append(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)))

    node.create_subscription(Odometry, 'ground_truth/odom', on_truth, 100)
    # the watch's readers matched (a message of each arrived) before anything asks the robot
    # to walk: the bridge starts 0.55 m before the field end, and on a fast accelerated clock
    # the press came before late-matched readers saw a single frame
    assert ros.spin_until(lambda: switch and yaw, 30.0), (len(switch), len(yaw))
    start_node('motion_requester', ros_args=['-p', 'use_sim_time:=true',
                                             *extra.get('motion_requester', [])])
    assert ros.spin_until(lambda: calls[-2:] == [True, False], 90.0), calls
    ros.spin_for(0.5)            # the last frames' messages
    edges = [v for i, v in enumerate(switch) if i == 0 or v != switch[i - 1]]
    assert edges[-2:] == [True, False], edges
    turned = abs(math.remainder(yaw[-1] - yaw[0], 2 * math.pi))
    assert turned > math.radians(150), math.degrees(turned)


def test_an_unanswered_pause_call_is_made_again(ros, start_node):
    """The assessor takes the first fitness_assessor/pause call and dies before it answers (a
    service that never responds, then gone); a new assessor comes up. After
    pause_call_timeout (0.5 s here) the bridge gives the lost call up and calls again: the new
    assessor gets the press, then the release, instead of the bridge waiting for good."""
    from rclpy.task import Future
    bridge = start_node('sensor_bridge', ros_args=[
        '-p', 'start_pose:=[1.55, 0.0, 0.0]', '-p', 'seed:=3', '-p', 'pause_call_timeout:=0.5'])
    start_node('walking_engine')
    lost: list[bool] = []
    calls: list[bool] = []
    never = Future()

    async def dying(req, resp):
        lost.append(req.data)
        await never                             # taken, never answered
        return resp

    def answer(req, resp):
        calls.append(req.data)
        resp.success = True
        return resp

    old = ros.node('dying_assessor')
    srv = old.create_service(SetBool, 'fitness_assessor/pause', dying)
    start_node('motion_requester', ros_args=['-p', 'use_sim_time:=true'])
    assert ros.spin_until(lambda: lost, 90.0), bridge.output()[-3000:]
    old.destroy_service(srv)                    # the assessor is gone, a new one comes up
    ros.node('restarted_assessor').create_service(SetBool, 'fitness_assessor/pause', answer)
    assert ros.spin_until(lambda: calls[-2:] == [True, False], 60.0), (lost, calls)
    assert lost == [True] and calls[0] is True  # the lost press made again
    assert 'fitness_assessor/pause(True) not answered in 0.5 s; calling again' in bridge.output()
    assert ros.spin_until(lambda: 'fitness_assessor/pause(False) done' in bridge.output(), 10.0)


def test_realtime_mode_streams_at_wall_clock_without_commands(ros, start_node):
    """clock_mode realtime: frames keep coming without any command (a real robot's stream),
    stamped with the node clock, and no `clock` is published."""
    bridge = start_node('sensor_bridge', ros_args=['-p', 'clock_mode:=realtime',
                                                   '-p', 'field_protocol:=false'])
    node = ros.node('rt_watch')
    frames: list[JointState] = []
    clock: list[Clock] = []
    node.create_subscription(JointState, 'joint_states', frames.append, 200)
    node.create_subscription(Clock, 'clock', clock.append, 10)
    assert ros.spin_until(lambda: len(frames) >= 5, 20.0), bridge.output()
    n0 = len(frames)
    ros.spin_for(1.0)
    # 125 Hz nominal on the steady clock; a loaded machine skips periods: only that it streams
    assert 20 <= len(frames) - n0 <= 250
    assert clock == []
    now = node.get_clock().now().nanoseconds
    assert abs(now - time_to_ns(frames[-1].header.stamp)) < 5e9       # wall-clock stamps, not sim time


def test_realtime_foreign_subscriber_receives_every_frame(ros, start_node):
    """Real-time mode, batch 4, the walking engine answering the bridge's batches: a plain
    rclpy node on the standard per-frame topics (joint_states, imu, foot_contacts) receives
    every frame that went out in the sensor batches, one message each, with the same stamps;
    the engine's commands reach the robot (it restarts in the commanded pose)."""
    from sensor_msgs.msg import Imu

    from aibo_gait_ros.conversions import batch_stamps_ns
    from aibo_gait_ros.msg import FootContacts, SensorBatch
    bridge = start_node('sensor_bridge', ros_args=['-p', 'clock_mode:=realtime',
                                                   '-p', 'field_protocol:=false'])
    engine = start_node('walking_engine', ros_args=['-p', 'clock_mode:=realtime'])
    node = ros.node('foreign_stack')
    got: dict[str, list[int]] = {'joint_states': [], 'imu': [], 'foot_contacts': []}
    batched: list[int] = []
    for topic, kind in (('joint_states', JointState), ('imu', Imu),
                        ('foot_contacts', FootContacts)):
        node.create_subscription(kind, topic, lambda m, t=topic: got[t].append(
            time_to_ns(m.header.stamp)), 1000)
    node.create_subscription(SensorBatch, 'sensor_batch',
                             lambda m: batched.extend(batch_stamps_ns(m)), 1000)
    assert ros.spin_until(lambda: 'first command: robot restarted' in bridge.output(),
                          30.0), bridge.output() + engine.output()
    # 2.5 s of frames stamped (this test's single-threaded executor may lag behind the
    # stream on a loaded machine: it waits for the messages, not for the clock)
    assert ros.spin_until(lambda: batched and batched[-1] - batched[0] >= 2_500_000_000,
                          60.0), bridge.output()
    # the frames of the batches from 1 s on (the first second: discovery of this node's
    # subscriptions), each of which must have come on every per-frame topic
    window = [s for s in batched if s >= batched[0] + 1_000_000_000]
    assert len(window) >= 50, len(window)    # 187 at 125 Hz; a loaded machine skips ticks
    assert ros.spin_until(lambda: all(window[-1] in v for v in got.values()), 30.0)
    for topic, stamps in got.items():
        seen = [s for s in stamps if window[0] <= s <= window[-1]]
        assert seen == window, topic
    assert bridge.alive() and engine.alive()


class BatchAnswerer:
    """A test node speaking the batched protocol: answers each sensor_batch ending at frame t
    with a joint_command_batch of ``points`` commands for t, t + 8 ms, ..."""

    def __init__(self, ros, pose: np.ndarray, points: int = 4):
        from trajectory_msgs.msg import JointTrajectory

        from aibo_gait_ros.msg import SensorBatch
        self.node = ros.node('batch_answerer')
        self.pose, self.points = pose, points
        self.batches: list = []
        self.override = None          # callable(batch_index, JointTrajectory) -> JointTrajectory
        self.pub = self.node.create_publisher(JointTrajectory, 'joint_command_batch', 10)
        self.node.create_subscription(SensorBatch, 'sensor_batch', self._on_batch, 50)
        self.frames: list = []
        self.node.create_subscription(JointState, 'joint_states', self.frames.append, 50)

    def _on_batch(self, msg) -> None:
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        self.batches.append(msg)
        cmd = JointTrajectory(joint_names=list(JOINT_NAMES))
        cmd.header.stamp = msg.stamps[-1]
        for k in range(self.points):
            pt = JointTrajectoryPoint(positions=[float(v) for v in self.pose])
            pt.time_from_start.nanosec = k * NS_PER_FRAME
            cmd.points.append(pt)
        if self.override is not None:
            cmd = self.override(len(self.batches), cmd)
        self.pub.publish(cmd)


def test_batched_lockstep_frames_in_batches_of_four(ros, start_node):
    """batch_frames 4 (the default): each sensor_batch holds 4 frames 8 ms apart, batch after
    batch without a gap, answered by 4-point command batches; in accelerated mode the per-frame
    topics are off by default (publish_frames), and every frame's stamp is on `clock`."""
    robot = load_robot('ers7')
    bridge = start_node('sensor_bridge', ros_args=['-p', 'field_protocol:=false',
                                                   '-p', 'lockstep_timeout:=3.0'])
    a = BatchAnswerer(ros, standing_pose(robot))
    clock: list[int] = []
    a.node.create_subscription(Clock, 'clock', lambda m: clock.append(time_to_ns(m.clock)), 500)
    assert ros.spin_until(lambda: len(a.batches) >= 60, 30.0), bridge.output()
    late = a.batches[-40:]
    assert all(len(b.stamps) == 4 for b in late)
    stamps = [time_to_ns(s) for b in late for s in b.stamps]
    assert all(y - x == NS_PER_FRAME for x, y in zip(stamps, stamps[1:])), stamps[:12]
    assert all(len(b.positions) == 48 and len(b.accelerations) == 12 for b in late)
    assert a.frames == []                               # no per-frame joint_states
    ros.spin_for(0.3)
    assert set(stamps) <= set(clock)


def test_bad_command_batches_are_rejected_and_the_last_valid_command_held(ros, start_node):
    """A batch with a point of 11 positions, NaN targets, points not one frame apart, or
    unknown joint names is rejected with a log line naming the problem; the frame it answered
    steps with the last valid command (the legs stay where they were), and valid batches after
    it run as before."""
    robot = load_robot('ers7')
    pose = standing_pose(robot)
    bridge = start_node('sensor_bridge', ros_args=['-p', 'field_protocol:=false', '-p',
                                                   'lockstep_timeout:=3.0', '-p', 'noise:=false'])
    a = BatchAnswerer(ros, pose)
    assert ros.spin_until(lambda: len(a.batches) >= 30, 30.0), bridge.output()
    far = [float(v) + 0.4 for v in pose]

    def spoil(i, cmd):
        kind = i % 4
        if kind == 0:
            cmd.points[1].positions = far[:-1]
        elif kind == 1:
            cmd.points[2].positions = [math.nan] + far[1:]
        elif kind == 2:
            cmd.points[3].time_from_start.nanosec = 2 * NS_PER_FRAME
        else:
            cmd.joint_names = list(JOINT_NAMES[:-1]) + ['lf_tail']
        return cmd
    start = len(a.batches)
    a.override = spoil
    assert ros.spin_until(lambda: len(a.batches) >= start + 40, 30.0), bridge.output()
    last = a.batches[-1]
    np.testing.assert_allclose(np.array(last.positions[-12:]), pose, atol=0.05)
    a.override = None
    n = len(a.batches)
    assert ros.spin_until(lambda: len(a.batches) >= n + 10, 30.0)
    assert all(len(b.stamps) == 4 for b in a.batches[-5:])      # valid batches: 4 frames again
    bridge.stop()
    log = bridge.output()
    for reason in ('point 1 has 11 positions', 'point 2 has a non-finite target',
                   'point 3 at 16000000 ns, not 24000000 ns', "'lf_tail'"):
        assert reason in log, reason


def test_a_command_stamped_far_ahead_is_rejected(ros, start_node):
    """A command batch for a frame 2e9 s ahead of the robot's newest frame (more than
    stamp_horizon) is rejected with a warning instead of waiting in the command queue; the
    lock-step goes on with the valid answers."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from aibo_gait_ros.conversions import float_to_stamp
    robot = load_robot('ers7')
    pose = standing_pose(robot)
    bridge = start_node('sensor_bridge', ros_args=['-p', 'field_protocol:=false', '-p',
                                                   'lockstep_timeout:=3.0'])
    a = BatchAnswerer(ros, pose)
    assert ros.spin_until(lambda: len(a.batches) >= 20, 30.0), bridge.output()
    forged = JointTrajectory(joint_names=list(JOINT_NAMES))
    forged.header.stamp = float_to_stamp(2e9)
    forged.points.append(JointTrajectoryPoint(positions=[float(v) for v in pose]))
    a.pub.publish(forged)
    n = len(a.batches)
    assert ros.spin_until(lambda: len(a.batches) >= n + 20, 30.0), bridge.output()
    assert 'rejected a command stamped 2000000000.000 s' in bridge.output()
