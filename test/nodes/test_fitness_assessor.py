"""The fitness_assessor node over real DDS, fed scripted step_phase / step_odometry / imu streams."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aibo_gait_ros.core.fitness.assessor import FitnessAssessor
from aibo_gait_ros.core.fitness.config import FitnessConfig, fitness_odometry_for

#: the node's defaults: robot ers7, whose fitness odometry is swing_forearm
DEFAULT = FitnessConfig(fitness_odometry=fitness_odometry_for('ers7'))
from aibo_gait_ros.core.odometry.steps import PhaseSample, StepResult

#: these tests feed the standard per-frame topics one message at a time
FRAMES = ['-p', 'input:=frames']
DT = 0.008
STEP = 60            # frames a step (0.48 s)
REQ = np.array([0.3, 0.0, 0.0])


def stream(seconds: float, *, gait='g1', t0_frame=0, slow=(None, None), fall_at=None,
           result_delay=2):
    """Synthetic lock-step events, in publication order: ('phase'|'imu'|'step', object).

    A step of 60 frames; its result is sent ``result_delay`` frames after it ends (2: the
    estimator's look-ahead). Measured speed differs per step (0.2 + 0.01·(k mod 5) m/s), the IMU shakes
    with a known pattern; ``slow`` = (t_from, t_to) asks (0, 0, 0) there (too slow);
    ``fall_at`` turns gravity onto body +y from that time (the robot on its side).
    """
    ev = []
    n = int(round(seconds / DT))
    pending = []
    for i in range(t0_frame, t0_frame + n):
        t = round(i * DT, 9)
        k, within = divmod(i, STEP)
        req = REQ if not (slow[0] is not None and slow[0] - 1e-9 <= t < slow[1] - 1e-9) else \
            np.zeros(3)
        ev.append(('phase', PhaseSample(t, gait, k, within / STEP, within == 0, req, req * 0.9)))
        g = np.array([0.0, 9.81, 0.0]) if fall_at is not None and t >= fall_at else \
            np.array([0.0, 0.0, 9.81])
        ev.append(('imu', (t, g + np.array([0.5 * math.sin(0.7 * i), 0.3 * math.cos(1.3 * i),
                                            0.4 * math.sin(0.2 * i)]))))
        if within == 0 and i > 0:
            start = round((i - STEP) * DT, 9)
            m = np.array([0.2 + 0.01 * ((k - 1) % 5), 0.01, 0.02])
            pending.append((i + result_delay, StepResult(gait, k - 1, start, t, t - start, True, '', m * 1.1,
                                              m, m * 1.05, REQ.copy(), REQ * 0.9,
                                              np.array([0.5, 0.5]),
                                              np.array([m[0] * 1.2, -m[1], math.nan]))))
        while pending and pending[0][0] <= i:
            ev.append(('step', pending.pop(0)[1]))
    return ev


def core(events_and_pauses, config: FitnessConfig | None = None):
    """The core assessor's results for the same events (``None`` items are no-ops)."""
    a = FitnessAssessor(config or DEFAULT)
    out = []
    for item in events_and_pauses:
        kind, obj = item
        if kind == 'phase':
            out += a.on_phase(obj)
        elif kind == 'imu':
            out += a.on_imu(*obj)
        elif kind == 'step':
            out += a.on_step(obj)
        elif kind == 'pause':
            out += a.pause(*obj) if isinstance(obj, tuple) else a.pause(obj)
    return out


class Driver:
    def __init__(self, ros):
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import Imu
        from std_srvs.srv import SetBool

        from aibo_gait_ros.msg import BackSwitchEdge, FitnessReport, StepOdometry, StepPhase
        self.ros = ros
        n = ros.node('fitness_test_driver')
        deep = QoSProfile(depth=2000)
        self.pub = {'phase': n.create_publisher(StepPhase, 'step_phase', deep),
                    'imu': n.create_publisher(Imu, 'imu', deep),
                    'step': n.create_publisher(StepOdometry, 'step_odometry', deep),
                    'edge': n.create_publisher(BackSwitchEdge, 'back_switch/edge', deep)}
        self.calls: list = []
        self.reports: list = []
        self.arrival: list[float] = []
        self.sub = n.create_subscription(FitnessReport, 'fitness', self._got, 50)
        self.pause_client = n.create_client(SetBool, 'fitness_assessor/pause')

    def _got(self, msg):
        self.reports.append(msg)
        self.arrival.append(time.monotonic())

    def connect(self, proc):
        ok = self.ros.spin_until(lambda: all(p.get_subscription_count() > 0
                                             for p in self.pub.values())
                                 and self.sub.get_publisher_count() > 0
                                 and self.pause_client.service_is_ready(), 20.0)
        assert ok, proc.output()

    def play(self, events):
        from sensor_msgs.msg import Imu

        from aibo_gait_ros.conversions import (float_to_stamp, phase_sample_to_msg,
                                               step_result_to_msg)
        from aibo_gait_ros.msg import BackSwitchEdge
        from std_srvs.srv import SetBool
        frames = 0
        for kind, obj in events:
            if kind == 'pause':
                self.pause(obj)
                continue
            if kind == 'call':       # as the bridge does: asynchronous, answered later
                self.calls.append(self.pause_client.call_async(SetBool.Request(data=obj)))
                continue
            if kind == 'answer':     # the bridge holds sim time until the call is answered
                assert self.ros.spin_until(lambda: all(f.done() for f in self.calls), 10.0)
                assert all(f.result().success for f in self.calls)
                continue
            if kind == 'phase':
                msg = phase_sample_to_msg(obj)
                frames += 1
            elif kind == 'step':
                msg = step_result_to_msg(obj)
            elif kind == 'edge':     # (pressed, stamp) on back_switch/edge
                msg = BackSwitchEdge(pressed=obj[0])
                msg.header.stamp = float_to_stamp(obj[1])
            else:
                msg = Imu()
                msg.header.stamp = float_to_stamp(obj[0])
                a = obj[1]
                (msg.linear_acceleration.x, msg.linear_acceleration.y,
                 msg.linear_acceleration.z) = (float(a[0]), float(a[1]), float(a[2]))
            self.pub[kind].publish(msg)
            if kind == 'phase':      # pace: 2 ms a frame keeps the node's queues short
                deadline = time.monotonic() + 0.002
                while time.monotonic() < deadline:
                    self.ros.executor.spin_once(timeout_sec=0.001)

    def pause(self, data: bool):
        from std_srvs.srv import SetBool
        self.ros.spin_for(0.2)            # let the node take everything sent so far
        fut = self.pause_client.call_async(SetBool.Request(data=data))
        assert self.ros.spin_until(fut.done, 10.0)
        assert fut.result().success


def _same(msg, res):
    from aibo_gait_ros.conversions import stamp_to_float, twist_to_array
    assert (msg.gait_id, msg.status, msg.valid, msg.steps_assessed) == (
        res.gait_id, res.status, res.valid, res.steps_assessed)
    assert stamp_to_float(msg.header.stamp) == pytest.approx(res.stamp, abs=1e-9)
    for f in ('fitness', 'error', 'vibration', 'assessed_seconds'):
        np.testing.assert_allclose(getattr(msg, f), getattr(res, f), rtol=1e-12, equal_nan=True,
                                   err_msg=f)
    np.testing.assert_allclose(twist_to_array(msg.measured_mean), res.measured_mean, rtol=1e-12)


def test_report_matches_the_core(ros, start_node):
    """6 s of a walking individual: one report, field by field the core's (eqs. 13–15)."""
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev = stream(6.0)
    want = core(ev)
    assert len(want) == 1 and want[0].status == 'ok' and want[0].steps_assessed >= 4
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    ros.spin_for(0.3)
    assert len(d.reports) == 1
    _same(d.reports[0], want[0])


def test_robot_parameter_sets_the_fitness_odometry(ros, start_node):
    """``robot:=ers210``: the fitness odometry is the paper's swing (fitness_odometry_for), and
    the report is the core's with that choice, field by field — not the ERS-7 default
    swing_forearm's (the forearms read 1.2× the swing x here, so swing_forearm's measured mean
    is 1.1× and its error smaller)."""
    assert fitness_odometry_for('ers210') == 'swing'
    proc = start_node('fitness_assessor', ros_args=[*FRAMES, '-p', 'robot:=ers210'])
    d = Driver(ros)
    d.connect(proc)
    ev = stream(6.0)
    forearm = core(ev)
    want = swing = core(ev, FitnessConfig(fitness_odometry='swing'))
    assert want[0].status == 'ok'
    assert forearm[0].measured_mean[0] == pytest.approx(1.1 * swing[0].measured_mean[0])
    assert forearm[0].error < swing[0].error
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    ros.spin_for(0.3)
    assert len(d.reports) == 1
    _same(d.reports[0], want[0])


def test_progress_follows_the_core_and_names_the_newest_report(ros, start_node):
    """fitness/progress (the engine's hold): each message's stamp is a value the core's
    ``settled`` took on the same inputs; at least progress_period (0.1 s) apart unless a
    report went out; after the report it names it (gait id, stamp); the last one is within
    progress_period of the last frame (5.992 s); and the topic is latched (this reader joins
    after the stream has ended and still gets the newest)."""
    from aibo_gait_ros.conversions import stamp_to_float, time_to_ns
    from aibo_gait_ros.msg import FitnessProgress
    from aibo_gait_ros.nodes.common import latched_qos
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev = stream(6.0)
    a = FitnessAssessor(DEFAULT)
    settled = set()
    for kind, obj in ev:
        {'phase': a.on_phase, 'step': a.on_step, 'imu': lambda o: a.on_imu(*o)}[kind](obj)
        if a.settled > -math.inf:
            settled.add(round(a.settled * 1e9))
    got: list = []
    n = ros.node('progress_reader')
    sub = n.create_subscription(FitnessProgress, 'fitness/progress', got.append, 1000)
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0, 10.0)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports and got and stamp_to_float(
        got[-1].header.stamp) > 5.85, 10.0), proc.output()
    ros.spin_for(0.3)
    stamps = [time_to_ns(m.header.stamp) for m in got]
    assert set(stamps) <= settled
    assert stamps == sorted(stamps)
    report_ns = time_to_ns(d.reports[0].header.stamp)
    named = [m for m in got if m.last_report_gait_id == 'g1']
    assert named and all(time_to_ns(m.last_report_stamp) == report_ns for m in named)
    before = [s for s, m in zip(stamps, got) if not m.last_report_gait_id]
    assert all(b - a >= 100_000_000 for a, b in zip(before, before[1:]))
    assert all(s < report_ns for s in before)       # none passed the report before it was out
    assert 5.892 - 1e-9 <= stamps[-1] * 1e-9 <= 5.992 + 1e-9
    late: list = []
    ros.node('late_progress_reader').create_subscription(FitnessProgress, 'fitness/progress',
                                                         late.append, latched_qos())
    assert ros.spin_until(lambda: late, 10.0)
    assert late[-1].header.stamp == got[-1].header.stamp


@pytest.mark.parametrize('executor', ['single_threaded', 'events'])
def test_pause_mid_window_reports_only_time_after_the_release(ros, start_node, executor):
    """Pause at 3.52 s, release at 4.48 s: no report for the first attempt; the attempt
    restarts at the first step start after the release (steps of 60 frames: frame 600 = 4.80 s),
    so the window is [4.80 + 2 s, 4.80 + 5 s] (on either executor)."""
    proc = start_node('fitness_assessor', ros_args=[*FRAMES, '-p', f'executor:={executor}'])
    d = Driver(ros)
    d.connect(proc)
    # frames 0..439 walk, 440..559 paused, 560.. walk again (3.52 s = frame 440, 4.48 s = 560)
    first, during, after = stream(3.52), stream(0.96, t0_frame=440), stream(6.0, t0_frame=560)
    ev = first + [('pause', True)] + during + [('pause', False)] + after
    want = core(ev)
    assert len(want) == 1
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    ros.spin_for(0.3)
    assert len(d.reports) == 1
    _same(d.reports[0], want[0])
    assert want[0].window_start == pytest.approx(4.80 + 2.0)   # restart + transition
    assert want[0].stamp == pytest.approx(4.80 + 5.0)


@pytest.mark.parametrize('executor', ['single_threaded', 'events'])
def test_stopped_sensor_stream_gives_sensor_timeout(ros, start_node, executor):
    """The streams stop 1 s into an individual: sensor_timeout (1 s, steady clock) is reported
    (on either executor: the EventsExecutor fires the steady poll timer too)."""
    proc = start_node('fitness_assessor', ros_args=[*FRAMES, '-p', 'sensor_timeout:=1.0',
                                                    '-p', f'executor:={executor}'])
    d = Driver(ros)
    d.connect(proc)
    d.play(stream(1.0))
    stopped = time.monotonic()
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    r = d.reports[0]
    assert (r.status, r.valid, r.fitness) == ('sensor_timeout', False, 0.0)
    # not before the timeout (less one 0.1 s poll and the 0.2 s of queued input), and soon after
    waited = d.arrival[0] - stopped
    assert 0.7 <= waited <= 5.0, waited


def test_fall_is_reported_as_fallen(ros, start_node):
    """Gravity on body +y from 3.0 s (the robot on its side): status fallen at about 4.0 s."""
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev = stream(6.0, fall_at=3.0)
    want = core(ev)
    assert want[0].status == 'fallen'
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    _same(d.reports[0], want[0])
    # fall_time 1 s after the tilt passed 60° (the 0.1 s low-pass crosses it within 0.1 s)
    assert 4.0 <= want[0].stamp <= 4.1


def test_too_slow_stretch_lengthens_the_window_by_exactly_its_duration(ros, start_node):
    """A (0, 0, 0) request from 3.0 s to 3.52 s inside the window: the window ends 0.52 s later."""
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev = stream(7.0, slow=(3.0, 3.52))     # frames 375..439: 65 frames = 0.52 s
    want = core(ev)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    _same(d.reports[0], want[0])
    assert d.reports[0].header.stamp.sec + d.reports[0].header.stamp.nanosec * 1e-9 == \
        pytest.approx(5.0 + 0.52, abs=1e-6)
    assert d.reports[0].assessed_seconds == pytest.approx(3.0, abs=1e-6)


# The field protocol's pickup across a window end (the pause race). The bridge
# publishes the stamped edge, then calls ~/pause and holds sim time until it is answered; the
# step_phase / imu / step_odometry data stamped up to the edge may reach the assessor before or
# after the call. A press at or after a window's end keeps its report; one a frame earlier drops
# it (the attempt restarts after the release). Step results come 2 frames after their step (the
# window complete before the press data are all in: before the fix, data_first reported and
# call_first dropped it) or 40 (the window's last result always arrives after the answer).
PRESS_ORDERS = ('data_first', 'call_first', 'call_before_edge', 'late_realtime')


def _pickup(press_frame: int, order: str, release_frame=750, end_frame=1560, result_delay=40):
    """Events of a pickup at ``press_frame`` sent in ``order``, and the core's view of them.

    data_first: all data stamped up to the press, then edge, call, answer; call_first: edge
    and call 35 frames before the press, the rest of the data up to it, answer;
    call_before_edge: the call first, data, then the edge (the call waits for it);
    late_realtime: no hold (a real robot): 10 frames past the press are sent before the call.
    """
    ev = stream(end_frame * DT, result_delay=result_delay)
    press, release = press_frame * DT, release_frame * DT

    def cut(t):        # index of the first event whose stamp (phase/imu) or step end is > t
        for i, (kind, obj) in enumerate(ev):
            stamp = obj[0] if kind == 'imu' else obj.stamp if kind == 'phase' else obj.end
            if stamp > t + 1e-9:
                return i
        return len(ev)

    p, p35, p10, r = cut(press), cut(press - 35 * DT), cut(press + 10 * DT), cut(release)
    edge, call = ('edge', (True, press)), ('call', True)
    if order == 'data_first':
        head = ev[:p] + [edge, call, ('answer', None)] + ev[p:r]
    elif order == 'call_first':
        head = ev[:p35] + [edge, call] + ev[p35:p] + [('answer', None)] + ev[p:r]
    elif order == 'call_before_edge':
        head = ev[:p35] + [call] + ev[p35:p] + [edge, ('answer', None)] + ev[p:r]
    else:
        head = ev[:p10] + [edge, call, ('answer', None)] + ev[p10:r]
    node_ev = head + [('edge', (False, release)), ('call', False), ('answer', None)] + ev[r:]
    core_ev = ev[:p] + [('pause', (True, press))] + ev[p:r] + [('pause', (False, release))] + ev[r:]
    return node_ev, core(core_ev)


@pytest.mark.parametrize('result_delay', [2, 40])
@pytest.mark.parametrize('order', PRESS_ORDERS)
def test_press_at_the_window_end_keeps_the_report_in_any_arrival_order(ros, start_node, order,
                                                                        result_delay):
    """Window [2, 5] s; pressed at its last frame (5.0 s), released at 6.0 s: the window was
    walked before the pickup, so its report stands — the same as without any pause, however
    the call and the data up to the press interleave — and nothing restarts after the release."""
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev, want = _pickup(625, order, result_delay=result_delay)
    plain = core(stream(1560 * DT, result_delay=result_delay))
    assert len(want) == 1 and want[0].stamp == pytest.approx(5.0) and want[0].status == 'ok'
    assert (want[0].fitness, want[0].vibration) == (plain[0].fitness, plain[0].vibration)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    ros.spin_for(0.5)
    assert len(d.reports) == 1, proc.output()
    _same(d.reports[0], want[0])


@pytest.mark.parametrize('order', PRESS_ORDERS)
def test_press_a_frame_before_the_window_end_restarts_in_any_arrival_order(
        ros, start_node, order):
    """Pressed at 4.992 s, one frame before the window end: the attempt is dropped in every
    arrival order; it restarts at the first step start at or after the release 6.0 s (6.24 s),
    so the one report is the window [8.24, 11.24] s."""
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    ev, want = _pickup(624, order)
    assert len(want) == 1 and want[0].window_start == pytest.approx(6.24 + 2.0)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 15.0), proc.output()
    ros.spin_for(0.5)
    assert len(d.reports) == 1, proc.output()
    _same(d.reports[0], want[0])


def _forged(stamp: float):
    """One message of every stamped input, all stamped ``stamp``."""
    req = REQ
    return [('phase', PhaseSample(stamp, 'g1', 0, 0.0, True, req, req)),
            ('imu', (stamp, np.array([0.0, 0.0, 9.81]))),
            ('step', StepResult('g1', 0, stamp - 0.48, stamp, 0.48, True, '', REQ, REQ, REQ,
                                REQ, REQ, np.array([0.5, 0.5]), np.array([0.3, 0.0, 0.0]))),
            ('edge', (True, stamp))]


@pytest.mark.parametrize('clock', ['system', 'sim'])
def test_far_future_stamps_are_rejected_and_move_no_frontier(ros, start_node, clock):
    """A step_phase, imu, step_odometry and back_switch/edge stamped far ahead of the node
    clock, before a walking individual: each is rejected with a warning and the individual's
    report is the core's for the real stream alone (before the horizon the forged step_phase
    made every real sample "late": no report ever). ``system``: stamps of 2e9 s against the
    system clock; ``sim``: use_sim_time with the robot's clock at 10 s, stamps of 100 s (which
    the system clock would let through)."""
    args = [*FRAMES] + (['-p', 'use_sim_time:=true'] if clock == 'sim' else [])
    proc = start_node('fitness_assessor', ros_args=args)
    d = Driver(ros)
    d.connect(proc)
    if clock == 'sim':
        from rosgraph_msgs.msg import Clock

        from aibo_gait_ros.conversions import float_to_stamp
        pub = ros.node('fitness_test_clock').create_publisher(Clock, 'clock', 10)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 10.0), proc.output()
        for _ in range(5):                  # the node's time source takes the newest
            pub.publish(Clock(clock=float_to_stamp(10.0)))
            ros.spin_for(0.05)
    forged = 2e9 if clock == 'system' else 100.0
    d.play(_forged(forged))
    ros.spin_for(0.3)
    ev = stream(6.0)
    want = core(ev)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    ros.spin_for(0.3)
    assert len(d.reports) == 1
    _same(d.reports[0], want[0])
    out = proc.output()
    for topic in ('step_phase', 'imu', 'step_odometry', 'back_switch/edge'):
        assert f'rejected {topic} stamped {forged:.3f} s' in out, out


def test_unconfirmed_press_expires_and_assessment_resumes(ros, start_node):
    """A ~/pause(true) that no back_switch/edge confirms (a stray call) pauses, and after
    unconfirmed_pause (1 s here) assessment resumes on its own: the walking individual is
    reported (before, a stray press stopped assessment for good). A press that its edge
    confirms does not expire (the pickup tests above hold it 1.2 s and longer)."""
    proc = start_node('fitness_assessor', ros_args=[*FRAMES, '-p', 'unconfirmed_pause:=1.0',
                                                    '-p', 'edge_wait:=0.1'])
    d = Driver(ros)
    d.connect(proc)
    d.pause(True)
    ros.spin_for(1.5)
    assert 'no back_switch/edge confirmed the pause in 1 s' in proc.output(), proc.output()
    ev = stream(6.0)
    want = core(ev)
    d.play(ev)
    assert ros.spin_until(lambda: d.reports, 10.0), proc.output()
    _same(d.reports[0], want[0])


def test_a_burst_of_pause_calls_is_answered_whole(ros, start_node):
    """30 unconfirmed pause calls at once (edge_wait 0.5 s each): every one is answered —
    the calls wait for their edges side by side, and repeated ones are answered at once
    (one at a time they held the service 0.5 s each: 15 s, and calls beyond the service's
    queue were lost)."""
    from std_srvs.srv import SetBool
    proc = start_node('fitness_assessor', ros_args=FRAMES)
    d = Driver(ros)
    d.connect(proc)
    from rclpy.qos import QoSProfile
    client = ros.node('burst_caller').create_client(SetBool, 'fitness_assessor/pause',
                                                    qos_profile=QoSProfile(depth=100))
    assert client.wait_for_service(10.0)
    calls = [client.call_async(SetBool.Request(data=k % 3 != 2)) for k in range(30)]
    assert ros.spin_until(lambda: all(f.done() for f in calls), 8.0), \
        (sum(f.done() for f in calls), proc.output())
    assert all(f.result().success for f in calls)
    assert proc.alive()
