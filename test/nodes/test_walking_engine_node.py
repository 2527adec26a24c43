"""The walking_engine node over real DDS: lock-step answers, gait switching, bad gaits."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from aibo_gait_ros.conversions import gait_to_msg
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.msg import GaitParameters
from aibo_gait_ros.nodes.common import latched_qos

from fake_frames import FakeFrames, stamp_ns


def test_answers_each_frame_with_its_stamp(ros, start_node):
    """Each joint_states frame is answered by joint_commands and step_phase with its stamp."""
    engine = start_node('walking_engine')
    f = FakeFrames(ros)
    assert ros.spin_until(lambda: len(f.commands) >= 100, 30.0), engine.output()
    stamps = [stamp_ns(c.header.stamp) for c in f.commands]
    assert stamps == sorted(set(stamps))
    assert all(b - a == 8_000_000 for a, b in zip(stamps, stamps[1:]))
    assert list(f.commands[-1].name) == list(JOINT_NAMES)
    assert all(math.isfinite(v) for c in f.commands for v in c.position)
    ros.spin_for(0.2)
    phase_stamps = {stamp_ns(p.header.stamp) for p in f.phases}
    assert set(stamps[:-1]) <= phase_stamps
    assert f.phases[0].gait_id == 'ers7_initial'      # the default gait file's stem


def test_gait_switch_at_step_start_and_bad_gait_rejected(ros, start_node):
    """A valid gait takes over at a step start; a NaN gait is rejected, naming the
    parameter, and the current gait is kept."""
    engine = start_node('walking_engine')
    f = FakeFrames(ros)
    node = ros.node('gait_sender')
    pub = node.create_publisher(GaitParameters, 'gait_parameters', latched_qos())
    cmd = node.create_publisher(Twist, 'cmd_vel', 10)
    assert ros.spin_until(lambda: len(f.phases) >= 10, 30.0), engine.output()
    cmd.publish(Twist())
    bad = gait_to_msg(load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml'))
    bad.gait_id = 'run/g0/i1/a0'
    bad.values = [math.nan if n == 'step_duration' else v for n, v in zip(bad.names, bad.values)]
    pub.publish(bad)
    good = gait_to_msg(load_gait(config_dir() / 'gaits' / 'ers210_table1_best.yaml'))
    good.gait_id = 'run/g0/i2/a0'
    assert ros.spin_until(lambda: "'step_duration' is not finite" in engine.output(), 20.0)
    pub.publish(good)
    assert ros.spin_until(lambda: f.phases[-1].gait_id == 'run/g0/i2/a0', 30.0)
    first_new = next(p for p in f.phases if p.gait_id == 'run/g0/i2/a0')
    assert first_new.step_start                        # switched at a step boundary
    assert all(p.gait_id in ('ers7_initial', 'run/g0/i2/a0') for p in f.phases)


def test_realtime_mode_publishes_on_its_own_timer(ros, start_node):
    """pace timer (a stack without the sensor bridge): in realtime mode commands come at about
    125 Hz without any sensor input."""
    engine = start_node('walking_engine', ros_args=['-p', 'clock_mode:=realtime',
                                                    '-p', 'pace:=timer'])
    node = ros.node('rt_listener')
    got: list[JointState] = []
    node.create_subscription(JointState, 'joint_commands', got.append, 100)
    assert ros.spin_until(lambda: len(got) >= 5, 20.0), engine.output()
    n0 = len(got)
    ros.spin_for(1.0)
    # 125 Hz nominal; a loaded 2-core machine may skip periods, so only the order of magnitude.
    assert 20 <= len(got) - n0 <= 250


def test_frames_before_start_time_do_not_advance_the_gait(ros, start_node):
    """start_time:=0.4: the 50 frames stamped before 0.4 s are answered with one and the same
    command (the first frame's targets) and no step_phase; the gait's clock starts at the
    first frame at 0.4 s: step 0 from its first frame, and the same targets again there."""
    engine = start_node('walking_engine', ros_args=['-p', 'start_time:=0.4'])
    f = FakeFrames(ros)
    assert ros.spin_until(lambda: len(f.commands) >= 100, 30.0), engine.output()
    ros.spin_for(0.2)
    before = [c for c in f.commands if stamp_ns(c.header.stamp) < 400_000_000]
    assert len(before) == 50                          # 0, 8, ..., 392 ms
    assert all(list(c.position) == list(before[0].position) for c in before)
    first = next(c for c in f.commands if stamp_ns(c.header.stamp) == 400_000_000)
    assert list(first.position) == list(before[0].position)
    assert min(stamp_ns(p.header.stamp) for p in f.phases) == 400_000_000
    p0 = min(f.phases, key=lambda p: stamp_ns(p.header.stamp))
    assert p0.step_index == 0 and p0.step_start
    later = [c for c in f.commands if stamp_ns(c.header.stamp) > 400_000_000]
    assert any(list(c.position) != list(first.position) for c in later)   # it walks on


def _progress(settled_ns: int, report_id: str = '', report_ns: int = 0):
    from aibo_gait_ros.msg import FitnessProgress
    m = FitnessProgress(last_report_gait_id=report_id)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(settled_ns, 10**9)
    m.last_report_stamp.sec, m.last_report_stamp.nanosec = divmod(report_ns, 10**9)
    return m


def _last_settles_at(ros, f, want_ns: int) -> bool:
    """The last answered frame reaches ``want_ns`` and then nothing more is answered."""
    if not ros.spin_until(lambda: f.commands and stamp_ns(f.commands[-1].header.stamp)
                          >= want_ns, 20.0):
        return False
    ros.spin_for(0.5)
    return stamp_ns(f.commands[-1].header.stamp) == want_ns


def test_hold_waits_for_the_assessor_and_for_the_next_gait(ros, start_node):
    """hold_for_next_gait with handoff_delay 0.2 s: sim time never runs more than 0.2 s past
    the assessor's fitness/progress, whenever its report comes (the assessor's frontier in
    the core is FitnessAssessor.settled), and stops at the report's stamp + 0.2 s until the
    next gait has arrived. The engine's first frame (0 s) counts as settled."""
    from aibo_gait_ros.nodes.common import latched_qos
    from aibo_gait_ros.msg import FitnessProgress
    engine = start_node('walking_engine', ros_args=[
        '-p', 'hold_for_next_gait:=true', '-p', 'handoff_delay:=0.2', '-p', 'hold_timeout:=30.0'])
    node = ros.node('assessor_stand_in')
    prog = node.create_publisher(FitnessProgress, 'fitness/progress', latched_qos())
    gaits = node.create_publisher(GaitParameters, 'gait_parameters', latched_qos())
    f = FakeFrames(ros)
    assert _last_settles_at(ros, f, 200_000_000), engine.output()     # 0 + 0.2 s
    prog.publish(_progress(504_000_000))
    assert _last_settles_at(ros, f, 704_000_000), engine.output()     # 0.504 + 0.2 s
    # the report of the current gait at 0.8 s: the next gait takes over at 1.0 s, so frame
    # 0.992 is the last before it, though progress alone would allow 1.2 s
    prog.publish(_progress(1_000_000_000, 'ers7_initial', 800_000_000))
    assert _last_settles_at(ros, f, 992_000_000), engine.output()
    nxt = gait_to_msg(load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml'))
    nxt.gait_id = 'run/g0/i1/a0'
    nxt.header.stamp.sec = 1
    gaits.publish(nxt)
    assert _last_settles_at(ros, f, 1_200_000_000), engine.output()   # progress 1.0 + 0.2 s
    prog.publish(_progress(3_000_000_000))               # on to the new gait's first step
    assert _last_settles_at(ros, f, 3_200_000_000), engine.output()
    ids = [p.gait_id for p in f.phases]
    assert 'run/g0/i1/a0' in ids
    first_new = next(p for p in f.phases if p.gait_id == 'run/g0/i1/a0')
    assert stamp_ns(first_new.header.stamp) >= 1_000_000_000 and first_new.step_start
    assert 'walking on' not in engine.output()


def test_hold_without_assessor_progress_walks_on_after_hold_timeout(ros, start_node):
    """No fitness/progress at all: the engine stops at 0.2 s (handoff_delay past its first
    frame), says so after hold_timeout (1 s steady) and walks on; progress that comes back
    makes it wait again."""
    engine = start_node('walking_engine', ros_args=[
        '-p', 'hold_for_next_gait:=true', '-p', 'handoff_delay:=0.2', '-p', 'hold_timeout:=1.0'])
    f = FakeFrames(ros)
    assert ros.spin_until(lambda: f.commands and stamp_ns(f.commands[-1].header.stamp)
                          >= 200_000_000, 20.0), engine.output()
    assert ros.spin_until(lambda: stamp_ns(f.commands[-1].header.stamp) >= 1_000_000_000,
                          20.0), engine.output()
    assert 'no fitness/progress past 0.000 s for 1.0 s' in engine.output()
    from aibo_gait_ros.msg import FitnessProgress
    from aibo_gait_ros.nodes.common import latched_qos
    prog = ros.node('assessor_stand_in').create_publisher(FitnessProgress, 'fitness/progress',
                                                          latched_qos())
    # the engine runs free meanwhile (about 30 ms of sim time per ms here): progress well
    # ahead of the last frame seen, so that it arrives before the engine gets there
    t = stamp_ns(f.commands[-1].header.stamp)
    prog.publish(_progress(t + 30_000_000_000))
    assert ros.spin_until(lambda: 'waiting for the assessor again' in engine.output(), 20.0)
    assert _last_settles_at(ros, f, t + 30_200_000_000), engine.output()


def test_answers_reach_lookahead_batches_ahead(ros, start_node):
    """lookahead 1 (the default), batch_frames 4: the batch ending at frame 0 is answered with
    frames 0–7 (two batches), the batch ending at frame 4 with frames 8–11 (only the frames not
    yet answered, up to 4 + 2 × 4 − 1), a repeated batch with nothing; lookahead 0 answers the
    four frames from the batch's last one. Every frame's targets are the same either way (the
    engine computes a frame from its stamp alone)."""
    from aibo_gait_ros.msg import SensorBatch

    def answers(extra: list[str], batches: list[list[int]]) -> list[tuple[int, list]]:
        engine = start_node('walking_engine', ros_args=extra)
        node = ros.node('batches_' + str(len(extra)))
        pub = node.create_publisher(SensorBatch, 'sensor_batch', 10)
        got: list[JointTrajectory] = []
        node.create_subscription(JointTrajectory, 'joint_command_batch', got.append, 50)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20.0), engine.output()
        out = []
        for frames in batches:
            n = len(got)
            f = [k * 8_000_000 for k in frames]
            m = SensorBatch(stamps=[Time(sec=0, nanosec=t) for t in f],
                            joint_names=list(JOINT_NAMES), positions=[0.0] * (12 * len(f)),
                            paw_names=list(LEGS), paw_contacts=[False] * (4 * len(f)),
                            accelerations=[0.0, 0.0, 9.81] * len(f), back_switch=[False] * len(f))
            m.header.stamp = m.stamps[-1]
            pub.publish(m)
            ros.spin_until(lambda: len(got) > n, 3.0)
            out += [(stamp_ns(c.header.stamp) // 8_000_000, [list(p.positions) for p in c.points])
                    for c in got[n:]]
        engine.stop()
        return out

    ahead = answers([], [[0], [1, 2, 3, 4], [1, 2, 3, 4]])
    assert [(first, len(points)) for first, points in ahead] == [(0, 8), (8, 4)]
    plain = answers(['-p', 'lookahead:=0'], [[0], [1, 2, 3, 4]])
    assert [(first, len(points)) for first, points in plain] == [(0, 4), (4, 4)]
    assert plain[0][1] + plain[1][1] == ahead[0][1]


def test_a_gait_stamped_far_ahead_is_rejected_and_blocks_no_later_gait(ros, start_node):
    """A gait whose take-over stamp is 2e9 s (far past the node clock + handoff_delay +
    stamp_horizon) is rejected with a warning; the valid gait after it takes over (the
    first-in-first-out gait queue waited for 2e9 s before)."""
    from aibo_gait_ros.conversions import float_to_stamp
    engine = start_node('walking_engine')
    f = FakeFrames(ros)
    node = ros.node('gait_sender')
    pub = node.create_publisher(GaitParameters, 'gait_parameters', latched_qos())
    assert ros.spin_until(lambda: len(f.phases) >= 10, 30.0), engine.output()
    forged = gait_to_msg(load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml'))
    forged.gait_id = 'run/g0/i1/a0'
    forged.header.stamp = float_to_stamp(2e9)
    pub.publish(forged)
    assert ros.spin_until(lambda: 'rejected gait_parameters stamped 2000000000.000 s'
                          in engine.output(), 20.0), engine.output()
    good = gait_to_msg(load_gait(config_dir() / 'gaits' / 'ers210_table1_best.yaml'))
    good.gait_id = 'run/g0/i2/a0'
    pub.publish(good)
    assert ros.spin_until(lambda: f.phases[-1].gait_id == 'run/g0/i2/a0', 30.0), engine.output()
    assert all(p.gait_id != 'run/g0/i1/a0' for p in f.phases)
