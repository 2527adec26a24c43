"""The fuzzing suite's fast profile on every topic a node subscribes to and on the assessor's
pause service (aibo_gait_ros.bench._fuzz_topics): 1,000 malformed inputs per surface and
reader, interleaved with valid traffic, into the real node processes over DDS on loopback.

One graph of node processes serves every surface (seed 0). For each surface: every input was
handed to its nodes (tried), each one refused with a one-line reason or taken as valid input,
and afterwards the nodes were alive, logged no traceback and no unclear line, served the valid
traffic as the core computes it (steps and reports bit for bit, every engine answer, exactly
the valid reports told to the optimizer, every valid command stepped and every refused one
counted by the bridge, the requester's timer on the valid clock) and grew by less than
RSS_GROWTH_MIB of memory. ``aibo-gait bench fuzz`` runs the long profile.
"""
from __future__ import annotations

import random

import pytest

from aibo_gait_ros.bench._fuzz_topics import SURFACES, fuzz_topics

N = 1000


@pytest.fixture(scope='module')
def counts(tmp_path_factory):
    """Every surface's count: one campaign over all of them, seeded 0."""
    out = fuzz_topics(random.Random(0), N, tmp_path_factory.mktemp('fuzz_topics'))
    for c in out:
        print(f'{c.surface}: tried {c.tried}, rejected {c.rejected}, accepted {c.accepted}, '
              f'failed {c.failed}')
    return {c.surface: c for c in out}


@pytest.mark.parametrize('surface', list(SURFACES))
def test_every_malformed_input_is_refused_and_the_nodes_serve_on(counts, surface):
    """At least 1,000 inputs on the surface, none failed: each refused with one line or
    taken as valid, the nodes alive, serving the valid traffic correctly, memory bounded."""
    c = counts[surface]
    assert c.tried >= N and c.failed == 0, '\n'.join(c.failures)
    assert c.rejected + c.accepted == c.tried


def test_the_checks_can_fail():
    """The judges of a node's log, of its steps and reports, and of a refusal's message count
    what they must: a traceback, a warning of many lines, output that is not a ROS log line
    and a callback's KeyError are problems (rmw's drop lines and a refusal the guard reports
    are not); a changed step or report differs; an unclear refusal and a failed check count
    as failures, and a failed check ends its group."""
    import dataclasses

    from aibo_gait_ros.bench._fuzz_topics import (GroupFailed, Inputs, expected_outputs,
                                                  log_problems, make_segment, same_report,
                                                  same_step)
    from aibo_gait_ros.bench._fuzzing import FuzzCount
    from aibo_gait_ros.conversions import fitness_result_to_msg, step_result_to_msg
    ok = ('[INFO] [1.5] [fz.node]: started\n'
          '[WARN] [1.6] [fz.node]: /fz/imu: dropped a message: stamp 1 s 2000000000 ns: '
          'nanoseconds must be below 1e9\n'
          'sequence size exceeds remaining buffer\n'
          '>>> [rcutils|error_handling.c:108] rcutils_set_error_state()\n'
          'This error state is being overwritten:\n\n<<<\n')
    assert log_problems(ok) == []
    bad = ('Traceback (most recent call last):\n  File "x.py", line 1\nKeyError: 1\n',
           '[WARN] [1.6] [fz.node]: ' + 'x' * 500 + '\n',
           'some output\n',
           '[WARN] [1.6] [fz.node]: /fz/cmd_vel: dropped a message: KeyError: 3\n')
    for text in bad:
        assert len(log_problems(text)) == 1, text
    assert log_problems(bad[3], allowed=('KeyError',)) == []
    seg = make_segment(100.0, 'g')
    exp = expected_outputs([seg], pause_between=False)
    step, report = exp.steps[0], exp.reports[0]
    assert same_step(step_result_to_msg(step), step) is None
    moved = dataclasses.replace(step, measured_swing=step.measured_swing + 1e-12)
    assert 'measured_swing' in same_step(step_result_to_msg(moved), step)
    assert same_report(fitness_result_to_msg(report), report) is None
    assert same_report(fitness_result_to_msg(dataclasses.replace(
        report, fitness=report.fitness * (1 + 1e-12))), report) is not None
    counts = {'s': FuzzCount('s')}
    inputs = Inputs(counts, {'s': 3})
    inputs.record('s', 'clear', 'imu: linear_acceleration is not finite')
    inputs.record('s', 'two lines', 'line one\nline two')
    inputs.record('s', 'taken', None)
    assert (counts['s'].rejected, counts['s'].failed, counts['s'].accepted) == (1, 1, 1)
    with pytest.raises(GroupFailed):
        inputs.fail(['s'], 'the node died')
    assert counts['s'].failed == 2 and 'the node died' in counts['s'].failures[-1]


def test_raw_corruptions_are_what_they_say():
    """cdr_spans finds every count, length and string of a message in rclpy's bytes; the raw
    corruptions are never empty and never longer than a fixed-size type holds."""
    import struct

    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from aibo_gait_ros.bench._fuzz_topics import cdr_spans, raw_mutant
    from aibo_gait_ros.msg import FootContacts, StepPhaseBatch
    from builtin_interfaces.msg import Time
    msgs = [FootContacts(names=['lf', 'rf', 'lh', 'rh'], contact=[True, False, True, True]),
            StepPhaseBatch(stamps=[Time(sec=1), Time(sec=2)], gait_ids=['a', 'bcd'],
                           step_index=[1, 2], phase=[0.5, 0.75], step_start=[True, False],
                           requested=[0.0] * 6, executed=[0.1] * 6)]
    for m in msgs:
        data = serialize_message(m)
        counts, strings = cdr_spans(m)
        texts = [data[a:b].decode() for a, b in strings]
        assert texts == [m.header.frame_id, *getattr(m, 'names', []),
                         *getattr(m, 'gait_ids', [])]
        for (a, b), at in zip(strings, [c for c in counts if c + 4 in {a for a, _ in strings}]):
            assert struct.unpack_from('<I', data, at)[0] == b - a + 1     # the NUL counted
        assert len(counts) == len(strings) + len([f for f, t in
                                                  m.get_fields_and_field_types().items()
                                                  if t.startswith('sequence')])
    rng = random.Random(1)
    clock = Clock(clock=Time(sec=3))
    for _ in range(200):
        kind, data = raw_mutant(rng, clock, fixed_size=True)
        assert 0 < len(data) <= len(serialize_message(clock)), kind
        kind, data = raw_mutant(rng, msgs[1])
        assert data, kind
