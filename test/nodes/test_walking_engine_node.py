"""The walking_engine node over real DDS: lock-step answers, gait switching, bad gaits."""
from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from sensor_msgs.msg import JointState

from aibo_gait_ros.conversions import gait_to_msg
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot import JOINT_NAMES
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.msg import GaitParameters
from aibo_gait_ros.nodes.walking_engine import gait_parameters_qos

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
    pub = node.create_publisher(GaitParameters, 'gait_parameters', gait_parameters_qos())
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
    """In realtime mode commands come at about 125 Hz without any joint_states input."""
    engine = start_node('walking_engine', ros_args=['-p', 'clock_mode:=realtime'])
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
