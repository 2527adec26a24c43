"""The front legs' cowling contact as a speed measurement (core.forearm_odometry)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.evaluate import as_fast_as_possible, run_trial, truth_speed
from aibo_gait_ros.core.forearm_odometry import DIAGONAL, forearm_speed
from aibo_gait_ros.core.kinematics import LegKinematics
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot import FRAME_DT, JOINT_NAMES, LEGS, load_robot
from aibo_gait_ros.core.schema import load_gait


@pytest.fixture(scope='module')
def kin():
    return LegKinematics(load_robot('ers7'))


def _pinned_front_leg(kin, leg: str, v: float, n: int = 10):
    """Angles (n, 12) of a front leg whose cowling point (the arc's lowest point at the first
    frame, a point fixed to the lower leg) stays on one floor point while the body moves
    forward at ``v`` m/s: a forearm that does not slide. From the kinematics' inverse."""
    q = np.zeros((n, 12))
    i = JOINT_NAMES.index(f'{leg}_rotator')
    start = np.array([0.10, 0.06 if leg == 'lf' else -0.06, -0.085])
    a0, ok = kin.inverse(leg, start)
    assert ok
    c = kin.cowling_point(leg, kin.lower_leg_inclination(leg, a0))
    start = kin.forward(leg, a0, c)
    for k in range(n):
        a, ok = kin.inverse(leg, start - np.array([v * k * FRAME_DT, 0.0, 0.0]), point=c)
        assert ok
        q[k, i:i + 3] = a
    return q


def test_a_forearm_that_does_not_slide_gives_the_body_speed(kin):
    """A front cowling point pinned to the floor while the body moves at 0.3 m/s reads
    0.3 m/s forward within 2 %. The measurement follows each frame's lowest point, which here
    moves along the arc from arc angle −0.24 to −0.42 rad as the leg turns, and reads 0.3009.
    It counts only while the diagonal hind switch is closed."""
    for leg in DIAGONAL:
        q = _pinned_front_leg(kin, leg, 0.3)
        t = np.arange(len(q)) * FRAME_DT
        paws = np.zeros((len(q), 4), dtype=bool)
        paws[:, LEGS.index(DIAGONAL[leg])] = True
        v = forearm_speed(kin, t, q, paws)
        assert v[0] == pytest.approx(0.3, rel=0.02) and abs(v[1]) < 0.006
        # the other diagonal's hind switch instead: that front leg (standing still) counts
        other = np.zeros_like(paws)
        other[:, LEGS.index(DIAGONAL['rf' if leg == 'lf' else 'lf'])] = True
        assert forearm_speed(kin, t, q, other)[0] == pytest.approx(0.0, abs=1e-12)


def test_no_diagonal_contact_is_nan_and_bad_shapes_raise(kin):
    t = np.arange(5) * FRAME_DT
    assert np.isnan(forearm_speed(kin, t, np.zeros((5, 12)), np.zeros((5, 4), bool))).all()
    with pytest.raises(ValueError, match='joints must be'):
        forearm_speed(kin, t, np.zeros((5, 11)), np.zeros((5, 4), bool))


def test_on_the_simulator_it_reads_near_the_true_speed(kin):
    """ERS-7 start gait, 5 s, window 2–5 s: within 15 % of the true speed (the 100
    perturbations of bench fitness-validity read 0.95–0.96 of the truth on average)."""
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    tr = run_trial('ers7', gait, seconds=5.0, request=as_fast_as_possible('ers7'),
                   fitness_odometry=())
    i0, i1 = int(round(2.0 / FRAME_DT)), int(round(5.0 / FRAME_DT))
    w = slice(i0, i1 + 1)
    v = forearm_speed(kin, tr.stamps[w], tr.joint_positions[w], tr.paw_contacts[w])
    true = truth_speed(tr, i0, i1)[0]
    assert math.isfinite(v[0]) and abs(v[0] / true - 1.0) < 0.15, (v, true)
