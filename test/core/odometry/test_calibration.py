"""Odometry calibration: the gains by hand, the file, the estimator using it, and on the simulator."""
from __future__ import annotations

import math

import numpy as np
import pytest
from odostreams import phases, run, trot

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry.pose import turned
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.pose import calibrated_twist
from aibo_gait_ros.core.odometry.calibration import (OdometryCalibration, fit_calibration,
                                                     load_calibration, merge_samples,
                                                     save_calibration)

#: the hind feet alone (these synthetic walks have no front legs): the exact variant moves odom
HIND_FEET = OdometryConfig(odom_source='exact')


def _samples(measured, truth, duration=None, executed=None):
    m = np.asarray(measured, dtype=float)
    return {'measured': m, 'truth': np.asarray(truth, dtype=float),
            'executed': np.asarray(m if executed is None else executed, dtype=float),
            'duration': np.full(len(m), 0.64) if duration is None else np.asarray(duration)}


def test_gains_recover_a_known_per_axis_error():
    """Odometry reading x 1.05, y 0.85, θ 0.80 of the truth → gains 1/1.05, 1/0.85, 1/0.8,
    residual variance 0 (the numbers are the test's own, exact by construction)."""
    truth = np.array([[0.3, 0.0, 0.0], [0.0, 0.15, 0.05], [0.0, 0.0, 1.2], [0.2, 0.1, 0.6]])
    measured = truth * [1.05, 0.85, 0.80]
    cal = fit_calibration(_samples(measured, truth), robot='ers7', gait='g')
    np.testing.assert_allclose(cal.scale, [1 / 1.05, 1 / 0.85, 1 / 0.8], rtol=1e-12)
    np.testing.assert_allclose(cal.twist_variance, 1e-8)    # floor of a perfect fit
    assert cal.steps == 4


def test_gain_is_the_duration_weighted_least_squares_fit():
    """Two x readings 0.2 (truth 0.22, 1 s) and 0.3 (truth 0.30, 3 s):
    g = (1·0.2·0.22 + 3·0.3·0.30) / (1·0.04 + 3·0.09) = 0.314 / 0.31; residual variance
    Σw(t − g m)² / Σw by hand."""
    m = [[0.2, 0.0, 0.0], [0.3, 0.0, 0.0]]
    t = [[0.22, 0.0, 0.0], [0.30, 0.0, 0.0]]
    samples = _samples(m + m[:1], t + t[:1], duration=[1.0, 3.0, 0.0])
    cal = fit_calibration(samples, robot='ers7', gait='g')
    g = 0.314 / 0.31
    assert cal.scale[0] == pytest.approx(g, rel=1e-12)
    var = (1.0 * (0.22 - g * 0.2) ** 2 + 3.0 * (0.30 - g * 0.3) ** 2) / 4.0
    assert cal.twist_variance[0] == pytest.approx(var, rel=1e-9)
    assert cal.scale[1] == 1.0 and cal.scale[2] == 1.0     # never moved along y, θ


def test_executed_turn_rate_gets_its_own_gain():
    """The executed turn rate (1.0 and -1.0 rad/s, truth +-1.25) gets gain 1.25, the feet's
    (reading 0.8 of the truth) 1/0.8; with heading_source 'executed' the theta residual is 0."""
    truth = np.array([[0.0, 0.0, 1.25], [0.0, 0.0, -1.25], [0.3, 0.0, 0.0]])
    measured = truth * [1.0, 1.0, 0.8]
    executed = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.3, 0.0, 0.0]])
    cal = fit_calibration(_samples(measured, truth, executed=executed), robot='ers7',
                          gait='g', heading_source='executed')
    assert cal.executed_turn_gain == pytest.approx(1.25, rel=1e-12)
    assert cal.scale[2] == pytest.approx(1 / 0.8, rel=1e-12)
    assert cal.twist_variance[2] == pytest.approx(1e-8)
    assert cal.apply().heading_source == 'executed'


def test_odometry_that_runs_against_the_truth_is_refused():
    """A negative gain (the odometry's sign is wrong) is an error with the axis named."""
    truth = np.array([[0.3, 0, 0], [0.2, 0, 0], [0.25, 0, 0]])
    with pytest.raises(OdometryError, match='gain of x'):
        fit_calibration(_samples(-truth, truth), robot='ers7', gait='g')
    with pytest.raises(OdometryError, match='at least 3'):
        fit_calibration(_samples(truth[:2], truth[:2]), robot='ers7', gait='g')


def test_merge_concatenates():
    a = _samples([[0.1, 0, 0]], [[0.1, 0, 0]])
    b = _samples([[0.2, 0, 0], [0.3, 0, 0]], [[0.2, 0, 0], [0.3, 0, 0]])
    assert merge_samples([a, b])['measured'].shape == (3, 3)


def test_file_round_trip_and_bad_files(tmp_path):
    cal = OdometryCalibration(robot='ers7', gait='ers7_initial', heading_source='blend',
                              scale=(0.95, 1.17, 1.22), executed_turn_gain=1.3,
                              twist_variance=(1e-4, 4e-4, 0.01), steps=240,
                              truth='tape measure')
    back = load_calibration(save_calibration(cal, tmp_path / 'c.yaml'))
    assert back == cal
    (tmp_path / 'bad.yaml').write_text('scale: {x: 1.0, y: -2, theta: 1}\n')
    with pytest.raises(OdometryError, match='positive'):
        load_calibration(tmp_path / 'bad.yaml')
    (tmp_path / 'none.yaml').write_text('robot: ers7\n')
    with pytest.raises(OdometryError, match='no "scale"'):
        load_calibration(tmp_path / 'none.yaml')
    with pytest.raises(OdometryError, match='cannot read'):
        load_calibration(tmp_path / 'missing.yaml')
    (tmp_path / 'src.yaml').write_text('scale: [1, 1, 1]\nheading_source: compass\n')
    with pytest.raises(OdometryError, match='heading_source'):
        load_calibration(tmp_path / 'src.yaml')
    (tmp_path / 'g.yaml').write_text('scale: [1, 1, 1]\nexecuted_turn_gain: fast\n')
    with pytest.raises(OdometryError, match='executed_turn_gain'):
        load_calibration(tmp_path / 'g.yaml')


def test_config_rejects_bad_gains():
    for scale in ((1.0, 1.0), (1.0, math.nan, 1.0), (0.0, 1.0, 1.0)):
        with pytest.raises(OdometryError, match='scale'):
            OdometryConfig(scale=scale)
    with pytest.raises(OdometryError, match='heading_blend'):
        OdometryConfig(heading_blend=0.0)
    with pytest.raises(OdometryError, match='executed_turn_gain'):
        OdometryConfig(executed_turn_gain=-1.0)


def test_estimator_applies_the_gains_to_odom_only():
    """With scale (2, 1, 1) the odom pose of a straight walk doubles; step results stay raw."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=4)
    plain = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    scaled = run(OdometryEstimator(OdometryConfig(odom_source='exact', scale=(2.0, 1.0, 1.0))), stamps, pl, pr,
                 cl, cr, phases(stamps, 60, twist))
    assert plain[-1].odom.pose[0] > 0.3
    assert scaled[-1].odom.pose[0] == pytest.approx(2 * plain[-1].odom.pose[0], rel=1e-9)
    np.testing.assert_array_equal(scaled[-1].step.measured_exact, plain[-1].step.measured_exact)


def test_executed_heading_replaces_the_feet_turn_rate():
    """heading_source 'executed': the feet measure a turn the engine did not execute (the
    synthetic robot turns at 0.5 rad/s, the executed request says 0.2) → odom turns at 0.2."""
    twist = (0.3, 0.0, 0.5)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=4)
    cfg = OdometryConfig(odom_source='exact', heading_source='executed')
    ups = run(OdometryEstimator(cfg), stamps, pl, pr, cl, cr,
              phases(stamps, 60, twist, executed=(0.3, 0.0, 0.2)))
    assert ups[-1].odom.twist[2] == pytest.approx(0.2, rel=1e-12)
    assert ups[-1].step.measured_exact[2] == pytest.approx(0.5, rel=1e-3)
    out, _ = calibrated_twist(cfg, np.array([0.3, 0.0, 0.5]), np.array([0.3, 0.0, math.nan]))
    assert out[2] == 0.5    # no executed turn rate: the measured one stays


def test_blend_follows_the_executed_turn_rate_plus_the_feet_disagreement():
    """heading_source 'blend', k = 0.2: the feet see 0.5 rad/s, the engine executed 0.2, so
    after n valid steps odom turns at 0.2 + d (1 - 0.8^n), d the feet's disagreement (the
    low-pass of OdometryConfig.heading_blend, by hand)."""
    twist = (0.3, 0.0, 0.5)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=6)
    ups = run(OdometryEstimator(OdometryConfig(odom_source='exact', heading_source='blend')), stamps, pl, pr, cl,
              cr, phases(stamps, 60, twist, executed=(0.3, 0.0, 0.2)))
    valid = [u for u in ups if u.step.valid]
    assert len(valid) >= 4 and len(valid) == len(ups)
    bias = 0.0
    for u in valid:
        bias = 0.8 * bias + 0.2 * (u.step.measured_exact[2] - 0.2)
        assert u.odom.twist[2] == pytest.approx(0.2 + bias, rel=1e-12)
    assert valid[-1].odom.twist[2] == pytest.approx(0.2 + 0.3 * (1 - 0.8 ** len(valid)),
                                                    rel=2e-3)


def test_turned_counts_more_than_half_a_turn():
    """6 rad of turning, sampled at 0.016 rad per frame and wrapped to (−π, π]: 6 rad, not
    6 − 2π (the bug this replaced: a 2 rad/s turn read −0.85 rad/s over a 3 s window)."""
    yaw = np.arange(0.0, 6.0 + 1e-9, 0.016)
    wrapped = np.remainder(yaw + math.pi, 2 * math.pi) - math.pi
    assert turned(wrapped) == pytest.approx(yaw[-1], abs=1e-9)
    assert turned(-wrapped) == pytest.approx(-yaw[-1], abs=1e-9)
    assert turned(np.array([1.0])) == 0.0


@pytest.mark.slow
def test_calibration_generalises_to_a_fresh_seed_on_the_simulator():
    """Gains fitted on seed 1 walks of the ERS-7 start gait reduce the held-out sideways
    error on seed 0 (uncalibrated: the exact variant reads about 0.83 of the true sideways
    speed)."""
    from aibo_gait_ros.bench.odometry import run_one
    from aibo_gait_ros.core.trial.calibration import calibrate
    from aibo_gait_ros.core.paths import config_dir
    from aibo_gait_ros.core.schema import load_gait
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    cal = calibrate('ers7', gait, seeds=(1,), odom_source='exact')
    assert cal.steps > 50 and cal.scale[1] > 1.05       # sideways under-read, corrected up
    r = run_one('ers7', 'ers7_initial', (0.0, 0.3, 0.0), seed=0, cals={'exact_cal': cal})
    assert r['exact_cal']['distance_error_pct'] < r['exact']['distance_error_pct']


def test_cross_terms_recover_a_crab_and_a_turn_while_walking_sideways():
    """Truth built by hand from the measured speeds: x = 0.97·x + 0.01·y, y = 0.9·y + 0.07·x
    (a gait that crabs 7 % of its forward speed, as the simulated ERS-7 does), θ = 0.95·θ −
    1.3·y (it turns while it walks sideways): the cross fit gives exactly these gains and
    terms, residual 0; without ``cross`` only the gains are fitted and the residual is not 0."""
    rng = np.random.default_rng(3)
    m = rng.uniform(-0.3, 0.3, size=(12, 3))
    t = np.stack([0.97 * m[:, 0] + 0.01 * m[:, 1], 0.9 * m[:, 1] + 0.07 * m[:, 0],
                  0.95 * m[:, 2] - 1.3 * m[:, 1]], axis=1)
    cal = fit_calibration(_samples(m, t), robot='ers7', gait='g', cross=True)
    np.testing.assert_allclose(cal.scale, (0.97, 0.9, 0.95), atol=1e-9)
    np.testing.assert_allclose(cal.cross, (0.01, 0.07, -1.3), atol=1e-9)
    assert max(cal.twist_variance) < 1e-7
    cfg = cal.apply()
    for mi, ti in zip(m, t):
        np.testing.assert_allclose(calibrated_twist(cfg, mi, mi)[0], ti, atol=1e-9)
    plain = fit_calibration(_samples(m, t), robot='ers7', gait='g')
    assert plain.cross == (0.0, 0.0, 0.0) and plain.twist_variance[1] > 1e-5


def test_cross_terms_survive_the_file_and_bad_ones_are_refused(tmp_path):
    cal = OdometryCalibration(robot='ers7', gait='ers7_initial', odom_source='rigid',
                              scale=(0.976, 0.888, 0.970), cross=(-0.005, 0.038, -1.34))
    back = load_calibration(save_calibration(cal, tmp_path / 'c.yaml'))
    assert back == cal
    assert 'y_from_x: 0.038' in (tmp_path / 'c.yaml').read_text()
    (tmp_path / 'old.yaml').write_text('scale: [1, 1, 1]\n')
    assert load_calibration(tmp_path / 'old.yaml').cross == (0.0, 0.0, 0.0)
    (tmp_path / 'bad.yaml').write_text('scale: [1, 1, 1]\ncross: {y_from_x: lots}\n')
    with pytest.raises(OdometryError, match='cross'):
        load_calibration(tmp_path / 'bad.yaml')
    (tmp_path / 'big.yaml').write_text('scale: [1, 1, 1]\ncross: {y_from_x: 40}\n')
    with pytest.raises(OdometryError, match='cross'):
        load_calibration(tmp_path / 'big.yaml')


def test_slip_correction_is_the_nearest_entries_and_fades_far_from_them():
    """One entry at executed (0.3, 0, 0) with correction (−0.01, 0.01, 0): at that request
    the correction is the entry's exactly (w = 1); 0.3 m/s sideways of it (6 widths in x and y)
    it is below 1e-12 (w = e^−36); two equal entries give the same (Σw = 2, divided by 2); a
    request half a width away in x gets e^−1/8 of it; a NaN request, none."""
    from aibo_gait_ros.core.odometry.pose import slip_correction
    width = (0.05, 0.05, 0.3)
    entry = (0.3, 0.0, 0.0, -0.01, 0.01, 0.0)
    np.testing.assert_allclose(slip_correction([entry], width, (0.3, 0, 0)), entry[3:])
    assert np.abs(slip_correction([entry], width, (0.0, 0.3, 0.0))).max() < 1e-12
    np.testing.assert_allclose(slip_correction([entry, entry], width, (0.3, 0, 0)), entry[3:])
    np.testing.assert_allclose(slip_correction([entry], width, (0.325, 0, 0)),
                               np.array(entry[3:]) * math.exp(-0.125))
    assert not slip_correction([entry], width, (math.nan, 0, 0)).any()
    assert not slip_correction([], width, (0.3, 0, 0)).any()


def _walk_samples():
    """Three motions, 4 identical steps each (the numbers are the simulated ERS-7's rigid fit,
    rounded: forward, sideways, turning), and the forward walk once more as a second seed."""
    walks = [((0.31, 0.0, 0.0), (0.284, 0.0, 0.0), (0.294, 0.021, 0.003)),
             ((0.005, 0.163, 0.26), (0.0, 0.125, 0.0), (0.011, 0.152, 0.056)),
             ((0.006, 0.045, 1.3), (0.0, 0.0, 0.94), (0.01, 0.035, 1.25)),
             ((0.31, 0.0, 0.0), (0.284, 0.0, 0.0), (0.294, 0.021, 0.003))]
    m, e, t, k = [], [], [], []
    for i, (mi, ei, ti) in enumerate(walks):
        for _ in range(4):
            m.append(mi), e.append(ei), t.append(ti), k.append(i)
    s = _samples(m, t, executed=e)
    s['walk'] = np.array(k)
    return s


def test_the_slip_table_removes_what_the_gains_leave_per_motion():
    """Gains and cross terms cannot fit all three motions (the residual is not 0); the slip
    table then holds one entry per motion (the two forward walks merged: same request) and
    every step's calibrated twist is its truth within 1e-5 (the other entries are at least 4
    widths away: w ≤ e^−8 = 3.4e-4 of their corrections of ≤ 0.03)."""
    s = _walk_samples()
    lin = fit_calibration(s, robot='ers7', gait='g', cross=True)
    assert max(lin.twist_variance) > 1e-6
    cal = fit_calibration(s, robot='ers7', gait='g', cross=True, table=True)
    assert len(cal.slip_table) == 3
    cfg = cal.apply()
    for mi, ei, ti in zip(s['measured'], s['executed'], s['truth']):
        np.testing.assert_allclose(calibrated_twist(cfg, mi, ei)[0], ti, atol=1e-5)
    assert max(cal.twist_variance) == 1e-8      # the floor of fit_calibration


def test_the_slip_table_survives_the_file_and_a_bad_one_is_refused(tmp_path):
    cal = fit_calibration(_walk_samples(), robot='ers7', gait='g', odom_source='rigid',
                          cross=True, table=True)
    back = load_calibration(save_calibration(cal, tmp_path / 'c.yaml'))
    assert back == cal
    (tmp_path / 'bad.yaml').write_text('scale: [1, 1, 1]\nslip_table: [{executed: [0.3, 0]}]\n')
    with pytest.raises(OdometryError, match='slip_table'):
        load_calibration(tmp_path / 'bad.yaml')
    (tmp_path / 'short.yaml').write_text(
        'scale: [1, 1, 1]\nslip_table: [{executed: [0.3, 0], correction: [0, 0, 0]}]\n')
    with pytest.raises(OdometryError, match='slip_table'):
        load_calibration(tmp_path / 'short.yaml')
    with pytest.raises(OdometryError, match='slip_width'):
        OdometryConfig(slip_width=(0.05, 0.0, 0.3))


# -- a real robot's walks: step logs and measured end poses -------------------------------

@pytest.mark.parametrize('twist', [(0.3, 0.0, 0.0), (0.0, -0.15, 0.0), (0.3, 0.1, 0.5),
                                   (0.2, -0.05, -2.0), (0.0, 0.0, 2.0), (0.25, 0.02, 1e-12)])
def test_constant_twist_inverts_the_integration(twist):
    """The twist that ends at the pose core.odometry.pose.advance reaches in 7 s is that twist,
    for straight walks, curves of 3.5 rad and 14 rad turns alike."""
    from aibo_gait_ros.core.odometry.pose import advance
    from aibo_gait_ros.core.odometry.walks import constant_twist
    pose, _ = advance(np.zeros(3), np.array(twist), 7.0)
    got = constant_twist((pose[0], pose[1], twist[2] * 7.0), 7.0)
    np.testing.assert_allclose(got, twist, atol=1e-9)


def test_constant_twist_refuses_whole_circles_and_bad_numbers():
    from aibo_gait_ros.core.odometry.walks import constant_twist
    with pytest.raises(OdometryError, match='whole circles'):
        constant_twist((0.01, 0.0, 4 * math.pi), 8.0)
    with pytest.raises(OdometryError, match='finite end pose'):
        constant_twist((math.nan, 0.0, 0.0), 8.0)
    with pytest.raises(OdometryError, match='positive time'):
        constant_twist((1.0, 0.0, 0.0), 0.0)


def test_step_log_round_trip_keeps_nan_and_skips_a_cut_line(tmp_path):
    """step_record → JSON line → read_step_log gives the step back (NaN as null and back);
    a last line cut by a crash and a garbage line are named and skipped, the rest kept."""
    import json

    from aibo_gait_ros.core.odometry.steps import StepResult
    from aibo_gait_ros.core.odometry.step_log import read_step_log, step_record
    nan = np.full(3, math.nan)
    steps = [StepResult('g1', k, 0.5 * k, 0.5 * k + 0.5, 0.5, k != 1, '' if k != 1 else
                        'frame_gap: 2 frame(s) missing', np.array([0.2, 0.01, -0.1 * k]),
                        np.array([0.21, 0.0, 0.0]), np.array([0.22, 0.0, 0.05]),
                        np.array([0.3, 0.0, 0.0]), np.array([0.29, 0.0, 0.0]),
                        np.array([0.5, math.nan]), np.array([0.2, 0.0, math.nan]), nan)
             for k in range(3)]
    log = tmp_path / 'steps.jsonl'
    text = ''.join(json.dumps(step_record(s)) + '\n' for s in steps)
    log.write_text('not json\n' + text + text.splitlines()[0][:40])
    got, problems = read_step_log(log)
    assert len(got) == 3 and len(problems) == 2
    assert problems[0].startswith(f'{log}:1:') and problems[1].startswith(f'{log}:5:')
    for a, b in zip(got, steps):
        assert (a.gait_id, a.step_index, a.valid, a.reason) == (b.gait_id, b.step_index,
                                                                  b.valid, b.reason)
        for f in ('measured', 'measured_exact', 'measured_forearm', 'measured_rigid',
                  'executed', 'contact_fraction'):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    with pytest.raises(OdometryError, match='cannot read step log'):
        read_step_log(tmp_path / 'missing.jsonl')


def test_walks_file_reads_logs_relative_to_it_cuts_from_to_and_refuses_bad_ones(tmp_path):
    import json

    from aibo_gait_ros.core.odometry.steps import StepResult
    from aibo_gait_ros.core.odometry.step_log import step_record
    from aibo_gait_ros.core.odometry.walks import load_walks, walk_samples
    z = np.zeros(3)
    (tmp_path / 'logs').mkdir()
    (tmp_path / 'logs' / 'a.jsonl').write_text(''.join(
        json.dumps(step_record(StepResult('g', k, 0.5 * k, 0.5 * k + 0.5, 0.5, k != 3,
                                          '' if k != 3 else 'contact_chatter: x',
                                          np.array([0.2, 0.0, 0.0]), z, z, z,
                                          np.array([0.25, 0, 0]), np.zeros(2)))) + '\n'
        for k in range(8)))
    f = tmp_path / 'walks.yaml'
    f.write_text('robot: ers7\ngait: g\nwalks:\n'
                 '  - {log: logs/a.jsonl, moved: [0.9, 0.0, 0.0], from: 1.0, to: 3.0}\n'
                 '  - {log: logs/a.jsonl, moved: [1.0, 0.0, 0.0]}\n')
    labels, walks, problems = load_walks(f)
    assert labels == {'robot': 'ers7', 'gait': 'g'} and problems == []
    assert [s.step_index for s in walks[0].steps] == [2, 3, 4, 5]
    assert len(walks[1].steps) == 8
    mean, per_step = walk_samples(walks[1], odom_source='paper')
    # 7 valid steps of 0.5 s read 0.2 m/s; the truth ends 1.0 m ahead after 4 s: 0.25 m/s
    np.testing.assert_allclose(mean['measured'][0], (0.2, 0.0, 0.0))
    np.testing.assert_allclose(mean['truth'][0], (0.25, 0.0, 0.0))
    assert mean['duration'][0] == pytest.approx(3.5) and len(per_step['duration']) == 7
    with pytest.raises(OdometryError, match=r'cover 1\.50 s of 2\.00 s'):
        walk_samples(walks[0], odom_source='paper', min_valid=0.8)
    for text, match in (('walks: []\n', 'no "walks" list'),
                        ('walks:\n  - {log: logs/a.jsonl}\n', 'needs "log" and "moved"'),
                        ('walks:\n  - {log: logs/a.jsonl, moved: [1, 2]}\n', r'\[x, y, turn\]'),
                        ('walks:\n  - {log: logs/a.jsonl, moved: [1, x, 0]}\n', 'numbers')):
        f.write_text(text)
        with pytest.raises(OdometryError, match=match):
            load_walks(f)


@pytest.mark.slow
def test_measured_walks_calibrate_as_well_as_the_simulators_truth_per_step():
    """The ERS-7 start gait's calibration walks (seed 101), calibrated once from the
    simulator's per-step truth and once as a team would, from each walk's end pose only:
    the gains and cross terms agree within 0.02 (measured: the x gain 0.976 / 0.989, the
    rest within 0.005; docs/odometry.md), and on a held-out walk
    forward (seed 0) both read the distance within 5 % (measured 0.8 / 0.9 %) where the
    uncalibrated rigid fit is off by 8.9 % (bench odometry: 8.9–11.4 % over seeds)."""
    from aibo_gait_ros.bench.odometry import run_one
    from aibo_gait_ros.core.odometry.calibration import merge_samples
    from aibo_gait_ros.core.odometry.walks import calibrate_from_walks
    from aibo_gait_ros.core.trial.calibration import calibration_walks, step_samples, trial_walk
    from aibo_gait_ros.core.paths import config_dir
    from aibo_gait_ros.core.schema import load_gait
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    trials = calibration_walks('ers7', gait, seeds=(101,))
    per_step = fit_calibration(merge_samples(step_samples(t, odom_source='rigid')
                                             for t in trials), robot='ers7', gait='g',
                               odom_source='rigid', cross=True, table=True)
    walks = calibrate_from_walks([trial_walk(t, name=str(k)) for k, t in enumerate(trials)],
                                 robot='ers7', gait='g', odom_source='rigid', cross=True,
                                 table=True)
    assert walks.steps == per_step.steps and len(walks.slip_table) == len(trials)
    np.testing.assert_allclose(walks.scale, per_step.scale, atol=0.02)
    np.testing.assert_allclose(walks.cross, per_step.cross, atol=0.02)
    r = run_one('ers7', 'ers7_initial', (0.6, 0.0, 0.0), seed=0, pose_jitter=0.03,
                cals={'step': per_step, 'walks': walks})
    assert r['rigid']['distance_error_pct'] > 7.0
    assert r['step']['distance_error_pct'] < 5.0 and r['walks']['distance_error_pct'] < 5.0
    with pytest.raises(OdometryError, match='at least 3 walks'):
        calibrate_from_walks([trial_walk(t) for t in trials[:2]], robot='ers7', gait='g')


def _calibration_file(tmp_path, **changes):
    import yaml

    from aibo_gait_ros.core.odometry.calibration import save_calibration
    p = save_calibration(OdometryCalibration(robot='ers7', gait='g', scale=(1.1, 0.9, 1.0),
                                             steps=40), tmp_path / 'cal.yaml')
    data = yaml.safe_load(p.read_text())
    data.update(changes)
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize('changes, text, reason', [
    ({'steps': 'abc'}, None, "steps must be an integer, got 'abc'"),
    ({'steps': -4}, None, 'steps must not be negative'),
    ({'robot': ['ers7']}, None, 'robot must be a string'),
    ({'odom_source': 'compass'}, None, 'odom_source must be one of'),
    ({'executed_turn_gain': float('nan')}, None, 'executed_turn_gain must be a finite number'),
    ({'scale_x': 1.0}, None, "unknown key 'scale_x'"),
    ({}, bytes(range(128, 256)), 'not an odometry calibration: not UTF-8 text (byte 0)'),
    ({}, b'scale: {x: 1, y: 1, theta: 1}\nscale: {x: 2}\n', "key 'scale' given twice"),
])
def test_a_bad_calibration_file_is_one_line_naming_it(tmp_path, changes, text, reason):
    """``steps: abc`` (it was a ValueError traceback), a negative step count, a label that is
    not a string, an unknown source (its message lacked the file), a NaN gain, an unknown
    key (it was ignored), a binary file (a UnicodeDecodeError traceback), a key given twice:
    each a one-line OdometryError naming the file."""
    from aibo_gait_ros.core.odometry.calibration import load_calibration
    p = _calibration_file(tmp_path, **changes)
    if text is not None:
        p.write_bytes(text)
    with pytest.raises(OdometryError) as err:
        load_calibration(p)
    msg = str(err.value)
    assert msg.startswith(f'{p}: ') and reason in msg and '\n' not in msg, msg


def test_a_binary_step_log_is_one_line_and_damaged_lines_are_counted(tmp_path):
    """A step log of binary junk is a one-line OdometryError naming it (it was a
    UnicodeDecodeError traceback); a log whose good steps are mixed with 20 damaged lines
    keeps the steps and names the first 5 damaged lines, then counts the other 15."""
    import json

    from aibo_gait_ros.core.odometry.step_log import MAX_PROBLEMS, read_step_log, step_record
    from aibo_gait_ros.core.odometry.steps import StepResult
    log = tmp_path / 'binary.jsonl'
    log.write_bytes(bytes(range(256)) * 16)
    with pytest.raises(OdometryError) as err:
        read_step_log(log)
    assert str(err.value).startswith(f'{log}: not a step log: no line is a step record')
    z = np.zeros(3)
    good = json.dumps(step_record(StepResult('g', 0, 0.0, 0.5, 0.5, True, '', z, z, z, z, z,
                                             np.zeros(2))))
    mixed = tmp_path / 'mixed.jsonl'
    mixed.write_bytes(good.encode() + b'\n' + b'\xff\xfe{\n' * 20 + good.encode() + b'\n')
    steps, problems = read_step_log(mixed)
    assert len(steps) == 2 and len(problems) == MAX_PROBLEMS + 1
    assert problems[0] == f'{mixed}:2: skipped, not a step record (not UTF-8 text (byte 0))'
    assert problems[-1] == f'{mixed}: 15 more lines skipped, not step records'


@pytest.mark.parametrize('settings, reason', [
    ({'scale': 'abc'}, 'scale must be a list'),
    ({'radius': 'x'}, "radius must be a number, got 'x'"),
    ({'debounce_frames': math.nan}, 'debounce_frames must be an integer'),
    ({'max_step_duration': math.inf}, 'max_step_duration must be a finite number'),
    ({'min_step_duration': 0.0}, 'need 0 < min_step_duration'),
    ({'twist_variance': (1.0, -1.0, 1.0)}, 'twist_variance must be three numbers >= 0'),
])
def test_odometry_settings_of_the_wrong_kind_are_odometry_errors(settings, reason):
    """Settings of the wrong type (they were TypeErrors and ValueErrors from a comparison or a
    float()), a NaN frame count and an endless step (they were accepted): OdometryError."""
    with pytest.raises(OdometryError, match=reason):
        OdometryConfig(**settings)
