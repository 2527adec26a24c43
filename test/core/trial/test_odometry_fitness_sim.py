"""Odometry and fitness cores on the simulator (no ROS): ground truth, and the field protocol."""
from __future__ import annotations

import numpy as np
import pytest

from aibo_gait_ros.bench import fitness_validity
from aibo_gait_ros.bench.fitness_validity import spearman
from aibo_gait_ros.bench.odometry import run_one
from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.trial.walk import run_trial, truth_speed
from aibo_gait_ros.core.fitness.config import FitnessConfig
from aibo_gait_ros.core.paths import config_dir, default_gait
from aibo_gait_ros.core.schema import load_gait


@pytest.mark.parametrize('robot, gait, request_, axis', [
    ('ers210', 'ers210_table1_initial', (0.45, 0.0, 0.0), 0),
    ('ers7', 'ers7_initial', (0.6, 0.0, 0.0), 0),
    ('ers7', 'ers7_initial', (0.0, 0.3, 0.0), 1),
    ('ers7', 'ers7_initial', (0.0, 0.0, 2.0), 2),
], ids=['ers210-forward', 'ers7-forward', 'ers7-sideways', 'ers7-turning'])
def test_exact_odometry_follows_ground_truth_loosely(robot, gait, request_, axis):
    """Exact-variant displacement along the requested axis: right sign, within a factor 2 of truth.

    Loose on purpose: docs/bench/odometry.json measures 13–60 % errors on this simulator
    (hind paws slip in stance); this catches sign errors and broken pipelines.
    """
    r = run_one(robot, gait, request_, seconds=5.0)
    assert r['steps'] >= 5 and not r['fell']
    true, est = r['true_final'][axis], r['exact']['final'][axis]
    assert true * est > 0
    assert 0.5 < est / true < 2.0


def test_spearman_hand_cases():
    """Spearman ρ: monotone → 1, reversed → −1, ties take mean ranks (scipy's values)."""
    assert spearman([1, 2, 3, 4], [10, 20, 30, 100]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    # ranks x (1, 2.5, 2.5, 4), y (1, 2, 3, 4): ρ = 0.9487 (scipy.stats.spearmanr)
    assert spearman([1, 2, 2, 3], [1, 2, 3, 4]) == pytest.approx(0.9486833, abs=1e-6)


def test_walk_across_the_field_end_keeps_assessing():
    """Field protocol (press, lift, turn, release): the interrupted attempt reports nothing, the
    assessment restarts at the release and reports a valid window lying after it."""
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    t = run_trial('ers7', gait, seconds=11.0, start=(1.3, 0.0, 0.0),
                  fitness_odometry=('swing', 'exact'), until_reported=1.0)
    presses = [s for s, p in t.pauses if p]
    releases = [s for s, p in t.pauses if not p]
    assert len(presses) == 1 and len(releases) == 1 and releases[0] > presses[0]
    # the robot walked towards +x, was turned round and walks back: true yaw ≈ π afterwards
    assert abs(abs(t.truth_pose[-1, 2]) - np.pi) < 0.5
    for choice in ('swing', 'exact'):
        reports = t.fitness[choice]
        assert len(reports) == 1, choice
        r = reports[0]
        assert r.status == 'ok' and r.valid and r.steps_assessed >= 3
        assert r.window_start >= releases[0] + 2.0 - 1e-6      # transition after the release
        assert r.window_end == pytest.approx(r.window_start + 3.0, abs=1e-6)


def test_fitness_validity_perturbs_the_robots_own_start_gait():
    """`bench fitness-validity -o robot=ers210` perturbs the paper's Table 1 initial gait, not
    the ERS-7's: its unperturbed first row walks exactly as that gait walks alone (the same
    simulator seed), and the ERS-7's start gait on the same robot (what the benchmark walked
    before) walks measurably differently."""
    res = fitness_validity.run(n=1, seed=0, robot='ers210')
    assert res['gait'] == 'ers210_table1_initial'
    trial = run_trial('ers210', load_gait(default_gait('ers210')), seconds=5.0,
                      request=as_fast_as_possible('ers210'), seed=0,
                      fitness=FitnessConfig(transition=2.0, assess=3.0), fitness_odometry=())
    assert res['rows'][0]['speed_truth'] == pytest.approx(
        float(truth_speed(trial, 250, 625)[0]), abs=1e-9)
    ers7 = run_trial('ers210', load_gait(default_gait('ers7')), seconds=5.0,
                     request=as_fast_as_possible('ers210'), seed=0,
                     fitness=FitnessConfig(transition=2.0, assess=3.0), fitness_odometry=())
    assert abs(res['rows'][0]['speed_truth'] - float(truth_speed(ers7, 250, 625)[0])) > 1e-3
