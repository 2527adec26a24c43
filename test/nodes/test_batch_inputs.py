"""The odometry estimator and the fitness assessor on their default input, the batches.

A simulated walk goes in over DDS as the sensor bridge and the engine send it, sensor_batch
and step_phase_batch of four frames; what the nodes publish must be what the core computes
frame by frame on the same frames (test/core/test_batches.py shows that the core's batch and
frame inputs agree). Bad batches (arrays that do not fit their frames, stamps that do not
increase, a NaN angle, a missing joint) are logged and skipped, nothing else is lost.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from aibo_gait_ros.core.fitness.assessor import FitnessAssessor
from aibo_gait_ros.core.fitness.config import FitnessConfig, fitness_odometry_for
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.forearm import Forearms
from aibo_gait_ros.core.odometry.steps import FRAME_GAP
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS
from aibo_gait_ros.core.robot.kinematics import LegKinematics

BATCH = 4


@pytest.fixture(scope='module')
def trial():
    """6 s of the ERS-7 start gait walking forward on the simulator (noise on), no ROS."""
    from aibo_gait_ros.core.paths import config_dir
    from aibo_gait_ros.core.schema import load_gait
    from aibo_gait_ros.core.trial.walk import run_trial
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    return run_trial('ers7', gait, seconds=6.0, fitness_odometry=(), until_reported=0.0)


def _sensor_batch(trial, idx, bad: str | None = None):
    from aibo_gait_ros.conversions import float_to_stamp
    from aibo_gait_ros.msg import SensorBatch
    m = SensorBatch()
    m.stamps = [float_to_stamp(trial.stamps[i]) for i in idx]
    m.header.stamp = m.stamps[-1]
    m.joint_names = list(JOINT_NAMES)
    m.positions = [float(v) for i in idx for v in trial.joint_positions[i]]
    m.paw_names = list(LEGS)
    m.paw_contacts = [bool(c) for i in idx for c in trial.paw_contacts[i]]
    m.accelerations = [float(v) for i in idx for v in trial.acceleration[i]]
    m.back_switch = [bool(trial.back_switch[i]) for i in idx]
    if bad == 'short':                  # one angle too few for its frames
        m.positions = m.positions[:-1]
    elif bad == 'unordered':            # stamps not increasing inside the batch
        m.stamps = [m.stamps[1], m.stamps[0], *m.stamps[2:]]
    elif bad == 'nan':                  # frame 2 of the batch: a hind knee NaN
        m.positions[2 * 12 + JOINT_NAMES.index('rh_knee')] = math.nan
    elif bad == 'no_hind':              # the rh joints missing from joint_names
        keep = [k for k, n in enumerate(JOINT_NAMES) if not n.startswith('rh_')]
        m.joint_names = [JOINT_NAMES[k] for k in keep]
        m.positions = [float(trial.joint_positions[i][k]) for i in idx for k in keep]
    elif bad == 'acc_short':
        m.accelerations = m.accelerations[:-2]
    elif bad == 'acc_nan':
        m.accelerations[1] = math.nan
    return m


def _phase_batch(trial, idx):
    from aibo_gait_ros.conversions import float_to_stamp
    from aibo_gait_ros.msg import StepPhaseBatch
    m = StepPhaseBatch()
    m.stamps = [float_to_stamp(trial.stamps[i]) for i in idx]
    m.header.stamp = m.stamps[0]
    ph = [trial.phases[i] for i in idx]
    m.gait_ids = [p.gait_id for p in ph]
    m.step_index = [int(p.step_index) for p in ph]
    m.phase = [float(p.phase) for p in ph]
    m.step_start = [bool(p.step_start) for p in ph]
    m.requested = [float(v) for p in ph for v in p.requested]
    m.executed = [float(v) for p in ph for v in p.executed]
    return m


def _as_received(trial):
    """The trial's stamps and phase samples as a node reads them from a message (the stamp
    through builtin_interfaces/Time and back: the nearest nanosecond)."""
    from aibo_gait_ros.conversions import float_to_stamp, stamp_to_float
    stamps = [stamp_to_float(float_to_stamp(t)) for t in trial.stamps]
    return stamps, [dataclasses.replace(p, stamp=t) for p, t in zip(trial.phases, stamps)]


def _core_steps(trial, skipped=frozenset()):
    """The core frame by frame, without the frames in ``skipped``."""
    kin = LegKinematics(trial.robot)
    feet, forearms = HindFeet(kin.forward), Forearms(kin)
    est = OdometryEstimator(None, forearms)
    ups = []
    stamps, phases = _as_received(trial)
    for i, t in enumerate(stamps):
        if i not in skipped:
            q = trial.joint_positions[i]
            ups += est.add_positions(t, *feet.positions(q), forearms.angles(q))
            ups += est.add_contacts(t, trial.paw_contacts[i, 2], trial.paw_contacts[i, 3])
        ups += est.add_phase(phases[i])
    return ups


class _Player:
    """Publishes a trial as the bridge (sensor_batch) and the engine (step_phase_batch) do."""

    def __init__(self, ros, name: str):
        from rclpy.qos import QoSProfile

        from aibo_gait_ros.msg import SensorBatch, StepOdometry, StepPhaseBatch
        self.ros = ros
        n = ros.node(name)
        deep = QoSProfile(depth=2000)
        self.sensor = n.create_publisher(SensorBatch, 'sensor_batch', deep)
        self.phase = n.create_publisher(StepPhaseBatch, 'step_phase_batch', deep)
        self.step_pub = n.create_publisher(StepOdometry, 'step_odometry', deep)
        self.node = n

    def wait_connected(self, proc, pubs):
        ok = self.ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs),
                                 20.0)
        assert ok, proc.output()

    def play(self, trial, bad: dict[int, str] | None = None, steps=None):
        """Batches of BATCH frames (``bad``: batch number → corruption); with ``steps`` (core
        StepResults by end stamp) each step's result after the batch that passes its end."""
        from aibo_gait_ros.conversions import step_result_to_msg
        bad = bad or {}
        pending = list(steps or [])
        n = len(trial.stamps)
        for k, a in enumerate(range(0, n, BATCH)):
            idx = list(range(a, min(a + BATCH, n)))
            self.sensor.publish(_sensor_batch(trial, idx, bad.get(k)))
            self.phase.publish(_phase_batch(trial, idx))
            while pending and pending[0].end <= trial.stamps[idx[-1]]:
                self.step_pub.publish(step_result_to_msg(pending.pop(0)))
            deadline = time.monotonic() + 0.006       # 1.5 ms a frame
            while time.monotonic() < deadline:
                self.ros.executor.spin_once(timeout_sec=0.001)


def test_estimator_on_batches_publishes_the_cores_steps(ros, start_node, trial):
    """input batch (the default): every StepOdometry equals the core's frame-by-frame step,
    bit for bit; the bad batches are logged with their reason and skipped — a whole batch
    for wrong lengths, unordered stamps or a missing joint, the one frame with a NaN — and
    their steps close as frame_gap."""
    from aibo_gait_ros.conversions import msg_to_step_result
    from aibo_gait_ros.msg import StepOdometry
    proc = start_node('odometry_estimator')
    p = _Player(ros, 'batch_odometry_driver')
    got: list = []
    sub = p.node.create_subscription(StepOdometry, 'step_odometry', got.append, 2000)
    p.wait_connected(proc, [p.sensor, p.phase])
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0, 10.0)
    # in the middle of steps 1, 3, 5 and 7 (steps of 81 frames, 0.648 s)
    bad = {30: 'short', 70: 'unordered', 111: 'nan', 151: 'no_hind'}
    skipped = set()
    for k, kind in bad.items():
        frames = range(k * BATCH, k * BATCH + BATCH)
        skipped |= {k * BATCH + 2} if kind == 'nan' else set(frames)
    expected = _core_steps(trial, skipped)
    assert len(expected) >= 8
    p.play(trial, bad)
    assert ros.spin_until(lambda: len(got) >= len(expected), 20.0), proc.output()
    ros.spin_for(0.3)
    assert len(got) == len(expected)
    for msg, u in zip(got, expected):
        s = msg_to_step_result(msg)
        assert (s.gait_id, s.step_index, s.reason, s.valid) == (
            u.step.gait_id, u.step.step_index, u.step.reason, u.step.valid)
        for f in ('measured', 'measured_swing', 'measured_exact', 'measured_forearm',
                  'measured_rigid', 'requested', 'executed', 'contact_fraction'):
            np.testing.assert_array_equal(getattr(s, f), getattr(u.step, f), err_msg=f)
    # one frame_gap step per corrupted batch: they lie in four different steps
    assert sum(u.step.reason_code == FRAME_GAP for u in expected) == 4
    out = proc.output()
    assert 'positions for 4 frames of 12 (want 48)' in out, out
    assert 'stamps not increasing' in out
    assert 'a hind joint angle is not finite' in out
    assert 'rh_rotator, rh_abductor, rh_knee missing' in out
    assert proc.alive()


def test_assessor_on_batches_reports_what_the_core_reports(ros, start_node, trial):
    """input batch: the assessor reads step_phase_batch and the accelerations of
    sensor_batch; its report equals the core's sample by sample on the same frames, with a
    batch of wrong length and one with a NaN acceleration logged and skipped (the core
    misses the same samples)."""
    from aibo_gait_ros.conversions import stamp_to_float
    from aibo_gait_ros.msg import FitnessReport
    proc = start_node('fitness_assessor')
    p = _Player(ros, 'batch_fitness_driver')
    reports: list = []
    sub = p.node.create_subscription(FitnessReport, 'fitness', reports.append, 50)
    p.wait_connected(proc, [p.sensor, p.phase, p.step_pub])
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0, 10.0)
    steps = sorted((u.step for u in _core_steps(trial)), key=lambda s: s.end)
    bad = {60: 'acc_short', 150: 'acc_nan'}
    a = FitnessAssessor(FitnessConfig(fitness_odometry=fitness_odometry_for('ers7')))
    want, pending = [], list(steps)
    lost = set(range(60 * BATCH, 61 * BATCH)) | {150 * BATCH}
    stamps, phases = _as_received(trial)
    for i, t in enumerate(stamps):
        want += a.on_phase(phases[i])
        if i not in lost:
            want += a.on_imu(t, trial.acceleration[i])
        while pending and pending[0].end <= t:
            want += a.on_step(pending.pop(0))
    assert [r.status for r in want] == ['ok']
    p.play(trial, bad, steps=steps)
    assert ros.spin_until(lambda: len(reports) >= 1, 20.0), proc.output()
    ros.spin_for(0.3)
    assert len(reports) == 1
    m, r = reports[0], want[0]
    assert (m.gait_id, m.status, m.valid, m.steps_assessed) == (r.gait_id, r.status, r.valid,
                                                                 r.steps_assessed)
    assert stamp_to_float(m.header.stamp) == pytest.approx(r.stamp, abs=1e-9)
    assert (m.fitness, m.error, m.vibration) == (r.fitness, r.error, r.vibration)
    out = proc.output()
    assert 'accelerations for 4 frames of 3 (want 12)' in out, out
    assert '1 sensor_batch frame(s): acceleration is not finite' in out
    assert proc.alive()
