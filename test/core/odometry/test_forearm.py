"""The front legs' cowling contact as a speed measurement (core.odometry.forearm)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.trial.walk import run_trial, truth_speed
from aibo_gait_ros.core.odometry.forearm import DIAGONAL, FRONT_LEGS, Forearms, forearm_speed
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.steps import JointFrame, step_speeds
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot.config import FRAME_DT, JOINT_NAMES, LEGS, load_robot
from aibo_gait_ros.core.schema import load_gait
from odostreams import phases, trot

#: the hind feet alone (these synthetic walks have no front legs): the exact variant moves odom
HIND_FEET = OdometryConfig(odom_source='exact')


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


def _runs(gate: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], gate.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def _pinned_trot(kin, v: float, n_steps: int = 5, n: int = 60):
    """odostreams.trot at (v, 0, 0) plus front-leg angles (N, 2, 3): each forearm's cowling
    point pinned to the floor while its diagonal hind paw stands, the angles interpolated
    between those stances (a swing, which the gate ignores)."""
    stamps, pl, pr, cl, cr = trot((v, 0.0, 0.0), n_steps, n)
    front = np.zeros((len(stamps), 2, 3))
    for k, leg in enumerate(FRONT_LEGS):
        gate = cr if DIAGONAL[leg] == 'rh' else cl
        known = []
        for a, b in _runs(gate):
            start = np.array([0.10 + v * (b - a - 1) * FRAME_DT / 2,
                              0.06 if leg == 'lf' else -0.06, -0.085])
            a0, ok = kin.inverse(leg, start)
            assert ok
            c = kin.cowling_point(leg, kin.lower_leg_inclination(leg, a0))
            p0 = kin.forward(leg, a0, c)
            for j in range(a, b):
                q, ok = kin.inverse(leg, p0 - np.array([v * (j - a) * FRAME_DT, 0.0, 0.0]),
                                    point=c)
                assert ok
                front[j, k] = q
                known.append(j)
        for d in range(3):
            front[:, k, d] = np.interp(np.arange(len(stamps)), known, front[known, k, d])
    return stamps, pl, pr, cl, cr, front


def _feed(est, stamps, pl, pr, cl, cr, front, samples, without_front=()):
    out = []
    for i, t in enumerate(stamps):
        f = None if i in without_front else front[i]
        out += est.add_frame(JointFrame(float(t), pl[i], pr[i], bool(cl[i]), bool(cr[i]), f))
        out += est.add_phase(samples[i])
    return [u.step for u in out]


def test_the_estimator_puts_the_forearms_into_every_step(kin):
    """A synthetic trot at 0.25 m/s whose hind feet (odostreams) and forearms (pinned while
    their diagonal hind paw stands) both do not slide: every step's measured_forearm reads
    0.25 m/s within 2 % (as the pinned leg above), y within 5 mm/s; the swing_forearm choice is
    the mean of it and the swing odometry in x and y, with the swing odometry's θ."""
    stamps, pl, pr, cl, cr, front = _pinned_trot(kin, 0.25)
    samples = phases(stamps, 60, (0.25, 0.0, 0.0))
    steps = _feed(OdometryEstimator(OdometryConfig(odom_source='exact', ), Forearms(kin)), stamps, pl, pr, cl, cr,
                  front, samples)
    assert len(steps) == 4
    for st in steps:
        assert st.valid, st.reason
        assert st.measured_forearm[0] == pytest.approx(0.25, rel=0.02)
        assert abs(st.measured_forearm[1]) < 0.005 and math.isnan(st.measured_forearm[2])
        both = step_speeds(st, 'swing_forearm')
        np.testing.assert_allclose(both[:2], (st.measured_swing[:2] + st.measured_forearm[:2]) / 2)
        assert both[2] == st.measured_swing[2]
        np.testing.assert_array_equal(step_speeds(st, 'swing'), st.measured_swing)


def test_the_rigid_fit_over_hind_paws_and_forearms_reads_the_trot(kin):
    """The same pinned trot: no contact slides, so the rigid fit over the two hind stance
    paws and the two forearm contacts reads (0.25, 0, 0) m/s — within 2 % in x, 5 mm/s in y
    and 0.02 rad/s in θ (the pinned forearm's own reading above is within 2 %); the ``rigid``
    choice is it. Each forearm contact lies ahead of the hips (x > 0.05 m) on its own side."""
    stamps, pl, pr, cl, cr, front = _pinned_trot(kin, 0.25)
    samples = phases(stamps, 60, (0.25, 0.0, 0.0))
    steps = _feed(OdometryEstimator(OdometryConfig(odom_source='exact', ), Forearms(kin)), stamps, pl, pr, cl, cr,
                  front, samples)
    for st in steps:
        assert st.measured_rigid[0] == pytest.approx(0.25, rel=0.02), st.measured_rigid
        assert abs(st.measured_rigid[1]) < 0.005 and abs(st.measured_rigid[2]) < 0.02
        np.testing.assert_array_equal(step_speeds(st, 'rigid'), st.measured_rigid)
    contacts = Forearms(kin).contacts(stamps, front, cl, cr)
    assert [c[1][0] > 0.05 for c in contacts] == [True, True]
    assert contacts[0][1][1] > 0 > contacts[1][1][1]
    assert all(c[2] > 0 for c in contacts)


def test_a_frame_without_front_angles_leaves_only_its_step_without_forearms(kin):
    """The front angles missing in one frame of the second step (a joint_states without the
    front joints): that step's measured_forearm is NaN, its hind-feet speeds unchanged; without
    a Forearms adapter every step's is NaN."""
    stamps, pl, pr, cl, cr, front = _pinned_trot(kin, 0.25)
    samples = phases(stamps, 60, (0.25, 0.0, 0.0))
    full = _feed(OdometryEstimator(OdometryConfig(odom_source='exact', ), Forearms(kin)), stamps, pl, pr, cl, cr,
                 front, samples)
    holed = _feed(OdometryEstimator(OdometryConfig(odom_source='exact', ), Forearms(kin)), stamps, pl, pr, cl, cr,
                  front, samples, without_front={90})
    assert [bool(np.isnan(s.measured_forearm[0])) for s in holed] == [False, True, False, False]
    assert [bool(np.isnan(s.measured_rigid[0])) for s in holed] == [False, True, False, False]
    for a, b in zip(full, holed):
        np.testing.assert_array_equal(a.measured_swing, b.measured_swing)
        np.testing.assert_array_equal(a.measured_exact, b.measured_exact)
    plain = _feed(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, front, samples)
    assert all(np.isnan(s.measured_forearm).all() for s in plain)
    assert all(np.isnan(s.measured_rigid).all() for s in plain)


def test_step_speeds_refuses_an_unknown_choice():
    from aibo_gait_ros.core.errors import OdometryError
    with pytest.raises(OdometryError, match='odometry must be one of'):
        step_speeds(None, 'forearm')
    with pytest.raises(OdometryError):
        OdometryConfig(odom_source='paper_forearm')


def test_on_the_simulator_the_steps_forearms_read_near_the_true_speed(kin):
    """The same walk through run_trial's estimator: the duration-weighted mean of the window's
    steps' measured_forearm is within 20 % of the true speed over those steps (measured: 0.247
    against 0.294, 0.84; gated by the debounced switches it read 0.20, 0.68; the 100
    perturbations of bench fitness-validity read 0.95 of the truth on average);
    the swing_forearm fitness choice reports, and its measured x is the mean of the swing
    choice's and the forearms' (the same steps)."""
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    tr = run_trial('ers7', gait, seconds=5.0, request=as_fast_as_possible('ers7'),
                   fitness_odometry=('swing', 'swing_forearm'))
    inside = [s for s in tr.steps if s.start >= 2.0 - 1e-6 and s.end <= 5.0 + 1e-6 and s.valid]
    assert len(inside) >= 3          # steps of 0.64 s
    true = truth_speed(tr, int(round(inside[0].start / FRAME_DT)),
                       int(round(inside[-1].end / FRAME_DT)))[0]
    v = sum(s.measured_forearm[0] * s.duration for s in inside) / sum(s.duration for s in inside)
    assert abs(v / true - 1.0) < 0.20, (v, true)
    sw, both = tr.fitness['swing'][0], tr.fitness['swing_forearm'][0]
    assert both.status == 'ok' and both.steps_assessed == sw.steps_assessed
    fore = np.mean([s.measured_forearm[0] for s in inside if s.start >= both.window_start - 1e-6
                    and s.end <= both.window_end + 1e-6])
    assert both.measured_mean[0] == pytest.approx((sw.measured_mean[0] + fore) / 2, rel=1e-9)


def test_on_the_simulator_the_rigid_fit_holds_the_heading_and_calibrates_below_exact():
    """ERS-7 start gait walking forward 8 s (bench odometry's ers7_forward run, seed 0):
    the rigid fit's heading error is under half the exact variant's (bench, seeds 0/4/8:
    0.77/0.48/0.72 against 4.2/3.6/8.6 °/m), and its distance error is lower. Calibrated with
    cross terms on one training seed (101; the bench fits on 101–103), the held-out walk's
    distance error falls below the uncalibrated rigid fit's (bench: 8.9 → 4.2 % on seed 0):
    the crab of 7 % of the forward speed that no contact senses is the y-from-x term. With
    the slip table too it is within the issue's 5 %."""
    from aibo_gait_ros.bench.odometry import run_one
    from aibo_gait_ros.core.odometry.calibration import fit_calibration, merge_samples
    from aibo_gait_ros.core.trial.calibration import calibration_walks, step_samples
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    walks = calibration_walks('ers7', gait, seeds=(101,))
    samples = merge_samples(step_samples(t, odom_source='rigid') for t in walks)
    cal = fit_calibration(samples, robot='ers7', gait='ers7_initial', odom_source='rigid',
                          cross=True)
    table = fit_calibration(samples, robot='ers7', gait='ers7_initial', odom_source='rigid',
                            cross=True, table=True)
    assert 0.02 < cal.cross[1] < 0.06, cal.cross        # bench: 0.038
    assert len(table.slip_table) == 8                   # one entry per calibration motion
    r = run_one('ers7', 'ers7_initial', (0.6, 0.0, 0.0), seed=0, pose_jitter=0.03,
                cals={'rigid_cal': cal, 'rigid_table': table})
    assert r['rigid']['heading_error_deg_per_m'] < 0.5 * r['exact']['heading_error_deg_per_m']
    assert r['rigid']['distance_error_pct'] < r['exact']['distance_error_pct']
    assert r['rigid_cal']['distance_error_pct'] < r['rigid']['distance_error_pct'], r
    # the goal for walking straight, 5 % (bench, table fitted on 101–103: 0.4 %)
    assert r['rigid_table']['distance_error_pct'] < 5.0, r
