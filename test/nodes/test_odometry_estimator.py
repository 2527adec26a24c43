"""The odometry_estimator node over real DDS: the core's step results out for a simulated stream in."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aibo_gait_ros.core.odometry.forearm import Forearms
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.pose import extrapolate
from aibo_gait_ros.core.odometry.steps import FRAME_GAP
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS

#: these tests feed the standard per-frame topics one message at a time
FRAMES = ['-p', 'input:=frames']
FIELDS = ('measured', 'measured_swing', 'measured_exact', 'measured_forearm', 'measured_rigid',
          'requested', 'executed')


@pytest.fixture(scope='module')
def trial():
    """3 s of the ERS-7 start gait walking forward on the simulator (noise on), no ROS."""
    from aibo_gait_ros.core.trial.walk import run_trial
    from aibo_gait_ros.core.paths import config_dir
    from aibo_gait_ros.core.schema import load_gait
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    return run_trial('ers7', gait, seconds=3.0, fitness_odometry=(), until_reported=0.0)


def _messages(trial, i, bad: str | None = None):
    """The three messages of frame i (joint_states possibly corrupted as ``bad`` says)."""
    from sensor_msgs.msg import JointState

    from aibo_gait_ros.conversions import float_to_stamp, phase_sample_to_msg
    from aibo_gait_ros.msg import FootContacts
    stamp = float_to_stamp(trial.stamps[i])
    js = JointState()
    js.header.stamp = stamp
    js.name = list(JOINT_NAMES)
    js.position = [float(v) for v in trial.joint_positions[i]]
    if bad == 'nan':
        js.position[JOINT_NAMES.index('lh_knee')] = math.nan
    elif bad == 'short':
        js.position = js.position[:-1]
    elif bad == 'unknown':
        js.name = [n.replace('rh_', 'rr_') for n in js.name]
    elif bad == 'no_front':       # a robot or bag whose joint_states has the hind legs only
        hind = [k for k, n in enumerate(js.name) if n[:2] in ('lh', 'rh')]
        js.name = [js.name[k] for k in hind]
        js.position = [js.position[k] for k in hind]
    elif bad == 'truncated':      # a garbage packet: the frame's CDR bytes cut in the names
        from rclpy.serialization import serialize_message
        js = serialize_message(js)[:60]
    fc = FootContacts()
    fc.header.stamp = stamp
    fc.names = list(LEGS)
    fc.contact = [bool(c) for c in trial.paw_contacts[i]]
    return js, fc, phase_sample_to_msg(trial.phases[i])


def _core_steps(trial, skip_positions=(), config=None, no_front=()):
    """What the core computes on the same frames (positions of ``skip_positions`` frames lost,
    the front legs' angles of ``no_front`` frames)."""
    kin = LegKinematics(trial.robot)
    feet, forearms = HindFeet(kin.forward), Forearms(kin)
    est = OdometryEstimator(config, forearms)
    ups = []
    for i in range(len(trial.stamps)):
        t = trial.stamps[i]
        if i not in skip_positions:
            q = trial.joint_positions[i]
            front = None if i in no_front else forearms.angles(q)
            ups += est.add_positions(t, *feet.positions(q), front)
        ups += est.add_contacts(t, trial.paw_contacts[i, 2], trial.paw_contacts[i, 3])
        ups += est.add_phase(trial.phases[i])
    return ups, est


class _Harness:
    def __init__(self, ros):
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState
        from rclpy.qos import QoSProfile

        from aibo_gait_ros.msg import FootContacts, StepOdometry, StepPhase
        self.ros = ros
        n = ros.node('odometry_test_driver')
        deep = QoSProfile(depth=2000)
        self.pubs = [n.create_publisher(JointState, 'joint_states', deep),
                     n.create_publisher(FootContacts, 'foot_contacts', deep),
                     n.create_publisher(StepPhase, 'step_phase', deep)]
        self.steps: list = []
        self.odom: list = []
        self.sub = n.create_subscription(StepOdometry, 'step_odometry', self.steps.append, deep)
        n.create_subscription(Odometry, 'odom', self.odom.append, deep)

    def wait_connected(self, proc):
        ok = self.ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in self.pubs)
                                 and self.sub.get_publisher_count() > 0, 20.0)
        assert ok, proc.output()

    def play_and_compare(self, trial, expected, proc) -> None:
        """Play the whole trial (the last joint_states last) and check that the node
        published exactly the core's steps ``expected``."""
        self.play(trial, hold_last_joint=True)
        assert self.ros.spin_until(lambda: len(self.steps) >= len(expected), 15.0), proc.output()
        self.ros.spin_for(0.3)
        assert len(self.steps) == len(expected)
        for msg, u in zip(self.steps, expected):
            _assert_same(msg, u.step)

    def play(self, trial, bad: dict[int, str] | None = None, hold_last_joint: bool = False):
        bad = bad or {}
        last = len(trial.stamps) - 1
        for i in range(len(trial.stamps)):
            js, fc, ph = _messages(trial, i, bad.get(i))
            if i == last and hold_last_joint:
                self.pubs[1].publish(fc)
                self.pubs[2].publish(ph)
                self.ros.spin_for(0.3)
                self.pubs[0].publish(js)
            else:
                for p, m in zip(self.pubs, (js, fc, ph)):
                    p.publish(m)
            # pace: 3 ms a frame, so the node (3 messages a frame) never falls 250 behind
            deadline = time.monotonic() + 0.003
            while time.monotonic() < deadline:
                self.ros.executor.spin_once(timeout_sec=0.001)


def _assert_same(msg, step):
    from aibo_gait_ros.conversions import msg_to_step_result, stamp_to_float
    got = msg_to_step_result(msg)
    assert (got.gait_id, got.step_index, got.reason, got.valid) == (
        step.gait_id, step.step_index, step.reason, step.valid)
    assert stamp_to_float(msg.header.stamp) == pytest.approx(step.end, abs=1e-9)
    assert got.duration == pytest.approx(step.duration, abs=1e-9)
    for f in FIELDS:
        np.testing.assert_allclose(getattr(got, f), getattr(step, f), rtol=1e-9, atol=1e-12,
                                   equal_nan=True, err_msg=f)
    np.testing.assert_allclose(got.contact_fraction, step.contact_fraction, rtol=1e-9,
                               equal_nan=True)


def test_node_publishes_the_cores_steps_and_odom(ros, start_node, trial, tmp_path):
    """A simulated stream in over DDS: every StepOdometry equals the core's step; odom is
    REP-105; ``step_log`` holds every published step, read back equal to the core's."""
    log = tmp_path / 'steps.jsonl'
    proc = start_node('odometry_estimator', ros_args=[*FRAMES, '-p', 'robot:=ers7',
                                                      '-p', f'step_log:={log}'])
    h = _Harness(ros)
    h.wait_connected(proc)
    expected, est = _core_steps(trial)
    assert len(expected) >= 4
    h.play_and_compare(trial, expected, proc)
    # odom: frames and covariance layout, and the last one is the core's pose dead-reckoned
    # from the last step to the last frame (published after every input was processed)
    assert ros.spin_until(lambda: h.odom and h.odom[-1].header.stamp.sec * 1e9 +
                          h.odom[-1].header.stamp.nanosec == round(trial.stamps[-1] * 1e9),
                          5.0)
    o = h.odom[-1]
    assert (o.header.frame_id, o.child_frame_id) == ('odom', 'base_link')
    pose = extrapolate(est.state, trial.stamps[-1])
    yaw = 2.0 * math.atan2(o.pose.pose.orientation.z, o.pose.pose.orientation.w)
    np.testing.assert_allclose([o.pose.pose.position.x, o.pose.pose.position.y, yaw], pose,
                               atol=1e-9)
    np.testing.assert_allclose([o.twist.twist.linear.x, o.twist.twist.linear.y,
                                o.twist.twist.angular.z], est.state.twist, atol=1e-12)
    cov = np.array(o.pose.covariance).reshape(6, 6)
    np.testing.assert_allclose(cov, est.state.pose_covariance_6x6(), atol=1e-15)
    assert cov[2, 2] == 1e6 and cov[0, 0] > 0     # planar: z unobserved; x grew with distance
    assert proc.alive()
    # the log is flushed per step: complete while the node still runs
    from aibo_gait_ros.core.odometry.step_log import read_step_log
    logged, problems = read_step_log(log)
    assert problems == [] and len(logged) == len(expected)
    for got, u in zip(logged, expected):
        assert (got.gait_id, got.step_index, got.reason, got.valid) == (
            u.step.gait_id, u.step.step_index, u.step.reason, u.step.valid)
        for f in FIELDS + ('contact_fraction',):
            np.testing.assert_allclose(getattr(got, f), getattr(u.step, f), rtol=1e-12,
                                       equal_nan=True, err_msg=f)


def test_bad_frames_are_logged_skipped_and_mark_their_steps(ros, start_node, trial):
    """NaN, short, misnamed and truncated (garbage bytes) joint_states: logged with a reason,
    skipped, their steps frame_gap."""
    proc = start_node('odometry_estimator', ros_args=FRAMES)
    h = _Harness(ros)
    h.wait_connected(proc)
    bad = {40: 'truncated', 100: 'nan', 180: 'short', 260: 'unknown'}
    expected, _ = _core_steps(trial, skip_positions=set(bad))
    h.play(trial, bad=bad)
    assert ros.spin_until(lambda: len(h.steps) >= len(expected), 15.0), proc.output()
    assert len(h.steps) == len(expected)
    for msg, u in zip(h.steps, expected):
        _assert_same(msg, u.step)
    gaps = [u.step for u in expected if u.step.reason_code == FRAME_GAP]
    assert len(gaps) == 4     # one per corrupted frame: they lie in four different steps
    out = proc.output()
    assert 'joint_states: skipped a message: JointState.name: a string of' in out
    assert 'lh_knee is not finite' in out
    assert '12 names but 11 positions' in out
    assert 'rh_rotator, rh_abductor, rh_knee missing' in out and 'rr_' in out
    assert proc.alive()


def test_frames_without_the_front_legs_still_measure_the_hind_feet(ros, start_node, trial):
    """joint_states with the hind joints only (frames 90–94): the frames count for the hind
    feet, their step's measured_forearm is NaN with a warning, every step equals the core's.
    The forearms need the hind legs' switches: legs [lf, rf] with forearm on is refused."""
    proc = start_node('odometry_estimator', ros_args=FRAMES)
    h = _Harness(ros)
    h.wait_connected(proc)
    holes = set(range(90, 95))
    expected, _ = _core_steps(trial, no_front=holes)
    h.play(trial, bad={i: 'no_front' for i in holes})
    assert ros.spin_until(lambda: len(h.steps) >= len(expected), 15.0), proc.output()
    assert len(h.steps) == len(expected)
    for msg, u in zip(h.steps, expected):
        _assert_same(msg, u.step)
    assert [bool(np.isnan(u.step.measured_forearm[0])) for u in expected].count(True) == 1
    assert all(u.step.valid or u.step.reason_code != FRAME_GAP for u in expected)
    assert 'measured_forearm NaN' in proc.output() and 'lf_rotator' in proc.output()
    # that step is valid for the hind feet, but the default odom_source (rigid) measured
    # nothing in it: odom fell back to the executed request, and the log says so
    holed = next(u for u in expected if np.isnan(u.step.measured_forearm[0]))
    assert holed.step.valid and holed.odom.source == 'forward'
    assert (f'odom_source rigid measured nothing in step {holed.step.step_index}'
            in proc.output()), proc.output()
    bad = start_node('odometry_estimator', ros_args=[*FRAMES, '-p', 'legs:=[lf, rf]'],
                     name='front_legs')
    bad.proc.wait(30.0)
    assert bad.proc.returncode not in (0, None)
    assert 'legs must be [lh, rh]' in bad.output(), bad.output()
    hind = start_node('odometry_estimator', ros_args=[*FRAMES, '-p', 'forearm:=false'],
                      name='hind_only')
    hind.proc.wait(30.0)
    assert hind.proc.returncode == 2
    assert 'odom_source rigid needs forearm true' in hind.output(), hind.output()


def test_calibration_file_scales_odom_like_the_core(ros, start_node, trial, tmp_path):
    """``calibration_file``: the node's odom equals the core's with the same calibration
    (the rigid choice, gains 0.9 / 1.2 / 1.1, cross term y from x 0.07, executed heading,
    step noise); the step results stay raw."""
    from aibo_gait_ros.core.odometry.calibration import OdometryCalibration, save_calibration
    cal = OdometryCalibration(robot='ers7', gait='ers7_initial', heading_source='executed',
                              odom_source='rigid', scale=(0.9, 1.2, 1.1),
                              cross=(0.0, 0.07, 0.0), twist_variance=(1e-4, 2e-4, 3e-3))
    path = save_calibration(cal, tmp_path / 'cal.yaml')
    proc = start_node('odometry_estimator', ros_args=[*FRAMES, '-p', f'calibration_file:={path}'])
    assert proc.wait_for_output('calibration'), proc.output()
    h = _Harness(ros)
    h.wait_connected(proc)
    expected, est = _core_steps(trial, config=cal.apply())
    plain, plain_est = _core_steps(trial)
    h.play(trial, hold_last_joint=True)
    assert ros.spin_until(lambda: len(h.steps) >= len(expected), 15.0), proc.output()
    for msg, u in zip(h.steps, plain):
        _assert_same(msg, u.step)
    assert ros.spin_until(lambda: h.odom and h.odom[-1].header.stamp.sec * 1e9 +
                          h.odom[-1].header.stamp.nanosec == round(trial.stamps[-1] * 1e9),
                          5.0)
    o = h.odom[-1]
    np.testing.assert_allclose([o.twist.twist.linear.x, o.twist.twist.linear.y,
                                o.twist.twist.angular.z], est.state.twist, atol=1e-12)
    # the calibration made a difference: the rigid fit's x × 0.9, y × 1.2 + 0.07 x, heading
    # from the executed request (0)
    last = expected[-1].step
    assert last.valid and np.isfinite(last.measured_rigid).all(), last
    rx, ry = last.measured_rigid[:2]
    assert est.state.twist[0] == pytest.approx(0.9 * rx, rel=1e-9)
    assert est.state.twist[1] == pytest.approx(1.2 * ry + 0.07 * rx, rel=1e-9)
    assert est.state.twist[2] == 0.0 and plain_est.state.twist[2] != 0.0
    tcov = np.array(o.twist.covariance).reshape(6, 6)
    assert tcov[0, 0] == pytest.approx(1e-4) and tcov[5, 5] == pytest.approx(3e-3)


def test_an_unwritable_step_log_exits_with_a_one_line_reason(start_node, tmp_path):
    proc = start_node('odometry_estimator',
                      ros_args=[*FRAMES, '-p', f'step_log:={tmp_path / "no" / "such" / "dir.jsonl"}'])
    proc.proc.wait(30.0)
    assert proc.proc.returncode not in (0, None)
    assert 'step_log' in proc.output() and 'No such file' in proc.output(), proc.output()


def test_a_bad_calibration_file_exits_with_a_one_line_reason(start_node, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('scale: {x: 1.0, y: 0.0, theta: 1.0}\n')
    proc = start_node('odometry_estimator', ros_args=[*FRAMES, '-p', f'calibration_file:={bad}'])
    proc.proc.wait(30.0)
    assert proc.proc.returncode not in (0, None)
    assert 'scale must be three positive numbers' in proc.output(), proc.output()


def test_far_future_stamps_are_rejected_and_move_no_frontier(ros, start_node, trial):
    """One joint_states, foot_contacts and step_phase stamped 2e9 s (past the node clock, the
    system clock here, by far more than stamp_horizon) before the real stream: each is
    rejected with a warning, and the real frames give the core's steps (before the horizon
    the forged stamps became the frontiers and every later step was a frame_gap)."""
    from aibo_gait_ros.conversions import float_to_stamp
    proc = start_node('odometry_estimator', ros_args=FRAMES)
    h = _Harness(ros)
    h.wait_connected(proc)
    forged = _messages(trial, 0)
    for m in forged:
        m.header.stamp = float_to_stamp(2e9)
    for p, m in zip(h.pubs, forged):
        p.publish(m)
    ros.spin_for(0.3)
    expected, _ = _core_steps(trial)
    h.play_and_compare(trial, expected, proc)
    out = proc.output()
    for topic in ('joint_states', 'foot_contacts', 'step_phase'):
        assert f'rejected {topic} stamped 2000000000.000 s' in out, out
    assert proc.alive()
