"""Gait set <-> GaitParameters message (aibo_gait_ros.conversions)."""
from __future__ import annotations

import math

import pytest

from aibo_gait_ros.conversions import (array_to_twist, float_to_stamp, gait_to_msg,
                                       msg_to_gait, stamp_to_float, twist_to_array)
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import GaitParameterError, load_gait


def _gait():
    return load_gait(config_dir() / 'gaits' / 'ers210_table1_best.yaml')


def test_gait_round_trips_through_message():
    """gait -> msg -> gait gives the same id and values."""
    g = _gait()
    back = msg_to_gait(gait_to_msg(g))
    assert back.gait_id == g.gait_id and dict(back.values) == dict(g.values)


@pytest.mark.parametrize('mutate, expected', [
    (lambda m: m.values.pop(), '26 names but 25 values'),
    (lambda m: setattr(m, 'names', m.names[:-1] + [m.names[0]]), 'given twice'),
    (lambda m: m.values.__setitem__(0, math.nan), 'is not finite'),
    (lambda m: setattr(m, 'gait_id', ''), 'empty gait_id'),
], ids=['unequal-length', 'duplicate', 'nan', 'no-id'])
def test_bad_message_raises_clear_error(mutate, expected):
    """A malformed GaitParameters message is a GaitParameterError saying what is wrong."""
    m = gait_to_msg(_gait())
    m.names, m.values = list(m.names), list(m.values)
    mutate(m)
    with pytest.raises(GaitParameterError, match=expected):
        msg_to_gait(m)


def test_time_and_twist_conversions():
    """Stamps round-trip to the nanosecond; twists carry (x, y, theta)."""
    assert stamp_to_float(float_to_stamp(12.008)) == pytest.approx(12.008, abs=1e-9)
    assert float_to_stamp(1.5).nanosec == 500_000_000
    assert list(twist_to_array(array_to_twist([0.3, -0.1, 0.2]))) == [0.3, -0.1, 0.2]


@pytest.mark.parametrize('field, value, reason', [
    ('executed', (1e300, 0.0, 0.0), 'motion must be finite'),
    ('requested', (0.0, math.nan, 0.0), 'motion must be finite'),
    ('executed', (0.0, 0.0, -math.inf), 'motion must be finite'),
    ('phase', 1.5, r'phase must be in \[0, 1\]'),
    ('phase', math.nan, r'phase must be in \[0, 1\]'),
])
def test_step_phases_with_impossible_values_are_refused(field, value, reason):
    """A step phase (per frame or in a batch) whose phase is outside [0, 1] or whose motion is
    NaN, infinite or beyond MAX_MOTION (10 m/s or rad/s) is an InputMessageError: a finite
    but huge executed motion would carry the odometry's pose off to infinity for good."""
    from aibo_gait_ros.conversions import (MAX_MOTION, InputMessageError,
                                           step_phase_batch_to_samples, step_phase_to_sample)
    from aibo_gait_ros.msg import StepPhase, StepPhaseBatch
    ok = StepPhase(gait_id='g', phase=0.5, requested=array_to_twist([0.3, 0.0, 0.1]),
                   executed=array_to_twist([0.3, 0.0, MAX_MOTION]))
    assert step_phase_to_sample(ok).executed[2] == MAX_MOTION          # the bound itself is fine
    bad = StepPhase(gait_id='g', phase=0.5, requested=ok.requested, executed=ok.executed)
    setattr(bad, field, value if field == 'phase' else array_to_twist(list(value)))
    with pytest.raises(InputMessageError, match=reason):
        step_phase_to_sample(bad)
    stamps = [float_to_stamp(1.0), float_to_stamp(1.008)]
    batch = StepPhaseBatch(stamps=stamps, gait_ids=['g', 'g'], step_index=[0, 0],
                           phase=[0.5, 0.6], step_start=[False, False],
                           requested=[0.3, 0.0, 0.1] * 2, executed=[0.3, 0.0, 0.1] * 2)
    assert len(step_phase_batch_to_samples(batch)) == 2
    if field == 'phase':
        batch.phase = [0.5, value]
    else:
        arr = list(getattr(batch, field))
        arr[3:6] = value
        setattr(batch, field, arr)
    with pytest.raises(InputMessageError, match=reason):
        step_phase_batch_to_samples(batch)


def test_a_stamp_whose_nanoseconds_reach_a_second_is_refused():
    """builtin_interfaces/Time with nanosec >= 1e9 is no time (read as one it lies up to 4.3 s
    ahead of its seconds): stamp_to_float, time_to_ns and the batch stamp readers refuse it
    with an InputMessageError naming it; 999,999,999 ns is still a time."""
    from builtin_interfaces.msg import Time

    from aibo_gait_ros.conversions import (InputMessageError, batch_stamps, batch_stamps_ns,
                                           time_to_ns)
    from aibo_gait_ros.msg import StepPhaseBatch
    assert time_to_ns(Time(sec=3, nanosec=999_999_999)) == 3_999_999_999
    for bad in (1_000_000_000, 2**32 - 1):
        with pytest.raises(InputMessageError, match=f'stamp 3 s {bad} ns: nanoseconds'):
            stamp_to_float(Time(sec=3, nanosec=bad))
        with pytest.raises(InputMessageError, match='nanoseconds must be below 1e9'):
            time_to_ns(Time(sec=3, nanosec=bad))
        batch = StepPhaseBatch(stamps=[Time(sec=3), Time(sec=3, nanosec=bad)])
        for read in (batch_stamps, batch_stamps_ns):
            with pytest.raises(InputMessageError, match='frame 1: stamp 3 s'):
                read(batch)


def test_refusals_of_huge_or_long_inputs_stay_one_short_line():
    """The reasons name the first bad value or a few names cut short, whatever the input's
    size: 1,000 NaN phases, a joint or paw named by 5,000 characters, a gait id as long."""
    from aibo_gait_ros.bench._fuzzing import clear_message
    from aibo_gait_ros.conversions import (InputMessageError, foot_contacts_to_bools,
                                           joint_trajectory_to_commands,
                                           step_phase_batch_to_samples)
    from aibo_gait_ros.core.robot.config import JOINT_NAMES
    from aibo_gait_ros.msg import FootContacts, StepPhaseBatch
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    n = 1000
    batch = StepPhaseBatch(stamps=[float_to_stamp(1 + 0.008 * k) for k in range(n)],
                           gait_ids=['g'] * n, step_index=[0] * n, phase=[math.nan] * n,
                           step_start=[False] * n, requested=[0.0] * 3 * n,
                           executed=[0.0] * 3 * n)
    long = 'x' * 5000
    traj = JointTrajectory(joint_names=[long, *JOINT_NAMES[1:]],
                           points=[JointTrajectoryPoint(positions=[0.0] * 12)])
    paws = FootContacts(names=[long] * 100, contact=[True] * 100)
    gait = gait_to_msg(_gait())
    gait.gait_id = long
    gait.names, gait.values = list(gait.names), list(gait.values)
    gait.values[0] = math.nan
    for call, reason in ((lambda: step_phase_batch_to_samples(batch), r'got nan \(1000 of 1000'),
                         (lambda: joint_trajectory_to_commands(traj, JOINT_NAMES),
                          "unknown joint\\(s\\) 'xxx"),
                         (lambda: foot_contacts_to_bools(paws, ('lh', 'rh')), 'and 96 more'),
                         (lambda: msg_to_gait(gait), 'is not finite')):
        with pytest.raises((InputMessageError, GaitParameterError), match=reason) as err:
            call()
        assert clear_message(str(err.value)), str(err.value)
