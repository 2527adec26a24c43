"""The engine walking on the MuJoCo simulator: Table 1 gaits, the ERS-7 start gait, signs."""
from __future__ import annotations

import dataclasses

import pytest

from aibo_gait_ros.core.trial.walk import evaluate_gait
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import load_gait


def _gait(name: str):
    return load_gait(config_dir() / 'gaits' / f'{name}.yaml')


def test_table1_initial_walks_forward_on_front_knees():
    """ERS-210 Table 1 initial: > 0.1 m/s ground truth over 5 s, not fallen; front paw
    switches stay open, hind switches close each step (the paper's knee walking)."""
    r = evaluate_gait('ers210', _gait('ers210_table1_initial'), seconds=5.0)
    assert not r['fell']
    assert r['speed_ground_truth']['x'] > 0.1
    sw = r['paw_switch_fraction']
    assert sw['lf'] == 0.0 and sw['rf'] == 0.0
    assert sw['lh'] > 0.2 and sw['rh'] > 0.2
    assert r['leg_contact_fraction']['lf'] > 0.2   # the cowling carries the front


def test_table1_best_faster_than_initial():
    """ERS-210 Table 1 best set walks forward without falling and faster than the initial set
    (the paper's order on the real robot: the best set is the learned improvement), by at
    least 20 % (measured 0.284 vs 0.209 m/s, docs/engine.md); front paws never close."""
    best = evaluate_gait('ers210', _gait('ers210_table1_best'), seconds=5.0)
    init = evaluate_gait('ers210', _gait('ers210_table1_initial'), seconds=5.0)
    assert not best['fell'] and not init['fell']
    assert best['speed_ground_truth']['x'] > 1.2 * init['speed_ground_truth']['x'] > 0.12
    assert best['paw_switch_fraction']['lf'] == 0.0


@pytest.mark.parametrize('seed', range(5))
def test_ers7_initial_walks(seed):
    """ERS-7 start gait: at least 0.15 m/s forward without falling, five seeds."""
    r = evaluate_gait('ers7', _gait('ers7_initial'), seconds=5.0, seed=seed)
    assert not r['fell'] and r['speed_ground_truth']['x'] >= 0.15


@pytest.mark.parametrize('request_, axis, sign', [
    ((-0.1, 0.0, 0.0), 'x', -1), ((0.0, 0.06, 0.0), 'y', 1), ((0.0, -0.06, 0.0), 'y', -1),
    ((0.0, 0.0, 0.5), 'theta', 1), ((0.0, 0.0, -0.5), 'theta', -1)])
def test_signs_in_ground_truth(request_, axis, sign):
    """REP-103 signs: -x backward, +y left, +theta counter-clockwise, in ground truth."""
    r = evaluate_gait('ers7', _gait('ers7_initial'), seconds=4.0, request=request_)
    assert not r['fell']
    assert sign * r['speed_ground_truth'][axis] > 0.0


def test_vibration_realistic_and_gait_dependent():
    """Eq. (14) on the ERS-7 start gait is a few m/s² (2-8; the paper calls its gaits smooth,
    measured 6.0), and a jerkier variant — the same gait with a 20 mm body sway (body shift x
    ratio 2.0, twice-per-step: ~(2π·3.1 Hz)²·0.02 m ≈ 8 m/s² of surge) — shakes at least 25 %
    more (measured 8.7): the fitness's vibration term can tell gaits apart."""
    g = _gait('ers7_initial')
    base = evaluate_gait('ers7', g, seconds=5.0)
    v = dict(g.values)
    v['body_shift_x_ratio'] = 2.0
    jerky = evaluate_gait('ers7', dataclasses.replace(g, values=v, gait_id='jerky'), seconds=5.0)
    assert not base['fell'] and not jerky['fell']
    assert 2.0 < base['vibration'] < 8.0
    assert jerky['vibration'] > 1.25 * base['vibration']
