"""Fitness: eqs. (13)–(15) by hand, the default weights, and the assessment window state machine."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.errors import FitnessError
from aibo_gait_ros.core.fitness.assessor import (FALLEN, NO_VALID_STEPS, OK, SENSOR_TIMEOUT,
                                                 FitnessAssessor)
from aibo_gait_ros.core.fitness.config import FitnessConfig
from aibo_gait_ros.core.fitness.formulas import fitness, motion_error, vibration
from aibo_gait_ros.core.odometry.steps import PhaseSample, StepResult

DT = 0.008
N = 60            # frames per step: 0.48 s
T0 = 10.0         # the individual's first step_phase sample (a step start)

# ---------------------------------------------------------------------------------------------
# Equations
# ---------------------------------------------------------------------------------------------


def test_motion_error_hand_case():
    """Eq. (13): |0.3−0.6| + |0.05−0| + 0.1·|0.2−0.5| = 0.3 + 0.05 + 0.03 = 0.38 m/s."""
    assert motion_error([0.3, 0.05, 0.2], [0.6, 0.0, 0.5], 0.1) == pytest.approx(0.38)


def test_motion_error_is_symmetric_in_overshoot_and_shortfall():
    """Eq. (13) takes absolute values: 0.1 m/s too fast costs as much as 0.1 m/s too slow."""
    assert motion_error([0.7, 0, 0], [0.6, 0, 0], 0.1) == pytest.approx(
        motion_error([0.5, 0, 0], [0.6, 0, 0], 0.1))


def test_vibration_uses_the_population_standard_deviation():
    """Eq. (14): std([1,−1]) = 1 (ddof 0; the sample std would be √2), + 0 + std([9, 11]) = 1 → 2."""
    assert vibration([1.0, -1.0], [0.0, 0.0], [9.0, 11.0]) == pytest.approx(2.0)


def test_vibration_needs_samples():
    """No accelerometer sample: an error, not a silent 0."""
    with pytest.raises(FitnessError):
        vibration([], [], [])


def test_fitness_hand_cases():
    """Eq. (15): exp(4 − 10·0.3 − 0.5·2) = 1; exp(1 − 2·0.25 − 1·0.5) = 1; exp(0 − 0 − 0) = 1."""
    assert fitness(0.3, 2.0, 4.0, 10.0, 0.5) == pytest.approx(1.0)
    assert fitness(0.25, 0.5, 1.0, 2.0, 1.0) == pytest.approx(1.0)
    assert fitness(0.1, 1.0, 0.0, 1.0, 1.0) == pytest.approx(math.exp(-1.1))


def test_default_weights_separate_a_ten_percent_speed_difference():
    """Module docstring: 10 % of the measured 0.18 m/s (Δw = 0.018) gives exp(β·0.018) =
    1.43; a typical gait (w = 0.42, v = 6) has f = 1; the measured vibration spread between
    gaits (±0.65 m/s²) moves f by less than that speed difference does."""
    c = FitnessConfig()
    f_typ = fitness(0.42, 6.0, c.phi, c.beta, c.gamma)
    assert f_typ == pytest.approx(1.0)
    f_fast = fitness(0.42, 6.0, c.phi, c.beta, c.gamma)
    f_slow = fitness(0.438, 6.0, c.phi, c.beta, c.gamma)
    assert f_fast / f_slow == pytest.approx(math.exp(0.36))
    shaky = fitness(0.42, 6.65, c.phi, c.beta, c.gamma)
    assert f_fast / shaky < f_fast / f_slow
    # the noise estimate of the docstring, 0.0045 m/s, moves f by under 10 %
    assert fitness(0.4245, 6.0, c.phi, c.beta, c.gamma) / f_fast > 0.9


# ---------------------------------------------------------------------------------------------
# A synthetic robot: step_phase every frame, a step every 60 frames, IMU every frame, and the
# odometry's StepResult of step k delivered when step k+1 starts (as the estimator does).
# ---------------------------------------------------------------------------------------------


def step_result(gait, k, start, measured_x, *, valid=True, reason='', exact_x=None,
                requested=(0.6, 0.0, 0.0), forearm=(math.nan, math.nan, math.nan)):
    m = np.array([measured_x, 0.0, 0.0])
    e = np.array([measured_x if exact_x is None else exact_x, 0.0, 0.0])
    return StepResult(gait, k, start, start + N * DT, N * DT, valid, reason, m, m, e,
                      np.array(requested, dtype=float), np.array(requested, dtype=float),
                      np.array([0.5, 0.5]), np.array(forearm, dtype=float))


class Robot:
    """Feeds an assessor in stamp order (or with the given delays) and collects its results."""

    def __init__(self, assessor, gait='A', t0=T0, k0=0):
        self.a = assessor
        self.gait = gait
        self.t0 = t0
        self.k0 = k0
        self.i = 0
        self.results = []
        self.steady = 100.0
        self.held_steps = []
        self.held_imu = []

    def stamp(self, i=None):
        return self.t0 + (self.i if i is None else i) * DT

    def run_until(self, t_end, *, request=lambda t: (0.6, 0.0, 0.0), measured=lambda k: 0.3,
                  imu=lambda t, i: (0.5 * (-1) ** i, 0.0, 9.81 + (-1) ** i), step_kw=None,
                  hold_steps=False, imu_lag=0, poll=True):
        while self.stamp() < t_end - 1e-9:
            t = self.stamp()
            i = self.i
            k = self.k0 + i // N
            start = i % N == 0
            self.results += self.a.on_phase(PhaseSample(t, self.gait, k, (i % N) / N, start,
                                                        np.array(request(t)), np.array(request(t))))
            if start and i > 0:
                kw = (step_kw or (lambda k: {}))(k - 1)
                s = step_result(self.gait, k - 1, t - N * DT, measured(k - 1), **kw)
                if hold_steps:
                    self.held_steps.append(s)
                else:
                    self.results += self.a.on_step(s)
            self.held_imu.append((t, np.array(imu(t, i), dtype=float)))
            while len(self.held_imu) > imu_lag:
                ts, acc = self.held_imu.pop(0)
                self.results += self.a.on_imu(ts, acc)
            self.i += 1
            if poll and i % 10 == 0:
                self.steady += 0.05
                self.results += self.a.poll(self.steady)
        return self.results

    def release_held(self):
        for s in self.held_steps:
            self.results += self.a.on_step(s)
        for ts, acc in self.held_imu:
            self.results += self.a.on_imu(ts, acc)
        self.held_steps, self.held_imu = [], []
        return self.results


def _measured(k):
    """Steps 5..9 lie in the window [12, 15]: x = 0.2, 0.22, …, 0.28; any other step 0."""
    return 0.2 + 0.02 * (k - 5) if 5 <= k <= 9 else 0.0


def _imu(t, i):
    """Vibration 1.5 m/s² inside the window (0.5 + 0 + 1), much rougher during the transition."""
    amp = 5.0 if t < 12.0 - 1e-9 else 1.0
    return (0.5 * (-1) ** i, 0.0, 9.81 + amp * (-1) ** i)


def test_window_assesses_only_complete_steps_after_the_transition():
    """Window [12, 15]: steps 5–9 (12.40–14.80), error mean of 0.40…0.32 = 0.36, v = 1.5."""
    robot = Robot(FitnessAssessor())
    res = robot.run_until(16.5, measured=_measured, imu=_imu)
    assert len(res) == 1
    r = res[0]
    assert r.valid and r.status == OK and r.gait_id == 'A'
    assert r.window_start == pytest.approx(12.0) and r.window_end == pytest.approx(15.0)
    assert r.steps_assessed == 5
    assert r.error == pytest.approx(0.36)
    # 375 samples in [12, 15): an odd count of ±A alternations has std A·√(1 − 1/375²)
    assert r.vibration == pytest.approx(1.5 * math.sqrt(1 - 1 / 375 ** 2), rel=1e-12)
    assert r.assessed_seconds == pytest.approx(3.0)
    assert r.fitness == pytest.approx(math.exp(9.0 - 20.0 * 0.36 - 0.1 * r.vibration))  # eq. 15, defaults
    np.testing.assert_allclose(r.measured_mean, [0.24, 0.0, 0.0])
    np.testing.assert_allclose(r.requested_mean, [0.6, 0.0, 0.0])


def test_window_result_is_independent_of_arrival_order():
    """Step results all at the end and IMU 40 frames late give the same report as in order."""
    ref = Robot(FitnessAssessor()).run_until(18.5, measured=_measured, imu=_imu)[0]
    robot = Robot(FitnessAssessor())
    # before the window end + result_wait (15.0 + 3.0) the assessor must wait for the steps
    robot.run_until(17.9, measured=_measured, imu=_imu, hold_steps=True, imu_lag=40)
    assert robot.results == []                      # waiting for the steps of the window
    res = robot.release_held()
    assert len(res) == 1
    for name in ('fitness', 'error', 'vibration', 'steps_assessed', 'window_end'):
        assert getattr(res[0], name) == pytest.approx(getattr(ref, name))


def test_missing_step_results_do_not_block_the_window_forever():
    """If the odometry never reports, the window closes result_wait after its end: no_valid_steps."""
    robot = Robot(FitnessAssessor())
    assert robot.run_until(17.9, hold_steps=True) == []     # window end 15.0 + result_wait 3.0
    res = robot.run_until(18.5, hold_steps=True)
    assert len(res) == 1 and res[0].status == NO_VALID_STEPS and not res[0].valid
    assert res[0].stamp == pytest.approx(15.0)


def test_pause_mid_window_reports_only_time_after_the_release():
    """Pause at 13.0, release at 14.0: no report for it; the attempt restarts at the next step
    start, 14.32 (steps every 0.48 s: step 13 starts at 16.24), so the window is [16.32, 19.32]."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(13.0 + DT / 2, measured=_measured)
    assert robot.results == []
    a.pause(True)
    robot.run_until(14.0 + DT / 2)          # picked up and turned: whatever happens, no report
    a.pause(False)                          # restart at the next step start, 14.32
    res = robot.run_until(20.5, measured=lambda k: 0.4 if k >= 13 else 0.0)
    assert len(res) == 1
    r = res[0]
    assert r.valid and r.window_start == pytest.approx(16.32)
    assert r.window_end == pytest.approx(19.32)
    # steps 14..18 start at 16.72 … 18.64 and end by 19.12; step 13 starts before 16.32
    assert r.steps_assessed == 5
    assert r.error == pytest.approx(0.2)    # only steps after the release (x = 0.4)


def test_pause_with_a_stamp_restarts_there():
    """pause(False, stamp=14.2): the new attempt starts at the first step start at or after
    14.2 (14.32), so the window starts 2 s later."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(13.0)
    a.pause(True, 13.0)
    a.pause(False, 14.2)
    res = robot.run_until(20.0)
    assert len(res) == 1 and res[0].window_start == pytest.approx(16.32)


def _press_and_release(press, call_at, release=16.4, end=22.0):
    """Press at stamp ``press``, the call handled when step_phase has reached ``call_at``, step
    results held until after the call (queued behind it); release at ``release``."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(call_at, measured=_measured, imu=_imu, hold_steps=True)
    robot.results += a.pause(True, press)
    robot.release_held()
    robot.run_until(release, measured=_measured, imu=_imu)
    robot.results += a.pause(False, release)
    return robot.run_until(end, measured=_measured, imu=_imu)


@pytest.mark.parametrize('call_at', [14.6, 15.0 + DT / 2, 15.3])
def test_press_right_after_a_complete_window_still_reports_it(call_at):
    """Window [12, 15]; pressed at its last frame 15.0: its report stands and is the one without
    a pause, whether the call comes before the data up to 15.0, or after them (with the last
    step results queued behind it); no restart after the release (the individual is done)."""
    ref = Robot(FitnessAssessor()).run_until(16.5, measured=_measured, imu=_imu)[0]
    res = _press_and_release(15.0, call_at)
    assert len(res) == 1
    for name in ('stamp', 'fitness', 'error', 'vibration', 'steps_assessed', 'window_end'):
        assert getattr(res[0], name) == getattr(ref, name), name


@pytest.mark.parametrize('call_at', [14.6, 15.0 + DT / 2, 15.3])
def test_press_one_frame_before_the_window_end_interrupts_it(call_at):
    """Pressed at 14.992, one frame before the window end: the attempt is dropped whenever the
    call comes (before, or after step_phase passed 15.0 with its steps queued); it restarts at
    the first step start at or after the release 16.4 (16.72), window [18.72, 21.72]."""
    res = _press_and_release(15.0 - DT, call_at)
    assert len(res) == 1
    assert res[0].window_start == pytest.approx(18.72) and res[0].window_end == pytest.approx(21.72)
    other = _press_and_release(15.0 - DT, 14.0)
    assert [(r.stamp, r.fitness, r.vibration) for r in res] == \
        [(r.stamp, r.fitness, r.vibration) for r in other]


def test_press_without_a_stamp_takes_effect_at_the_newest_step_phase():
    """No stamp: the edge is the newest step_phase seen. Called at 14.6, the window is dropped;
    called after 15.0 with the steps still queued, it is reported."""
    for call_at, reports in ((14.6, 0), (15.0 + DT / 2, 1)):
        a = FitnessAssessor()
        robot = Robot(a)
        robot.run_until(call_at, measured=_measured, imu=_imu, hold_steps=True)
        a.pause(True)
        robot.release_held()
        assert len(robot.run_until(16.2, measured=_measured, imu=_imu)) == reports, call_at


def test_too_slow_stretch_lengthens_the_window_by_exactly_its_duration():
    """A 0.4 s request below 0.05 m/s at 13.0 moves the window end from 15.0 to exactly 15.4."""
    def slow(t):
        return (0.01, 0.0, 0.1) if 13.0 - 1e-9 <= t < 13.4 - 1e-9 else (0.6, 0.0, 0.0)
    ref = Robot(FitnessAssessor()).run_until(17.0)[0]
    res = Robot(FitnessAssessor()).run_until(17.0, request=slow)
    assert len(res) == 1
    r = res[0]
    assert r.window_end - ref.window_end == pytest.approx(0.4, abs=1e-9)
    assert r.window_start == pytest.approx(12.0) and r.assessed_seconds == pytest.approx(3.0)
    # steps 6 (12.88–13.36) and 7 (13.36–13.84) touch the slow stretch: 5, 8, 9, 10 remain
    assert r.steps_assessed == 4


def test_turning_on_the_spot_is_not_too_slow():
    """0 m/s but 0.5 rad/s (above 0.3 rad/s) is a request a gait can be judged on: no lengthening."""
    def turn(t):
        return (0.0, 0.0, 0.5) if 13.0 - 1e-9 <= t < 13.4 - 1e-9 else (0.6, 0.0, 0.0)
    res = Robot(FitnessAssessor()).run_until(17.0, request=turn)
    assert res[0].window_end == pytest.approx(15.0)


def test_fall_is_reported_as_fallen():
    """Accelerometer turning to +x (robot on its nose) at 13.0: fallen ~1 s later, valid=False."""
    def imu(t, i):
        return (9.81, 0.0, 0.3) if t >= 13.0 - 1e-9 else (0.0, 0.0, 9.81)
    res = Robot(FitnessAssessor()).run_until(17.0, imu=imu)
    assert len(res) == 1
    r = res[0]
    assert r.status == FALLEN and not r.valid and r.fitness == 0.0
    # filtered tilt passes 60° after ~0.1 s (τ = 0.1 s), then 1 s must pass
    assert 14.0 < r.stamp < 14.3


def test_short_tilt_is_not_a_fall():
    """A 0.5 s tilt (shorter than fall_time 1 s) is not a fall: the window completes ok."""
    def imu(t, i):
        return (9.81, 0.0, 0.3) if 13.0 - 1e-9 <= t < 13.5 else (0.0, 0.0, 9.81)
    res = Robot(FitnessAssessor()).run_until(17.0, imu=imu)
    assert len(res) == 1 and res[0].status == OK


def test_silence_gives_sensor_timeout_on_the_steady_clock():
    """No frames for more than 2 s of steady time mid-window: sensor_timeout, once."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(13.0)
    assert a.poll(robot.steady) == []            # the last frames arrived before this poll
    assert a.poll(robot.steady + 1.0) == []
    assert a.poll(robot.steady + 2.0) == []      # exactly 2 s: not yet more than the timeout
    res = a.poll(robot.steady + 2.1)
    assert len(res) == 1 and res[0].status == SENSOR_TIMEOUT and not res[0].valid
    assert a.poll(robot.steady + 5.0) == []


def test_imu_silence_alone_gives_sensor_timeout():
    """step_phase still flowing but no IMU sample: sensor_timeout."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(11.0)
    robot.held_imu = []
    res = []
    for _ in range(100):
        robot.run_until(robot.stamp() + 0.1, imu_lag=10 ** 9)
        res = [r for r in robot.results]
        if res:
            break
    assert len(res) == 1 and res[0].status == SENSOR_TIMEOUT


def test_a_finished_gait_is_not_assessed_again_but_the_next_one_is():
    """After fallen, gait A is done; gait B starting later gets its own window."""
    def imu(t, i):
        return (9.81, 0.0, 0.3) if 12.0 <= t < 13.5 else (0.0, 0.0, 9.81)
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(16.0, imu=imu)
    assert [r.status for r in robot.results] == [FALLEN]
    b = Robot(a, gait='B', t0=robot.stamp(), k0=robot.k0 + robot.i // N + 1)
    b.steady = robot.steady
    res = b.run_until(b.t0 + 6.5)
    assert [(r.gait_id, r.status) for r in res] == [('B', OK)]
    assert res[0].window_start == pytest.approx(b.t0 + 2.0)


def test_a_gait_switch_before_the_window_ends_reports_nothing_for_the_first():
    """Gait B taking over at 13.0 interrupts A (no report); B's window starts at 15.0."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.run_until(13.0 - 1e-6)
    b = Robot(a, gait='B', t0=robot.stamp(), k0=100)
    b.steady = robot.steady
    res = b.run_until(19.5)
    assert [r.gait_id for r in robot.results + res] == ['B']
    assert res[0].window_start == pytest.approx(robot.stamp() + 2.0)


def test_steps_without_contact_count_as_no_motion_and_gaps_are_skipped():
    """no_contact steps count with x = 0 (error 0.6); a frame_gap step is skipped."""
    def kw(k):
        if k == 5:
            return {'valid': False, 'reason': 'no_contact: neither hind foot touched the ground'}
        if k == 6:
            return {'valid': False, 'reason': 'frame_gap: 1 frame(s) missing'}
        return {}
    res = Robot(FitnessAssessor()).run_until(16.5, measured=lambda k: 0.0 if k == 5 else 0.3,
                                             step_kw=kw)
    r = res[0]
    assert r.steps_assessed == 4                      # 5, 7, 8, 9
    assert r.error == pytest.approx((0.6 + 3 * 0.3) / 4)


def test_odometry_parameter_selects_the_exact_variant():
    """fitness_odometry='exact' computes the error from measured_exact (0.5 → error 0.1)."""
    res = Robot(FitnessAssessor(FitnessConfig(fitness_odometry='exact'))).run_until(
        16.5, step_kw=lambda k: {'exact_x': 0.5})
    assert res[0].error == pytest.approx(0.1)


def test_odometry_parameter_selects_swing_forearm():
    """fitness_odometry='swing_forearm': x and y are the mean of the swing odometry's and the
    forearms' (0.3 and (0.4, 0.02) → (0.35, 0.01)), θ the swing odometry's (0): per step
    |0.35 − 0.6| + |0.01| = 0.26. A step whose forearm reading is NaN is skipped, as a NaN
    exact variant is: 4 of the window's steps 5–9 count."""
    res = Robot(FitnessAssessor(FitnessConfig(fitness_odometry='swing_forearm'))).run_until(
        16.5, step_kw=lambda k: {'forearm': (0.4, 0.02, math.nan)})
    assert res[0].error == pytest.approx(0.26)
    np.testing.assert_allclose(res[0].measured_mean, (0.35, 0.01, 0.0))
    res = Robot(FitnessAssessor(FitnessConfig(fitness_odometry='swing_forearm'))).run_until(
        16.5, step_kw=lambda k: {'forearm': (0.4, 0.02, math.nan) if k != 6 else
                                 (math.nan, math.nan, math.nan)})
    assert res[0].steps_assessed == 4 and res[0].error == pytest.approx(0.26)


def test_config_rejects_unknown_odometry():
    """A misspelt odometry choice is an error."""
    with pytest.raises(FitnessError):
        FitnessConfig(fitness_odometry='swing_compensated')


def test_a_stream_that_never_arrived_does_not_time_out():
    """No IMU sample ever (a bridge whose imu writer DDS has not matched yet): no sensor_timeout however long it lasts; never_seen names the stream; once IMU samples flow, a later silence of them does time out."""
    a = FitnessAssessor()
    robot = Robot(a)
    robot.held_imu = []
    robot.run_until(12.0, imu_lag=10 ** 9)          # step_phase flows, every imu sample held back
    assert a.assessing and a.never_seen == ['imu']
    assert a.poll(robot.steady + 10.0) == []        # 10 s: five timeouts of silence, no fault
    robot.steady += 10.0
    robot.held_imu = []                             # the held samples are dropped, new ones flow
    robot.run_until(12.5)
    assert a.never_seen == []
    robot.run_until(robot.stamp() + 0.1, imu_lag=10 ** 9)
    for _ in range(60):
        robot.run_until(robot.stamp() + 0.1, imu_lag=10 ** 9)
        if robot.results:
            break
    assert [r.status for r in robot.results] == [SENSOR_TIMEOUT]


class _Watched(FitnessAssessor):
    """Checks, at every call, that no result is stamped at or before ``settled`` as it stood
    before the call (the engine's hold relies on it), and keeps the largest value seen."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.high = -math.inf
        self.broken = []

    def _watch(self, results):
        for r in results:
            if r.stamp <= self.high:
                self.broken.append((r.gait_id, r.status, r.stamp, self.high))
        self.high = max(self.high, self.settled)
        return results

    def on_phase(self, sample):
        return self._watch(super().on_phase(sample))

    def on_step(self, step):
        return self._watch(super().on_step(step))

    def on_imu(self, stamp, a):
        return self._watch(super().on_imu(stamp, a))

    def pause(self, paused, stamp=None):
        return self._watch(super().pause(paused, stamp))


@pytest.mark.parametrize('case', ['in_order', 'steps_late', 'imu_late', 'fall', 'pause'])
def test_settled_never_passes_a_report_still_to_come(case):
    """``settled`` is a promise: every result returned later carries a later stamp, however
    late the step results or IMU samples come; and it keeps up with the inputs (it is within
    a frame of the older input frontier whenever no window end waits for its steps)."""
    a = _Watched()
    robot = Robot(a)
    assert a.settled == -math.inf
    if case == 'in_order':
        robot.run_until(16.5, measured=_measured, imu=_imu)
    elif case == 'steps_late':
        robot.run_until(17.9, measured=_measured, imu=_imu, hold_steps=True, imu_lag=40)
        assert robot.results == [] and a.settled == pytest.approx(15.0, abs=1e-6)
        assert a.settled < 15.0           # the window's end itself is not settled yet
        robot.release_held()
    elif case == 'imu_late':
        robot.run_until(16.5, measured=_measured, imu=_imu, imu_lag=40)
        robot.release_held()
    elif case == 'fall':
        robot.run_until(17.0, imu=lambda t, i: (9.81, 0.0, 0.3) if t >= 13.0 - 1e-9
                        else (0.0, 0.0, 9.81), imu_lag=25)
        robot.release_held()
    else:
        robot.run_until(16.0, measured=_measured)     # window [12, 15] complete by 15.48
        a.pause(True, stamp=16.5)
        robot.run_until(17.0)
        a.pause(False, stamp=17.0)
        robot.run_until(23.0, measured=lambda k: 0.4)
    assert len(robot.results) >= 1 and a.broken == []
    last = robot.stamp() - DT
    assert a.settled == pytest.approx(last, abs=1e-6) or a.settled > last - DT


def test_step_results_and_finished_ids_are_bounded():
    """Step results of 10,000 forged ids and 10,000 finished attempts: the tables keep at most
    MAX_STEPS and MAX_FINISHED entries (they grew by every forged id or stamp)."""
    from aibo_gait_ros.core.fitness import assessor as mod
    a = FitnessAssessor(FitnessConfig(transition=0.0, assess=0.016, result_wait=0.0))
    v = np.array([0.3, 0.0, 0.0])
    for k in range(10_000):
        a.on_step(StepResult(f'forged{k}', 0, 0.0, 0.48, 0.48, True, '', v, v, v, v, v,
                             np.array([0.5, 0.5]), v))
    assert len(a._steps) == mod.MAX_STEPS
    for k in range(10_000):      # each gait a window of 2 frames: an attempt ends, reported
        t = 1.0 + 0.1 * k
        for j in range(4):
            a.on_phase(PhaseSample(t + j * 0.008, f'g{k}', 0, 0.0, j == 0, v, v))
    assert len(a._finished) == mod.MAX_FINISHED
