"""Proprioceptive odometry: the paper's equations by hand, the exact variant, the step estimator."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.formulas import (debounce_contacts, exact_speeds,
                                                  contact_velocity, ground_offset, measured_speeds,
                                                  rigid_motion, stance_runs, stance_stats,
                                                  swing_compensated_offset, trimmed_mean)
from aibo_gait_ros.core.odometry.steps import (CONTACT_CHATTER, FRAME_GAP, LOW_CONTACT, NO_CONTACT,
                                               JointFrame)
from odostreams import phases, run, trot

#: the hind feet alone (these synthetic walks have no front legs): the exact variant moves odom
HIND_FEET = OdometryConfig(odom_source='exact')

DT = 0.008

# ---------------------------------------------------------------------------------------------
# Eq. (1)
# ---------------------------------------------------------------------------------------------

def test_ground_offset_pure_forward():
    """Eq. (1): a stance foot moving back 10 mm a frame for 4 frame pairs has d = (−0.04, 0)."""
    p = [[0.00, 0.07], [-0.01, 0.07], [-0.02, 0.07], [-0.03, 0.07], [-0.04, 0.07]]
    np.testing.assert_allclose(ground_offset(p, [True] * 5), [-0.04, 0.0], atol=1e-15)


def test_ground_offset_partial_contact():
    """Eq. (1): only pairs with contact in both frames count (hand: pairs 0-1 and 3-4 → −0.02)."""
    p = [[0.00, 0.0], [-0.01, 0.001], [-0.02, 0.002], [-0.03, 0.003], [-0.04, 0.004]]
    d = ground_offset(p, [True, True, False, True, True])
    np.testing.assert_allclose(d, [-0.02, 0.002], atol=1e-15)


def test_ground_offset_ignores_z_and_no_contact_is_zero():
    """Eq. (1) uses only x, y of (T, 3) positions; without contact it is exactly 0."""
    p = [[0.0, 0.0, 0.5], [-0.01, 0.02, -0.3], [-0.02, 0.04, 0.9]]
    np.testing.assert_allclose(ground_offset(p, [True, True, True]), [-0.02, 0.04])
    np.testing.assert_array_equal(ground_offset(p, [False, True, False]), [0.0, 0.0])


def test_ground_offset_rejects_bad_shapes():
    """Positions must be (T, 2|3) and contacts (T,)."""
    with pytest.raises(OdometryError):
        ground_offset([[0.0, 0.0, 0.0, 0.0]], [True])
    with pytest.raises(OdometryError):
        ground_offset([[0.0, 0.0], [1.0, 1.0]], [True])


# ---------------------------------------------------------------------------------------------
# Eq. (12)
# ---------------------------------------------------------------------------------------------

# foot h: frames 0..4 on the ground moving back 10 mm a frame; frames 4..8 in the air while the
# other foot stands (frames 4..8)
_OWN = [True] * 5 + [False] * 4
_OTHER = [False] * 4 + [True] * 5


def test_swing_compensation_rewards_a_swing_foot_moving_forward():
    """Eq. (12): swing foot returning +10 mm/frame: d' = (−0.04 − 0.04)/2 = −0.04 (= d)."""
    x = [0.0, -0.01, -0.02, -0.03, -0.04, -0.03, -0.02, -0.01, 0.0]
    p = np.column_stack([x, np.zeros(9)])
    np.testing.assert_allclose(ground_offset(p, _OWN), [-0.04, 0.0], atol=1e-15)
    np.testing.assert_allclose(swing_compensated_offset(p, _OWN, _OTHER), [-0.04, 0.0],
                               atol=1e-15)


def test_swing_compensation_penalises_a_swing_foot_moving_the_wrong_way():
    """Eq. (12): a swing foot moving back like a stance foot: d' = (−0.04 + 0.04)/2 = 0."""
    x = [0.0, -0.01, -0.02, -0.03, -0.04, -0.05, -0.06, -0.07, -0.08]
    p = np.column_stack([x, np.zeros(9)])
    np.testing.assert_allclose(ground_offset(p, _OWN), [-0.04, 0.0], atol=1e-15)
    np.testing.assert_allclose(swing_compensated_offset(p, _OWN, _OTHER), [0.0, 0.0],
                               atol=1e-15)


def test_swing_compensation_of_a_still_swing_foot_halves_the_offset():
    """Eq. (12): a swing foot that stays put contributes 0, so d' = −0.04/2 = −0.02."""
    x = [0.0, -0.01, -0.02, -0.03, -0.04, -0.04, -0.04, -0.04, -0.04]
    p = np.column_stack([x, np.zeros(9)])
    np.testing.assert_allclose(swing_compensated_offset(p, _OWN, _OTHER), [-0.02, 0.0],
                               atol=1e-15)


# ---------------------------------------------------------------------------------------------
# Eqs. (6)–(8)
# ---------------------------------------------------------------------------------------------

def test_measured_speeds_pure_forward():
    """Eqs. (6)–(8): both feet d = (−0.05, 0) over T = 0.5 s → x = 0.1/0.5 = 0.2 m/s."""
    np.testing.assert_allclose(measured_speeds([-0.05, 0.0], [-0.05, 0.0], 0.07, 0.5),
                               [0.2, 0.0, 0.0], atol=1e-15)


def test_measured_speeds_pure_sideways():
    """Eqs. (6)–(8): both feet d = (0, −0.05) over 0.5 s → y = 0.2 m/s."""
    np.testing.assert_allclose(measured_speeds([0.0, -0.05], [0.0, -0.05], 0.07, 0.5),
                               [0.0, 0.2, 0.0], atol=1e-15)


def test_measured_speeds_pure_rotation():
    """Eqs. (2)–(8): θ = 0.4 rad/s, r = 0.1, T = 0.5: each foot ±r·θ·T/2 = ±0.01 → θ = 0.4."""
    # eqs. (2)-(5) over half a step: dx_l = +0.01, dx_r = −0.01, dy_l = dy_r = +0.01
    np.testing.assert_allclose(measured_speeds([0.01, 0.01], [-0.01, 0.01], 0.1, 0.5),
                               [0.0, 0.0, 0.4], atol=1e-15)


def test_measured_speeds_combined():
    """Eqs. (6)–(8) on forward 0.2 + sideways 0.1 + turn 0.4 (r = 0.1, T = 0.5) add up."""
    # dx_l = (−0.2 + 0.04)·0.25 = −0.04, dx_r = (−0.2 − 0.04)·0.25 = −0.06,
    # dy_l = dy_r = (−0.1 + 0.04)·0.25 = −0.015
    x, y, th = measured_speeds([-0.04, -0.015], [-0.06, -0.015], 0.1, 0.5)
    assert x == pytest.approx(0.2)          # −(−0.06 − 0.04)/0.5
    assert y == pytest.approx(0.1)          # −(−0.015 − 0.015 − 0.06 + 0.04)/0.5
    assert th == pytest.approx(0.4)         # −(−0.06 + 0.04)/(0.1·0.5)


def test_measured_speeds_rejects_nonpositive_duration_and_radius():
    """T and r must be positive."""
    with pytest.raises(OdometryError):
        measured_speeds([0, 0], [0, 0], 0.1, 0.0)
    with pytest.raises(OdometryError):
        measured_speeds([0, 0], [0, 0], 0.0, 0.5)


# ---------------------------------------------------------------------------------------------
# Exact variant
# ---------------------------------------------------------------------------------------------

def test_rigid_motion_pure_rotation_hand_case():
    """Feet at (−0.04, ±0.075), ω = 1: velocities (±0.075, 0.04) give back (0, 0, 1)."""
    v = rigid_motion([[0.075, 0.04], [-0.075, 0.04]], [[-0.04, 0.075], [-0.04, -0.075]])
    np.testing.assert_allclose(v, [0.0, 0.0, 1.0], atol=1e-12)


def test_rigid_motion_needs_two_separated_feet():
    """One foot (or two at the same place) cannot determine three unknowns: NaN."""
    assert np.all(np.isnan(rigid_motion([[0.1, 0.0]], [[0.0, 0.07]])))
    assert np.all(np.isnan(rigid_motion([[0.1, 0.0], [0.1, 0.0]],
                                        [[0.0, 0.07], [0.001, 0.07]])))


def test_stance_stats_contact_time_and_mean_position():
    """Contact time sums the intervals of contact pairs (3 × 8 ms); the mean is time-weighted."""
    t = np.arange(5) * DT
    p = [[0.0, 0.1], [-0.01, 0.1], [-0.02, 0.1], [-0.03, 0.1], [-0.04, 0.1]]
    s = stance_stats(t, p, [True, True, True, True, False])
    assert s.contact_time == pytest.approx(3 * DT)
    np.testing.assert_allclose(s.offset, [-0.03, 0.0], atol=1e-15)
    np.testing.assert_allclose(s.mean_position, [-0.015, 0.1])
    assert s.switches == 1


@pytest.mark.parametrize('twist', [(0.3, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 1.0),
                                   (0.3, 0.1, 0.5), (-0.2, 0.0, -0.8)])
@pytest.mark.parametrize('contact', [0.5, 0.25])
def test_exact_variant_recovers_the_rigid_motion(twist, contact):
    """The exact variant gives the true twist of a synthetic trot, whatever the contact fraction."""
    stamps, pl, pr, cl, cr = trot(twist, n_steps=3, contact=contact)
    sl = stance_stats(stamps, pl, cl)
    sr = stance_stats(stamps, pr, cr)
    # approximate only where the body turns: the trapezoidal mean position is O((ω·dt)²), and
    # the foot's least-squares stance velocity is the tangent of an arc the body turns ω·τ
    # along, O((ω·τ)²): 8e-4 at ω 1 rad/s over a 30-frame stance (τ 0.24 s)
    np.testing.assert_allclose(exact_speeds(sl, sr), twist, atol=1e-3 if twist[2] else 1e-9)


def test_displacement_stance_velocity_is_the_chord():
    """stance_velocity 'displacement' is d^h / τ^h exactly (the synthetic trot's stance chords
    give the twist to 1e-4, the bound before the slope became the default)."""
    stamps, pl, pr, cl, cr = trot((0.3, 0.1, 0.5), n_steps=3)
    sl, sr = stance_stats(stamps, pl, cl), stance_stats(stamps, pr, cr)
    np.testing.assert_allclose(exact_speeds(sl, sr, 'displacement'), (0.3, 0.1, 0.5), atol=1e-4)
    with pytest.raises(OdometryError, match='stance_velocity'):
        OdometryConfig(stance_velocity='chord')


def test_slope_stance_velocity_halves_the_encoder_noise():
    """With 1 mm of independent position noise per frame (about the simulated encoders' 0.01
    rad on a 0.1 m leg), the turn rate the exact variant reads walking straight scatters less
    with the slope than with the end-to-end displacement: over 40 steps of 30-frame stances
    the ratio of the standard deviations is √(6/30) = 0.45 in theory (_run_slope's
    docstring), 0.41 measured with this seed; assert < 0.75."""
    rng = np.random.default_rng(3)
    w = {'slope': [], 'displacement': []}
    for _ in range(40):
        stamps, pl, pr, cl, cr = trot((0.3, 0.0, 0.0), n_steps=1)
        pl = pl + rng.normal(0.0, 1e-3, pl.shape)
        pr = pr + rng.normal(0.0, 1e-3, pr.shape)
        sl, sr = stance_stats(stamps, pl, cl), stance_stats(stamps, pr, cr)
        for method in w:
            w[method].append(exact_speeds(sl, sr, method)[2])
    ratio = np.std(w['slope']) / np.std(w['displacement'])
    assert ratio < 0.75, ratio


def test_paper_formula_reads_twice_the_contact_fraction():
    """DESIGN §3 note: with contact fraction c the paper's eq. (6) reads ≈ 2c of the true speed."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=1, contact=0.25)   # 15 contact frames of 60
    d_l, d_r = ground_offset(pl, cl), ground_offset(pr, cr)
    x = measured_speeds(d_l, d_r, 0.075, stamps[-1] - stamps[0])[0]
    # each foot: 14 contact pairs of 8 ms at −0.3 m/s → d = −0.0336; x = 0.0672/0.48 = 0.14
    assert x == pytest.approx(0.3 * 2 * 14 / 60)


def test_debounce_removes_short_runs_but_not_edges():
    """Runs shorter than min_frames bounded on both sides flip; runs at the ends stay."""
    c = [True, True, False, True, True, False, False, True, False, False, False]
    np.testing.assert_array_equal(
        debounce_contacts(c, 2),
        [True, True, True, True, True, False, False, False, False, False, False])
    np.testing.assert_array_equal(debounce_contacts([False, True, True], 3), [False, True, True])
    np.testing.assert_array_equal(debounce_contacts(c, 1), c)


# ---------------------------------------------------------------------------------------------
# The estimator
# ---------------------------------------------------------------------------------------------

def test_estimator_pure_forward_matches_the_hand_numbers():
    """30 of 60 frames on the ground (29 pairs): paper x = 2·29/60·0.3 = 0.29, exact 0.3."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=4)
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    assert [u.step.step_index for u in ups] == [0, 1, 2]   # the last needs 2 frames look-ahead
    for u in ups[1:]:   # step 0: the right foot's first swing is synthetic
        s = u.step
        assert s.valid and s.reason == ''
        assert s.duration == pytest.approx(0.48)
        np.testing.assert_allclose(s.measured, [0.29, 0.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(s.measured_exact, twist, atol=1e-9)
        np.testing.assert_allclose(s.contact_fraction, [29 / 60, 29 / 60])
        assert s.start == pytest.approx(0.48 * s.step_index)
        assert s.end == pytest.approx(s.start + 0.48)


def test_estimator_averages_requested_and_executed_over_the_step():
    """Requested/executed are the mean over the step's own 60 phase samples (hand: 0.1 + 59/2·0.01)."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=2)
    ramp = np.zeros((len(stamps), 3))
    ramp[:, 0] = 0.1 + 0.01 * (np.arange(len(stamps)) % 60)
    samples = phases(stamps, 60, ramp, executed=ramp * 0.5)
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, samples)
    s = ups[0].step
    assert s.requested[0] == pytest.approx(0.1 + 0.01 * 59 / 2)
    assert s.executed[0] == pytest.approx(0.5 * (0.1 + 0.01 * 59 / 2))


def _events(stamps, pl, pr, cl, cr, samples):
    ev = []
    for i, t in enumerate(stamps):
        ev.append(('pos', float(t), (pl[i], pr[i])))
        ev.append(('con', float(t), (bool(cl[i]), bool(cr[i]))))
        ev.append(('phase', float(t), samples[i]))
    return ev


def _deliver(est, events):
    out = []
    for kind, t, payload in events:
        if kind == 'pos':
            out += est.add_positions(t, *payload)
        elif kind == 'con':
            out += est.add_contacts(t, *payload)
        else:
            out += est.add_phase(payload)
    return out


def test_estimator_result_does_not_depend_on_arrival_order_across_topics():
    """Topics delayed independently (each in its own order) give exactly the in-order results."""
    twist = (0.25, 0.05, 0.4)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=5)
    events = _events(stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    ref = _deliver(OdometryEstimator(HIND_FEET), events)
    rng = np.random.default_rng(7)
    lag = {k: np.maximum.accumulate(rng.uniform(0.0, 0.3, len(stamps)))
           for k in ('pos', 'con', 'phase')}
    counters = {'pos': 0, 'con': 0, 'phase': 0}
    arrival = []
    for kind, t, payload in events:
        arrival.append((t + lag[kind][counters[kind]], kind, t, payload))
        counters[kind] += 1
    arrival.sort(key=lambda e: e[0])
    got = _deliver(OdometryEstimator(HIND_FEET), [(k, t, p) for _, k, t, p in arrival])
    assert len(got) == len(ref) == 4
    for a, b in zip(got, ref):
        assert a.step.step_index == b.step.step_index and a.step.valid == b.step.valid
        np.testing.assert_array_equal(a.step.measured_swing, b.step.measured_swing)
        np.testing.assert_array_equal(a.step.measured_exact, b.step.measured_exact)
        np.testing.assert_array_equal(a.odom.pose, b.odom.pose)


def test_dropped_frame_marks_only_its_step_invalid():
    """A missing frame in step 2 gives frame_gap with NaN speeds there; steps 1 and 3 stay valid."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=5)
    keep = np.ones(len(stamps), dtype=bool)
    keep[2 * 60 + 17] = False
    samples = phases(stamps, 60, twist)
    est = OdometryEstimator(HIND_FEET)
    ups = []
    for i in range(len(stamps)):
        if keep[i]:
            ups += est.add_frame(JointFrame(float(stamps[i]), pl[i], pr[i], bool(cl[i]),
                                            bool(cr[i])))
        ups += est.add_phase(samples[i])
    by_index = {u.step.step_index: u.step for u in ups}
    assert by_index[2].valid is False and by_index[2].reason_code == FRAME_GAP
    assert np.all(np.isnan(by_index[2].measured)) and np.all(np.isnan(by_index[2].measured_exact))
    assert by_index[1].valid and by_index[3].valid
    # the pose moved by the forward fallback for the invalid step, with a larger covariance
    assert ups[2].odom.source == 'forward'
    assert ups[3].odom.source == 'exact'


def _feed_with_late_frame(j: int, delay: int, n_steps: int):
    """A trot at 0.3 m/s whose frame j arrives ``delay`` frames late; (estimator, updates)."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=n_steps)
    samples = phases(stamps, 60, twist)
    est = OdometryEstimator(HIND_FEET)
    ups = []
    for i in range(len(stamps)):
        if i != j:
            ups += est.add_frame(JointFrame(float(stamps[i]), pl[i], pr[i], bool(cl[i]),
                                            bool(cr[i])))
        ups += est.add_phase(samples[i])
        if i == j + delay:
            ups += est.add_frame(JointFrame(float(stamps[j]), pl[j], pr[j], bool(cl[j]),
                                            bool(cr[j])))
    return est, ups


def test_late_frame_after_its_step_closed_is_counted_and_its_step_invalid():
    """A frame arriving a step late finds its step closed (frame_gap) and is counted as late."""
    est, ups = _feed_with_late_frame(60 + 30, 100, n_steps=4)
    assert est.late_frames == 1
    assert [u.step.reason_code for u in ups] == ['', FRAME_GAP, '']


def test_slightly_late_frame_within_its_step_is_used():
    """A frame delivered 5 frames late, before its step closes, is sorted in: the step is valid."""
    est, ups = _feed_with_late_frame(60 + 20, 5, n_steps=3)
    assert est.late_frames == 0
    assert all(u.step.valid for u in ups)
    np.testing.assert_allclose(ups[1].step.measured_exact, (0.3, 0.0, 0.0), atol=1e-9)


def _chatter(cl, every=6):
    """Single-frame dropouts every `every` frames inside the left stance runs."""
    cl = cl.copy()
    on = np.flatnonzero(cl)
    for i in on[3::every]:
        if cl[i - 1] and i + 1 < len(cl) and cl[i + 1]:
            cl[i] = False
    return cl


def test_debounce_removes_single_frame_chatter():
    """Single-frame paw-switch dropouts: with the default 2-frame debounce the step equals the clean one."""
    twist = (0.3, 0.0, 0.5)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=3)
    clean = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    noisy = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, _chatter(cl), cr, phases(stamps, 60, twist))
    assert [u.step.valid for u in noisy] == [True, True]
    np.testing.assert_array_equal(noisy[1].step.measured_swing, clean[1].step.measured_swing)


def test_chatter_beyond_the_debounce_marks_the_step_invalid():
    """The same dropouts with debounce off: > 4 switches per step (limit set to 4) → contact_chatter."""
    twist = (0.3, 0.0, 0.5)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=3)
    est = OdometryEstimator(OdometryConfig(odom_source='exact', debounce_frames=0, max_contact_switches=4))
    ups = run(est, stamps, pl, pr, _chatter(cl), cr, phases(stamps, 60, twist))
    assert ups[1].step.reason_code == CONTACT_CHATTER and not ups[1].step.valid
    assert np.all(np.isnan(ups[1].step.measured_swing))


def test_step_without_any_ground_contact_is_invalid_with_the_papers_zero():
    """No hind paw touching: no_contact, the paper's numbers are 0 (eq. 1), the exact one NaN."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=2, contact=0.0)
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    s = ups[0].step
    assert not s.valid and s.reason_code == NO_CONTACT
    np.testing.assert_array_equal(s.measured, [0.0, 0.0, 0.0])
    assert np.all(np.isnan(s.measured_exact))
    np.testing.assert_array_equal(s.contact_fraction, [0.0, 0.0])


def test_one_foot_without_contact_is_low_contact():
    """Only the left hind paw touches: low_contact (right 0 %), exact variant NaN."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=2, right_contact=0.0)
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    s = ups[0].step
    assert s.reason_code == LOW_CONTACT and 'right' in s.reason
    assert np.all(np.isnan(s.measured_exact))
    # the paper's x from the left foot alone: 29 pairs · 8 ms · 0.3 m/s / 0.48 s = 0.145
    assert s.measured[0] == pytest.approx(0.145)


def test_contact_mode_segments_by_touchdowns():
    """Without step_phase, steps run from left touchdown to left touchdown (60 frames here)."""
    twist = (0.2, -0.05, 0.3)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=5)
    est = OdometryEstimator(OdometryConfig(odom_source='exact', segmentation='contact'))
    ups = run(est, stamps, pl, pr, cl, cr)
    # touchdowns at frames 60, 120, ...: frame 0 starts the record, not a touchdown
    assert [round(u.step.start / DT) for u in ups] == [60, 120, 180]
    for u in ups:
        assert u.step.valid
        assert u.step.duration == pytest.approx(0.48)
        np.testing.assert_allclose(u.step.measured_exact, twist, atol=1e-4)
        assert np.all(np.isnan(u.step.requested))    # no engine told us a request


def test_contact_mode_without_touchdowns_reports_no_contact_steps():
    """Contact mode, paws never closing: after max_step_duration an invalid no_contact step."""
    twist = (0.2, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=6, contact=0.0)
    est = OdometryEstimator(OdometryConfig(odom_source='exact', segmentation='contact', max_step_duration=1.0))
    ups = run(est, stamps, pl, pr, cl, cr)
    assert len(ups) == 2
    assert all(u.step.reason_code == NO_CONTACT for u in ups)
    assert ups[0].step.duration == pytest.approx(1.0)
    assert ups[0].odom.source == 'hold'    # nothing executed is known: the pose stays


def test_integration_follows_the_arc_and_covariance_grows_with_distance():
    """Pose after 3 steps of (0.3, 0, 0.5) equals the closed-form arc; Σ grows step by step."""
    twist = (0.3, 0.0, 0.5)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=4)
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    t = 3 * 0.48
    # constant twist from 0: x = v/ω·sin(ωt), y = v/ω·(1 − cos(ωt)), yaw = ωt
    expect = [0.3 / 0.5 * math.sin(0.5 * t), 0.3 / 0.5 * (1 - math.cos(0.5 * t)), 0.5 * t]
    # the stance velocity's arc error (test_exact_variant_recovers_the_rigid_motion): 1.3e-4
    # of yaw, 1.8e-4 of the distance after 3 steps at ω 0.5 rad/s
    np.testing.assert_allclose(ups[-1].odom.pose, expect, atol=3e-4)
    np.testing.assert_allclose(ups[-1].odom.forward_pose, expect, atol=1e-12)
    traces = [np.trace(u.odom.pose_covariance) for u in ups]
    assert traces[0] > 0 and traces[0] < traces[1] < traces[2]
    assert ups[-1].odom.distance == pytest.approx(0.3 * t, rel=5e-4)
    cov6 = ups[-1].odom.pose_covariance_6x6()
    assert cov6.shape == (6, 6) and cov6[5, 5] == ups[-1].odom.pose_covariance[2, 2]


def test_hind_feet_adapter_reads_the_hind_legs():
    """HindFeet feeds lh/rh angles (array in JOINT_NAMES order or mapping) to forward()."""
    def forward(leg, q):
        return np.array([q[0], q[1], q[2]]) + (0.0 if leg == 'lh' else 100.0)
    angles = np.arange(12, dtype=float)        # lh: 6, 7, 8; rh: 9, 10, 11
    left, right = HindFeet(forward).positions(angles)
    np.testing.assert_array_equal(left, [6, 7, 8])
    np.testing.assert_array_equal(right, [109, 110, 111])
    names = {f'{leg}_{j}': float(i) for i, (leg, j) in enumerate(
        (leg, j) for leg in ('lf', 'rf', 'lh', 'rh') for j in ('rotator', 'abductor', 'knee'))}
    left2, _ = HindFeet(forward).positions(names)
    np.testing.assert_array_equal(left2, left)


def test_hind_feet_adapter_with_the_real_kinematics():
    """With LegKinematics(ers7) the left hind paw is on the left and behind the centre."""
    from aibo_gait_ros.core.robot.kinematics import LegKinematics
    from aibo_gait_ros.core.robot.config import load_robot
    left, right = HindFeet(LegKinematics(load_robot('ers7')).forward).positions(np.zeros(12))
    assert left[1] > 0 > right[1] and left[0] < 0 and right[0] < 0
    assert left[0] == pytest.approx(right[0]) and left[1] == pytest.approx(-right[1])


def test_config_rejects_unknown_choices():
    """Misspelt modes are errors, not silent defaults."""
    with pytest.raises(OdometryError):
        OdometryConfig(segmentation='phases')
    with pytest.raises(OdometryError):
        OdometryConfig(odom_source='best')


def test_estimator_steps_drive_the_fitness_window():
    """End to end: estimator StepResults + the same step_phase feed a FitnessAssessor report."""
    from aibo_gait_ros.core.fitness.assessor import FitnessAssessor
    from aibo_gait_ros.core.fitness.config import FitnessConfig
    twist = (0.3, 0.0, 0.0)
    request = (0.6, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=14)          # 6.72 s
    samples = phases(stamps, 60, request, executed=twist)
    est = OdometryEstimator(HIND_FEET)
    fa = FitnessAssessor(FitnessConfig(fitness_odometry='exact'))
    results = []
    for i, t in enumerate(stamps):
        results += fa.on_phase(samples[i])
        results += fa.on_imu(float(t), np.array([0.0, 0.0, 9.81 + (-1) ** i]))
        ups = est.add_frame(JointFrame(float(t), pl[i], pr[i], bool(cl[i]), bool(cr[i])))
        for u in ups + est.add_phase(samples[i]):
            results += fa.on_step(u.step)
    assert len(results) == 1
    r = results[0]
    # window [2, 5]: steps start at 0.48 k, so k = 5..9 (2.40 … 4.80) are complete inside it
    assert r.valid and r.steps_assessed == 5
    assert r.error == pytest.approx(0.3, abs=1e-6)            # |0.3 − 0.6| from the exact variant
    np.testing.assert_allclose(r.measured_mean, twist, atol=1e-6)


def test_steps_without_any_frame_close_as_frame_gap():
    """step_phase alone (bridge silent): each step closes 2 s later as frame_gap, NaN speeds."""
    twist = (0.3, 0.0, 0.0)
    stamps = np.arange(0, 7 * 60 + 1) * DT                # 0 … 3.36 s
    est = OdometryEstimator(HIND_FEET)
    ups = []
    for s in phases(stamps, 60, twist):
        ups += est.add_phase(s)
    # step k closes at its end + 2 frames + 2 s: 2.496, 2.976 (step 2: 3.456 > 3.36)
    assert [u.step.step_index for u in ups] == [0, 1]
    assert all(u.step.reason_code == FRAME_GAP for u in ups)
    assert all(np.all(np.isnan(u.step.measured)) for u in ups)


def test_frames_without_step_phase_keep_a_bounded_buffer():
    """Phase mode with no step_phase: frames older than 10 s are dropped, nothing is reported."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=25)     # 12 s
    est = OdometryEstimator(HIND_FEET)
    assert run(est, stamps, pl, pr, cl, cr) == []
    assert est._stamps[-1] - est._stamps[0] <= 10.0 + 1e-9


def test_stance_runs_drop_short_touches_and_trim_transients():
    """stance_runs: runs shorter than min_frames vanish, longer ones lose `trim` frames each end."""
    c = np.array([1, 1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 1, 0], dtype=bool)
    got = stance_runs(c, 6, 1)
    # only the 6-frame run (indices 4..9) survives, trimmed to 5..8
    np.testing.assert_array_equal(np.flatnonzero(got), [5, 6, 7, 8])
    np.testing.assert_array_equal(stance_runs(c, 1, 0), c)


def test_exact_variant_ignores_a_scraping_swing_foot():
    """A swing paw touching for 2 frames while moving forward does not bias the exact variant."""
    twist = (0.3, 0.0, 0.0)
    stamps, pl, pr, cl, cr = trot(twist, n_steps=3)
    cl = cl.copy()
    off = np.flatnonzero(~cl)
    cl[off[10:12]] = True          # a 2-frame scrape in the left foot's swing
    ups = run(OdometryEstimator(HIND_FEET), stamps, pl, pr, cl, cr, phases(stamps, 60, twist))
    assert all(u.step.valid for u in ups)
    np.testing.assert_allclose(ups[1].step.measured_exact, twist, atol=1e-6)


def test_trimmed_mean_drops_both_ends_of_each_column():
    """Five rows, fraction 0.2: one value off each end of each column — (2+3+4)/3 = 3 and
    (20+30+40)/3 = 30 by hand; fewer than 5 rows: the plain mean; no rows: NaN."""
    v = np.array([[1.0, 50.0], [2.0, 20.0], [100.0, 30.0], [3.0, 40.0], [4.0, -60.0]])
    np.testing.assert_allclose(trimmed_mean(v, 0.2), [3.0, 30.0])
    np.testing.assert_allclose(trimmed_mean(v[:4], 0.2), [26.5, 35.0])
    assert np.isnan(trimmed_mean(np.zeros((0, 2)))).all()
    with pytest.raises(OdometryError, match=r'\(n, k\)'):
        trimmed_mean(np.zeros(3))


def test_contact_velocity_ignores_a_slipping_frame_pair():
    """A paw moving back at 0.3 m/s for 11 frames of 8 ms, one pair of which jumps 4 mm (a
    slip): the trimmed mean reads −0.3 m/s exactly (the jump is trimmed; the untrimmed mean
    would read −0.3 − 0.004/0.08 = −0.35), the position is the pairs' mean, the time 80 ms;
    pairs without contact in both frames do not count."""
    t = np.arange(12) * 0.008
    x = -0.3 * t
    x[6:] -= 0.004
    p = np.stack([x, np.full(12, 0.06)], axis=1)
    c = np.ones(12, dtype=bool)
    c[11] = False
    vel, pos, tau = contact_velocity(t, p, c, trim=0.2)
    np.testing.assert_allclose(vel, [-0.3, 0.0], atol=1e-12)
    assert tau == pytest.approx(0.08)
    assert pos[1] == pytest.approx(0.06)
    plain, _, _ = contact_velocity(t, p, c, trim=0.0)
    assert plain[0] == pytest.approx(-0.35)
    none = contact_velocity(t, p, np.zeros(12, dtype=bool))
    assert np.isnan(none[0]).all() and none[2] == 0.0


def test_rigid_motion_over_four_contacts_recovers_a_turning_walk():
    """Four points (hind paws at x −0.1, forearms at x +0.1) on the ground while the body
    moves with (0.2, 0.05, 0.8): each point's body-frame velocity is (−vx + ω·py, −vy − ω·px);
    the fit gives the twist back exactly. With only the two hind paws, whose lateral
    velocities differ only through py, it does too: the system is consistent."""
    twist = np.array([0.2, 0.05, 0.8])
    pos = np.array([[-0.1, 0.05], [-0.1, -0.05], [0.1, 0.06], [0.1, -0.06]])
    vel = np.array([[-twist[0] + twist[2] * py, -twist[1] - twist[2] * px] for px, py in pos])
    np.testing.assert_allclose(rigid_motion(vel, pos), twist, atol=1e-12)
    np.testing.assert_allclose(rigid_motion(vel[:2], pos[:2]), twist, atol=1e-12)


def test_config_rejects_bad_cross_terms_and_trim():
    for cross in ((0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 12.0, 0.0)):
        with pytest.raises(OdometryError, match='cross'):
            OdometryConfig(cross=cross)
    for trim in (-0.1, 0.5):
        with pytest.raises(OdometryError, match='rigid_trim'):
            OdometryConfig(rigid_trim=trim)


def test_half_received_frames_are_bounded():
    """10,000 joint-angle frames whose paw switches never come: at most _MAX_PENDING wait for
    their pair, the rest are counted dropped (the table grew by every unpaired stamp)."""
    from aibo_gait_ros.core.odometry import estimator as mod
    est = OdometryEstimator(OdometryConfig(odom_source='exact'))
    p = np.array([0.0, -0.1])
    for k in range(10_000):
        est.add_positions(k * 0.008, p, p)
    assert len(est._pending) == mod._MAX_PENDING
    assert est.unpaired_frames == 10_000 - mod._MAX_PENDING
