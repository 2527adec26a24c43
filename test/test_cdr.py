"""Pre-serialized per-frame messages (aibo_gait_ros.cdr, conversions.FrameMessages.serialize,
conversions.EngineMessages): the bytes rclpy reads back are the messages the slow path
builds, field for field, for every interface of the package and the per-frame topics."""
from __future__ import annotations

import math
import random
import struct
from types import SimpleNamespace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from aibo_gait_ros.cdr import CdrError, CdrReader, CdrTemplate, TemplateCache, layout
from aibo_gait_ros.bench._fuzzing import clear_message
from aibo_gait_ros.conversions import (STAMP_FIELDS, STEP_PHASE_FIELDS, EngineMessages,
                                       FrameMessages, float_to_stamp, joint_command_msg,
                                       step_phase_msg)
from aibo_gait_ros.msg import StepPhaseBatch
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS
from samples import INTERFACES, sample


def _std_messages():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Bool
    js = JointState(name=list(JOINT_NAMES), position=[0.1 * i for i in range(12)])
    odo = Odometry(child_frame_id='base_link')
    odo.header.frame_id = 'field'
    odo.pose.covariance[7] = 2.5
    imu = Imu()
    imu.orientation_covariance[0] = -1.0
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    traj = JointTrajectory(joint_names=list(JOINT_NAMES[:3]))
    traj.header.frame_id = 'base_link'
    for k in range(3):      # points of varying content: sequences inside a sequence
        pt = JointTrajectoryPoint(positions=[0.1 * k, 0.2, 0.3], velocities=[1.0] * k)
        pt.time_from_start.nanosec = 8_000_000 * k
        traj.points.append(pt)
    return {'JointState': js, 'Odometry': odo, 'Imu': imu, 'Bool': Bool(data=True),
            'JointTrajectory': traj}


@pytest.mark.parametrize('name', [*INTERFACES, 'JointState', 'Odometry', 'Imu', 'Bool',
                                  'JointTrajectory'])
def test_layout_reads_back_as_the_same_message(name: str) -> None:
    """Every interface's sample (strings, sequences, nested messages, every field set) laid
    out by cdr.layout deserializes to the sample, and is as long as rclpy's own bytes up to
    the unused tail of rclpy's buffer (measured: 0 to 8 bytes, plus 4 per empty sequence
    inside a sequence of messages, as in JointTrajectory's points)."""
    msg = sample(name) if name in INTERFACES else _std_messages()[name]
    data, _ = layout(msg)
    assert deserialize_message(data, type(msg)) == msg
    empty = sum(1 for p in getattr(msg, 'points', ()) for f in
                ('positions', 'velocities', 'accelerations', 'effort') if not getattr(p, f))
    assert 0 <= len(serialize_message(msg)) - len(data) <= 8 + 4 * empty


def test_fields_land_where_layout_says() -> None:
    """Writing distinct values into StepPhase's fields by offset gives a message carrying
    exactly those values; the gait_id string before them shifts nothing it should not."""
    for gait_id in ('g', 'run7/g3/i14/a2'):
        t = CdrTemplate(sample('StepPhase').__class__(gait_id=gait_id),
                        ('header.stamp', 'step_index', 'phase', 'step_start', 'requested',
                         'executed'))
        m = deserialize_message(t.pack((7, 999), 4_000_000_001, 0.375, True,
                                       (1, 2, 3, 4, 5, 6), (-1, -2, -3, -4, -5, -6)),
                                type(sample('StepPhase')))
        assert (m.header.stamp.sec, m.header.stamp.nanosec, m.gait_id) == (7, 999, gait_id)
        assert (m.step_index, m.phase, m.step_start) == (4_000_000_001, 0.375, True)
        assert (m.requested.linear.x, m.requested.angular.z) == (1, 6)
        assert (m.executed.linear.y, m.executed.angular.x) == (-2, -4)


def test_template_refuses_what_it_cannot_write() -> None:
    """A field that is not a contiguous block (a header with its frame_id string), a name
    that does not exist, or the wrong number of values: CdrError, nothing published."""
    js = _std_messages()['JointState']
    with pytest.raises(CdrError, match='no contiguous field'):
        CdrTemplate(js, ('header',))
    with pytest.raises(CdrError, match='no contiguous field'):
        CdrTemplate(js, ('positions',))
    t = CdrTemplate(js, ('header.stamp', 'position'))
    with pytest.raises(CdrError, match='2 values for 2 fields|1 values'):
        t.pack((1, 2))


def test_template_cache_keeps_the_newest() -> None:
    built = []
    cache = TemplateCache(lambda k: built.append(k) or CdrTemplate(
        sample('StepPhase').__class__(gait_id=k), ()), size=2)
    for k in ('a', 'b', 'a', 'c', 'b'):
        cache.get(k)
    assert built == ['a', 'b', 'c', 'b']       # 'b' was evicted by 'c' (a was used last)


def _frame(rng: np.random.Generator, n_joints: int = 12):
    return SimpleNamespace(
        joint_positions=rng.uniform(-1, 1, n_joints), paw_contacts=rng.uniform(size=4) < 0.5,
        acceleration=rng.normal(size=3), back_switch=bool(rng.uniform() < 0.5),
        truth=SimpleNamespace(position=rng.normal(size=3),
                              orientation=(lambda q: q / np.linalg.norm(q))(rng.normal(size=4)),
                              twist=rng.normal(size=3)))


def test_bridge_bytes_are_the_bridge_messages() -> None:
    """FrameMessages.serialize over 50 random frames (and a frame with 3 joints more, as a
    proxy robot could send) reads back equal to FrameMessages.fill of the same frame."""
    rng = np.random.default_rng(3)
    fast = FrameMessages(joint_names=JOINT_NAMES, legs=LEGS)
    slow = FrameMessages(joint_names=JOINT_NAMES, legs=LEGS)
    frames = [_frame(rng) for _ in range(50)]
    frames.insert(20, _frame(rng, n_joints=15))
    for k, f in enumerate(frames):
        stamp = float_to_stamp(10.0 + 0.008 * k)
        data = fast.serialize(f, stamp=stamp)
        want = slow.fill(f, stamp=stamp)
        assert set(data) == set(want)
        for topic, m in want.items():
            assert deserialize_message(data[topic], type(m)) == m, (k, topic)


def test_clock_bytes_are_the_clock_message() -> None:
    """FrameMessages.clock gives rosgraph_msgs/Clock of the stamp (the bridge's /clock)."""
    from rosgraph_msgs.msg import Clock
    fm = FrameMessages(joint_names=JOINT_NAMES, legs=LEGS)
    for t in (0.0, 10.008, 1e6 + 0.123456789):
        stamp = float_to_stamp(t)
        assert deserialize_message(fm.clock(stamp), Clock) == Clock(clock=stamp)


def test_engine_bytes_are_the_engine_messages() -> None:
    """EngineMessages gives joint_command_msg and step_phase_msg, over gait ids of different
    lengths and a step index past 2^32 (wrapped like step_phase_msg)."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    rng = np.random.default_rng(5)
    em = EngineMessages(JOINT_NAMES)
    frame_stamp = CdrReader(JointState, STAMP_FIELDS)
    for k, gait_id in enumerate(['ers7_initial', 'run/g1/i3/a1', 'x', 'ers7_initial'] * 5):
        stamp = float_to_stamp(0.008 * k)
        if k % 2 == 0:   # the engine answers with the stamp of the frame's view, from k = 0 on
            stamp = frame_stamp.read(serialize_message(
                JointState(header=Header(stamp=stamp)))).header.stamp
        out = SimpleNamespace(gait_id=gait_id, step_index=k + (2 ** 32 if k == 7 else 0),
                              phase=float(rng.uniform()), step_start=k % 3 == 0,
                              requested=rng.normal(size=3), executed=rng.normal(size=3),
                              joint_targets=rng.uniform(-1, 1, 12))
        cmd = joint_command_msg(out.joint_targets, JOINT_NAMES, stamp=float_to_stamp(0.008 * k))
        assert deserialize_message(em.command(out.joint_targets, stamp=stamp),
                                   type(cmd)) == cmd
        ph = step_phase_msg(out, stamp=float_to_stamp(0.008 * k))
        assert deserialize_message(em.phase(out, stamp=stamp), type(ph)) == ph
    nan = np.full(12, math.nan)           # packed as NaN, as the message would carry it
    back = deserialize_message(em.command(nan, stamp=stamp), type(cmd))
    assert all(math.isnan(v) for v in back.position)


def _same(view, msg, path: str = '') -> None:
    """Every field of ``msg`` equals the view's (sequences as tuples, arrays as tuples)."""
    for name, typ in msg.get_fields_and_field_types().items():
        want, got = getattr(msg, name), getattr(view, name)
        where = f'{path}{name}'
        if '/' in typ and '<' not in typ and '[' not in typ:
            _same(got, want, where + '.')
        elif isinstance(want, str):
            assert got == want, where
        elif '/' in typ and got and not isinstance(got[0], (int, float)):
            assert len(got) == len(want), where  # a sequence of messages: a view per element
            for k, (g, w) in enumerate(zip(got, want)):
                _same(g, w, f'{where}[{k}].')
        elif '/' in typ:              # ... of uniform primitives reads as their fields, flat
            w = tuple(getattr(m, f) for m in want for f in m.get_fields_and_field_types())
            assert tuple(got) == w, where
        else:
            w = tuple(want) if hasattr(want, '__len__') else (want,)
            g = tuple(got) if hasattr(got, '__len__') else (got,)
            assert g == pytest.approx(w, nan_ok=True), where


@pytest.mark.parametrize('name', [*INTERFACES, 'JointState', 'Odometry', 'Imu', 'Bool',
                                  'JointTrajectory'])
def test_reader_reads_what_rclpy_wrote(name: str) -> None:
    """CdrReader over rclpy's own serialize_message bytes (what a raw subscription receives
    from any publisher) gives every field of the sample; twice, so that the second read of
    the same names takes the reader's cached-strings path."""
    msg = sample(name) if name in INTERFACES else _std_messages()[name]
    reader = CdrReader(type(msg), tuple(msg.get_fields_and_field_types()))
    data = serialize_message(msg)
    for _ in range(2):
        _same(reader.read(data), msg)


def test_reader_takes_only_what_it_was_asked() -> None:
    """A reader of the stamp alone stops there; a field not asked for is an AttributeError
    naming it; an unknown field is refused when the reader is made."""
    from sensor_msgs.msg import JointState
    js = _std_messages()['JointState']
    js.header.stamp.sec, js.header.stamp.nanosec = 12, 34
    view = CdrReader(JointState, ('header.stamp',)).read(serialize_message(js))
    assert (view.header.stamp.sec, view.header.stamp.nanosec) == (12, 34)
    with pytest.raises(AttributeError, match='position'):
        view.position
    with pytest.raises(CdrError, match='no field'):
        CdrReader(JointState, ('positions',))


def test_reader_refuses_truncated_and_garbage_bytes() -> None:
    """Every truncation of a JointState before the end of its positions (its last 8 bytes
    are the empty velocity and effort counts, not read) and of a StepPhase before the end of
    ``executed`` (its last field), and bytes that are not little-endian CDR, raise CdrError:
    never a wrong value, never another exception."""
    from sensor_msgs.msg import JointState
    for msg, fields, unread in (
            (_std_messages()['JointState'], ('header.stamp', 'name', 'position'), 8),
            (sample('StepPhase'), ('header.stamp', 'gait_id', 'executed'), 0)):
        reader = CdrReader(type(msg), fields)
        data = layout(msg)[0]
        reader.read(data[:len(data) - unread])
        for n in range(len(data) - unread):
            with pytest.raises(CdrError):
                reader.read(data[:n])
    with pytest.raises(CdrError, match='not plain little-endian CDR'):
        CdrReader(JointState, ('header.stamp',)).read(b'\x00\x00\x00\x00' + bytes(40))


def _string_at(data: bytes, text: str) -> int:
    """The offset of the CDR length of the string ``text`` in ``data``."""
    raw = text.encode() + b'\x00'
    i = data.index(struct.pack('<I', len(raw)) + raw)
    return i


@pytest.mark.parametrize('kind, reason', [
    ('big-endian header', 'encapsulation header 0000'),
    ('XCDR2 header', 'encapsulation header 0007'),
    ('header byte 0 set', 'encapsulation header 0101'),
    ('no NUL at the end', 'does not end with its NUL'),
    ('NUL inside', 'holds a NUL before its end'),
    ('bad UTF-8', 'cannot be read'),
    ('string longer than the bytes', 'does not fit'),
    ('oversized string count', 'strings do not fit'),
    ('oversized float count', 'elements do not fit'),
    ('boolean 2 in a sequence', 'a boolean byte other than 0 or 1'),
    ('boolean 2 in a field', 'boolean byte 2'),
])
def test_reader_refuses_malformed_cdr_with_one_line(kind, reason) -> None:
    """Each way a buffer breaks plain little-endian CDR (what rclpy's typed subscriptions
    either drop or read with U+FFFD for bad UTF-8) is a CdrError of one line naming it,
    never a wrong value."""
    from aibo_gait_ros.msg import FootContacts, StepPhase
    fc = FootContacts(names=['lf', 'rf', 'lh', 'rh'], contact=[True, False, True, False])
    ph = sample('StepPhase')
    data = bytearray(serialize_message(fc))
    msg_type, fields = FootContacts, ('header.stamp', 'names', 'contact')
    s = _string_at(bytes(data), 'rh')
    if kind == 'big-endian header':
        data[0:2] = b'\x00\x00'
    elif kind == 'XCDR2 header':
        data[0:2] = b'\x00\x07'
    elif kind == 'header byte 0 set':
        data[0:2] = b'\x01\x01'
    elif kind == 'no NUL at the end':
        data[s + 6] = ord('x')
    elif kind == 'NUL inside':
        data[s + 5] = 0
    elif kind == 'bad UTF-8':
        data[s + 4:s + 6] = b'\xc3\x28'
    elif kind == 'string longer than the bytes':
        data[s:s + 4] = struct.pack('<I', 1 << 20)
    elif kind == 'oversized string count':
        i = _string_at(bytes(data), 'lf') - 4
        data[i:i + 4] = struct.pack('<I', 0x7FFFFFFF)
    elif kind == 'oversized float count':
        msg_type, fields = StepPhaseBatch, ('stamps', 'phase')
        b = StepPhaseBatch(stamps=[float_to_stamp(1.0)], gait_ids=['g'], step_index=[1],
                           phase=[0.5], step_start=[True], requested=[0.0] * 3,
                           executed=[0.0] * 3)
        data = bytearray(serialize_message(b))
        i = data.index(struct.pack('<d', 0.5)) - 8     # the count, then 4 bytes of padding
        assert struct.unpack_from('<I', data, i)[0] == 1
        data[i:i + 4] = struct.pack('<I', 0xFFFFFFFF)
    elif kind == 'boolean 2 in a sequence':
        data[-4] = 2            # the first of the four contacts (the last bytes: 1 0 1 0)
        assert bytes(data[-4:]) == b'\x02\x00\x01\x00'
    elif kind == 'boolean 2 in a field':
        msg_type, fields = StepPhase, STEP_PHASE_FIELDS
        data = bytearray(layout(ph)[0])
        off = layout(ph)[1]['step_start'][0]
        data[off] = 2
    reader = CdrReader(msg_type, fields)
    with pytest.raises(CdrError, match=reason) as err:
        reader.read(bytes(data))
    assert clear_message(str(err.value)), str(err.value)


_FUZZED = ('SensorBatch', 'StepPhaseBatch', 'StepPhase', 'FootContacts', 'JointState', 'Imu',
           'JointTrajectory')


def _mutant(rng: random.Random, data: bytes) -> bytes:
    """One random corruption of ``data``: a cut, flipped bytes, an aligned uint32 (counts
    and lengths live there) set to an extreme, a header byte, or garbage after a header."""
    b = bytearray(data)
    k = rng.randrange(5)
    if k == 0:
        return bytes(b[:rng.randrange(len(b))])
    if k == 1:
        for _ in range(rng.randrange(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
    elif k == 2:
        p = 4 + (rng.randrange(len(b) - 7) & ~3)
        b[p:p + 4] = struct.pack('<I', rng.choice([0, 1, 2, 0x7FFFFFFF, 0xFFFFFFFF, len(b),
                                                   rng.randrange(1 << 32)]))
    elif k == 3:
        b[rng.randrange(2)] = rng.randrange(256)
    else:
        b = bytearray(b'\x00\x01\x00\x00' + rng.randbytes(rng.randrange(200)))
    return bytes(b)


@pytest.mark.parametrize('name', _FUZZED)
def test_reader_on_random_corruptions_agrees_with_rclpy(name: str) -> None:
    """3,000 seeded corruptions of each per-frame and batch type a node reads raw: the reader
    either refuses with a one-line CdrError or reads fields that rclpy's own deserializer
    reads identically from the same bytes (where rclpy can read them at all): never another
    exception, never a value rclpy would not give."""
    from rclpy.serialization import deserialize_message as rclpy_read
    from aibo_gait_ros import conversions as c
    msg = sample(name) if name in INTERFACES else _std_messages().get(name)
    fields = {'SensorBatch': c.SENSOR_BATCH_FIELDS, 'StepPhaseBatch': c.STEP_PHASE_BATCH_FIELDS,
              'StepPhase': c.STEP_PHASE_FIELDS, 'FootContacts': c.FOOT_CONTACTS_FIELDS,
              'JointState': c.JOINT_STATE_FIELDS, 'Imu': c.IMU_FIELDS,
              'JointTrajectory': ('header.stamp', 'joint_names', 'points')}[name]
    if msg is None:                     # Imu
        from sensor_msgs.msg import Imu
        msg = Imu()
        msg.linear_acceleration.z = 9.81
    reader = CdrReader(type(msg), fields)
    rng = random.Random(f'cdr-{name}')
    good = serialize_message(msg)
    refused = agreed = 0
    for _ in range(3000):
        data = _mutant(rng, good)
        try:
            view = reader.read(data)
        except CdrError as exc:
            assert clear_message(str(exc)), str(exc)
            refused += 1
            continue
        try:
            theirs = rclpy_read(data, type(msg))
        except Exception:    # noqa: BLE001 - rclpy refuses with plain RuntimeErrors
            continue         # (it reads every field: a corruption after the ones read)
        for f in fields:
            _same_field(view, theirs, f)
        agreed += 1
    # both outcomes occur: the corruptions are neither all fatal nor all harmless
    assert refused > 300 and agreed > 30, (refused, agreed)


def _same_field(view, msg, path: str) -> None:
    got, want = view, msg
    for part in path.split('.'):
        got, want = getattr(got, part), getattr(want, part)
    if hasattr(want, 'get_fields_and_field_types'):
        _same(got, want)
    elif isinstance(want, (str, bool, int, float)):
        assert got == want or (want != want and got != got), path      # NaN is NaN
    elif len(want) and hasattr(want[0], 'get_fields_and_field_types'):
        if hasattr(want[0], 'sec'):            # Time[]: flat (sec, nanosec, ...)
            assert tuple(got) == tuple(v for t in want for v in (t.sec, t.nanosec)), path
        else:
            assert len(got) == len(want), path
            for g, w in zip(got, want):
                _same(g, w)
    else:
        assert tuple(got) == pytest.approx(tuple(want), nan_ok=True), path


def test_sensor_batch_bytes_are_the_frames_and_read_back_field_for_field() -> None:
    """BatchMessages.serialize of 4 simulated frames: rclpy reads the bytes as a SensorBatch
    with each frame's stamp, angles, switches, accelerations, back switch and ground truth in
    frame order; the raw reader (stamps as a Time[] sequence) and the sensor_batch_* readers
    give the same arrays, and a shorter batch gets its own template."""
    from aibo_gait_ros.conversions import (SENSOR_BATCH_FIELDS, BatchMessages, batch_stamps,
                                           batch_stamps_ns, sensor_batch_accelerations,
                                           sensor_batch_angles, sensor_batch_back_switch,
                                           sensor_batch_contacts, sensor_batch_truth_twist)
    from aibo_gait_ros.core.sim import AiboSim, standing_pose
    from aibo_gait_ros.core.robot.config import load_robot
    from aibo_gait_ros.msg import SensorBatch
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=3)
    sim.reset(standing_pose(robot))
    frames = [sim.step(standing_pose(robot)) for _ in range(4)]
    stamps = [float_to_stamp(10.0 + f.stamp) for f in frames]
    out = BatchMessages(joint_names=JOINT_NAMES, legs=LEGS)
    msg = deserialize_message(out.serialize(frames, stamps), SensorBatch)
    assert [(s.sec, s.nanosec) for s in msg.stamps] == [(s.sec, s.nanosec) for s in stamps]
    assert msg.header.stamp == stamps[-1]
    assert list(msg.positions) == [v for f in frames for v in f.joint_positions.tolist()]
    assert list(msg.paw_contacts) == [bool(c) for f in frames for c in f.paw_contacts]
    assert list(msg.truth_twist) == [v for f in frames for v in f.truth.twist.tolist()]
    view = CdrReader(SensorBatch, SENSOR_BATCH_FIELDS).read(out.serialize(frames, stamps))
    assert batch_stamps_ns(view) == batch_stamps_ns(msg)
    assert batch_stamps(view) == [s.sec + s.nanosec * 1e-9 for s in stamps]
    q = sensor_batch_angles(view, JOINT_NAMES)
    np.testing.assert_array_equal(q, np.array([f.joint_positions for f in frames]))
    np.testing.assert_array_equal(sensor_batch_angles(view, ['rh_knee', 'lf_rotator']),
                                  q[:, [JOINT_NAMES.index('rh_knee'), 0]])
    c = sensor_batch_contacts(view, LEGS)
    np.testing.assert_array_equal(c, np.array([f.paw_contacts for f in frames]))
    np.testing.assert_array_equal(sensor_batch_accelerations(view),
                                  np.array([f.acceleration for f in frames]))
    np.testing.assert_array_equal(sensor_batch_back_switch(view),
                                  [bool(f.back_switch) for f in frames])
    np.testing.assert_array_equal(sensor_batch_truth_twist(view),
                                  np.array([f.truth.twist for f in frames]))
    short = deserialize_message(out.serialize(frames[:1], stamps[:1]), SensorBatch)
    assert len(short.stamps) == 1 and len(short.positions) == 12


def test_command_and_phase_batches_round_trip() -> None:
    """EngineMessages.command_batch: a JointTrajectory whose point k is frame k's targets at
    time_from_start k × 8 ms, read back by joint_trajectory_to_commands; phase_batch: each
    frame's StepPhase values, read back by step_phase_batch_to_samples."""
    from trajectory_msgs.msg import JointTrajectory

    from aibo_gait_ros.conversions import (joint_trajectory_to_commands,
                                           step_phase_batch_to_samples)
    from aibo_gait_ros.msg import StepPhaseBatch
    eng = EngineMessages(JOINT_NAMES)
    targets = [[0.01 * k + 0.1 * i for i in range(12)] for k in range(3)]
    stamp = float_to_stamp(12.5)
    msg = deserialize_message(eng.command_batch(targets, stamp=stamp), JointTrajectory)
    first, qs = joint_trajectory_to_commands(msg, JOINT_NAMES)
    assert first == 12_500_000_000 and qs == targets
    assert [p.time_from_start.nanosec for p in msg.points] == [0, 8_000_000, 16_000_000]
    outs = [SimpleNamespace(gait_id='g' * (k + 1), step_index=k, phase=0.25 * k,
                            step_start=k == 0, requested=(0.6, 0.0, 0.1 * k),
                            executed=(0.3, 0.0, 0.05 * k)) for k in range(3)]
    stamps = [float_to_stamp(12.5 + 0.008 * k) for k in range(3)]
    one = deserialize_message(eng.phase_batch(outs[:1], stamps[:1]), StepPhaseBatch)
    assert (list(one.gait_ids), list(one.step_index)) == (['g'], [0])   # a batch of one frame
    data = eng.phase_batch(outs, stamps)
    samples = step_phase_batch_to_samples(deserialize_message(data, StepPhaseBatch))
    # the template's bytes decode to rclpy's message and are as long as rclpy's bytes (rclpy
    # leaves alignment padding uninitialised, so the bytes themselves may differ there)
    want = StepPhaseBatch(stamps=stamps, gait_ids=[o.gait_id for o in outs],
                          step_index=[o.step_index for o in outs],
                          phase=[o.phase for o in outs], step_start=[o.step_start for o in outs],
                          requested=[v for o in outs for v in o.requested],
                          executed=[v for o in outs for v in o.executed])
    want.header.stamp = stamps[0]
    from rclpy.serialization import serialize_message
    assert deserialize_message(data, StepPhaseBatch) == want
    assert len(data) == len(serialize_message(want))
    assert [s.gait_id for s in samples] == ['g', 'gg', 'ggg']
    assert [s.step_start for s in samples] == [True, False, False]
    assert [s.stamp for s in samples] == [t.sec + t.nanosec * 1e-9 for t in stamps]
    np.testing.assert_array_equal(samples[2].requested, (0.6, 0.0, 0.2))
