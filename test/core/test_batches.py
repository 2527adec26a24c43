"""The consumers' batch inputs give what their per-frame inputs give for the same frames.

The learn graph feeds the odometry estimator and the fitness assessor whole sensor batches
(``add_frames``, ``add_phases``, ``on_phases``, ``on_imu_many``); a team's own stack feeds them
frame by frame. One simulated walk across the field end (a back-switch press, lift, turn and
release: the field protocol) is fed both ways; every step result, the odometry and every
fitness report must be identical, bit for bit.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aibo_gait_ros.core.fitness.assessor import FitnessAssessor
from aibo_gait_ros.core.fitness.config import FitnessConfig
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.forearm import Forearms
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.core.trial.walk import run_trial
from aibo_gait_ros.learn.truth import TruthSpeed

LH, RH = 2, 3            # the hind paws in LEGS order


@pytest.fixture(scope='module')
def walk():
    """11 s of the ERS-7 start gait from 1.3 m: it reaches the field end, is picked up,
    turned and put down (tests/core/trial/test_odometry_fitness_sim.py walks the same)."""
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    t = run_trial('ers7', gait, seconds=11.0, start=(1.3, 0.0, 0.0), fitness_odometry=(),
                  until_reported=0.0)
    assert any(p for _, p in t.pauses) and any(not p for _, p in t.pauses)
    return t


def _adapters():
    kin = LegKinematics(load_robot('ers7'))
    return HindFeet(kin.forward, ('lh', 'rh'), kin.forward_many), Forearms(kin)


def _batches(walk, size: int) -> list[np.ndarray]:
    """Frame indices in batches of ``size``, cut after each back-switch edge frame, as the
    sensor bridge cuts them (only frames a powered robot publishes)."""
    alive = np.flatnonzero(walk.alive)
    out, cur = [], []
    for i in alive:
        cur.append(i)
        edge = i > 0 and walk.back_switch[i] != walk.back_switch[i - 1]
        if len(cur) == size or edge:
            out.append(np.array(cur))
            cur = []
    if cur:
        out.append(np.array(cur))
    return out


def _same(a, b) -> None:
    """Two dataclass results equal field for field (arrays bit for bit, NaN equal to NaN)."""
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=f.name)
        elif isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), f.name
        else:
            assert x == y, f.name


def _per_frame(walk, feet, forearms):
    est = OdometryEstimator(OdometryConfig(), forearms)
    updates = []
    for i in np.flatnonzero(walk.alive):
        q = walk.joint_positions[i]
        left, right = feet.positions(q)
        updates += est.add_positions(walk.stamps[i], left, right, forearms.angles(q))
        updates += est.add_contacts(walk.stamps[i], walk.paw_contacts[i, LH],
                                    walk.paw_contacts[i, RH])
        updates += est.add_phase(walk.phases[i])
    return est, updates


@pytest.mark.parametrize('size', [1, 4, 16])
def test_odometry_from_batches_equals_frame_by_frame(walk, size):
    """add_frames + add_phases over batches of 1, 4 and 16 frames (the engine's phases of a
    batch after the bridge's frames, as the lock-step delivers them) give the same steps and
    the same odometry as add_positions / add_contacts / add_phase frame by frame."""
    feet, forearms = _adapters()
    ref, want = _per_frame(walk, feet, forearms)
    assert len(want) >= 15 and sum(u.step.valid for u in want) >= 10
    est = OdometryEstimator(OdometryConfig(), forearms)
    got = []
    for idx in _batches(walk, size):
        q = walk.joint_positions[idx]
        left, right = feet.positions_many(q)
        got += est.add_frames(walk.stamps[idx], left, right,
                              walk.paw_contacts[idx][:, [LH, RH]], forearms.angles_many(q))
        got += est.add_phases([walk.phases[i] for i in idx])
    assert len(got) == len(want)
    for a, b in zip(got, want):
        _same(a.step, b.step)
        _same(a.odom, b.odom)
    _same(est.state, ref.state)


def test_odometry_batches_out_of_order_fall_back_to_frames(walk):
    """A batch whose frames come back to front (or repeat a stamp) is stored frame by frame:
    the same steps as in order."""
    feet, forearms = _adapters()
    _, want = _per_frame(walk, feet, forearms)
    est = OdometryEstimator(OdometryConfig(), forearms)
    got = []
    batches = _batches(walk, 4)
    for k, idx in enumerate(batches):
        if k % 3 == 1:
            idx = idx[::-1]
        if k % 5 == 2:
            idx = np.concatenate([idx, idx[-1:]])      # the last frame twice
        q = walk.joint_positions[idx]
        left, right = feet.positions_many(q)
        got += est.add_frames(walk.stamps[idx], left, right,
                              walk.paw_contacts[idx][:, [LH, RH]], forearms.angles_many(q))
        got += est.add_phases([walk.phases[i] for i in sorted(set(idx))])
    assert [u.step.step_index for u in got] == [u.step.step_index for u in want]
    for a, b in zip(got, want):
        _same(a.step, b.step)


def test_fitness_from_batches_equals_sample_by_sample(walk):
    """on_phases + on_imu_many over batches of 4 (the pause applied after the batch that ends
    at the edge, as the bridge calls it) give the same reports as on_phase / on_imu sample by
    sample with the pause before the edge frame; the walk has a pickup, so one attempt is
    interrupted and the one after the release reports."""
    feet, forearms = _adapters()
    _, updates = _per_frame(walk, feet, forearms)
    steps = sorted((u.step for u in updates), key=lambda s: s.end)
    cfg = FitnessConfig(fitness_odometry='swing')

    def feed_steps(a, upto):
        out = []
        while pending[a] and steps[pending[a][0]].end <= upto:
            out += a.on_step(steps[pending[a].pop(0)])
        return out

    one, many = FitnessAssessor(cfg), FitnessAssessor(cfg)
    pending = {one: list(range(len(steps))), many: list(range(len(steps)))}
    want, got = [], []
    for i in np.flatnonzero(walk.alive):
        if i > 0 and walk.back_switch[i] != walk.back_switch[i - 1]:
            want += one.pause(bool(walk.back_switch[i]), stamp=walk.stamps[i])
        want += one.on_phase(walk.phases[i])
        want += one.on_imu(walk.stamps[i], walk.acceleration[i])
        want += feed_steps(one, walk.stamps[i])
    for idx in _batches(walk, 4):
        got += many.on_phases([walk.phases[i] for i in idx])
        got += many.on_imu_many(walk.stamps[idx], walk.acceleration[idx])
        got += feed_steps(many, walk.stamps[idx[-1]])
        i = idx[-1]
        if i > 0 and walk.back_switch[i] != walk.back_switch[i - 1]:
            got += many.pause(bool(walk.back_switch[i]), stamp=walk.stamps[i])
    assert [r.status for r in want] == ['ok'], want
    assert len(got) == len(want)
    for a, b in zip(got, want):
        _same(a, b)


def test_imu_batch_drops_what_sample_by_sample_drops():
    """Samples in a batch that are not newer than every sample kept before them (a late one
    after a newer one, a repeat) are dropped as on_imu drops them: stamps 0.1, 0.3, 0.2,
    0.3, 0.4 keep 0.1, 0.3, 0.4 either way."""
    cfg = FitnessConfig(fitness_odometry='swing')
    stamps = [0.1, 0.3, 0.2, 0.3, 0.4]
    acc = np.tile([0.0, 0.0, 9.81], (len(stamps), 1)) + np.arange(len(stamps))[:, None]
    one, many = FitnessAssessor(cfg), FitnessAssessor(cfg)
    for t, a in zip(stamps, acc):
        one.on_imu(t, a)
    many.on_imu_many(stamps, acc)
    assert many._imu_t == one._imu_t == [0.1, 0.3, 0.4]
    np.testing.assert_array_equal(np.array(many._imu_a), np.array(one._imu_a))


def test_ground_truth_from_batches_counts_the_frames_frame_by_frame_counts():
    """TruthSpeed.frames over batches (a gait change, a back-switch press and a release in
    the middle of batches) counts the same frames as frame() and switch() frame by frame;
    the means agree to rounding (numpy sums a stretch at once)."""
    rng = np.random.default_rng(5)
    n = 1301
    stamps = 10.0 + 0.008 * np.arange(n)
    gaits = ['a'] * 401 + ['b'] * 900
    pressed = np.zeros(n, dtype=bool)
    pressed[801:871] = True
    twists = rng.normal(0.3, 0.05, (n, 3))
    one, many = TruthSpeed(), TruthSpeed()
    want, got = [], []
    for k in range(n):
        one.switch(stamps[k], bool(pressed[k]))
        rec = one.frame(stamps[k], gaits[k], twists[k])
        if rec is not None:
            want.append(rec)
    for a in range(0, n, 4):
        got += many.frames(stamps[a:a + 4], gaits[a:a + 4], twists[a:a + 4], pressed[a:a + 4])
    want.append(one.flush())
    got.append(many.flush())
    assert [(r.gait_id, r.frames, r.start, r.end) for r in got] == \
        [(r.gait_id, r.frames, r.start, r.end) for r in want]
    # the 2 s (250-frame) transition after each take-over and each release, and the pressed
    # frames, do not count: a, frames 0-400: 151 (250-400); b, 401-1300: 150 (651-800) before
    # the press at 801, then from 871 + 250 = 1121 on: 180 (1121-1300)
    assert [r.frames for r in want] == [151, 330]
    for r, w in zip(got, want):
        np.testing.assert_allclose(r.speed, w.speed, rtol=1e-12)
