"""The gait-parameter schema and the Table 1 gait files."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import (GaitParameterError, gait_from_array, load_gait,
                                       load_schema, save_gait, validate_gait)

# Table 1 of the paper (ERS-210, initial -> best), in the schema's names.
TABLE1 = {
    'front_z_offset': (76.85, 58.97), 'front_y_offset': (78.1, 67.24),
    'front_x_offset': (55.88, 63.26), 'front_step_height': (5.0, 6.14),
    'front_tilt': (-0.25, -0.48), 'front_ground_phase': (0.5, 0.64),
    'front_lift_phase': (0.06, 0.04), 'front_lowering_phase': (0.06, 0.12),
    'rear_z_offset': (108.72, 111.54), 'rear_y_offset': (76.95, 58.09),
    'rear_x_offset': (-45.216, -35.96), 'rear_step_height': (24.0, 27.27),
    'rear_tilt': (0.05, 0.12), 'rear_ground_phase': (0.5, 0.34),
    'rear_lift_phase': (0.06, 0.19), 'rear_lowering_phase': (0.06, -0.02),
    'step_size': (76.0, 89.77), 'step_duration': (0.64, 0.512),
    'rear_front_x_speed_ratio': (1.1, 1.0), 'rear_phase_shift': (0.0, -0.012),
    'body_shift_x_ratio': (0.0, 1.12), 'body_shift_y_ratio': (0.0, -0.10),
    'body_shift_phase_offset': (0.0, 0.35),
}
OMNI = ('sideways_step_size', 'rotation_step_size', 'rear_front_y_speed_ratio')


def test_schema_has_26_parameters_with_unit_bounds_radius_meaning():
    """26 parameters (paper section 4: 23 of Table 1 + 3 omni-directional), fully described."""
    s = load_schema()
    assert len(s.names) == 26 and len(set(s.names)) == 26
    assert set(s.names) == set(TABLE1) | set(OMNI)
    for spec in s.specs:
        assert spec.unit and spec.meaning
        assert spec.lower < spec.upper and 0 < spec.radius < spec.upper - spec.lower


@pytest.mark.parametrize('which', [0, 1], ids=['initial', 'best'])
def test_table1_files_hold_table1_values(which):
    """The Table 1 files load and hold exactly the paper's values."""
    name = ('ers210_table1_initial', 'ers210_table1_best')[which]
    g = load_gait(config_dir() / 'gaits' / f'{name}.yaml')
    assert g.gait_id == name            # a gait loaded from a file reports the file's stem
    for k, v in TABLE1.items():
        assert g[k] == pytest.approx(v[which]), k


def test_table1_lacking_parameters_are_marked_neutral_defaults():
    """The three parameters Table 1 lacks carry defaults marked as such in both files."""
    for name in ('ers210_table1_initial', 'ers210_table1_best'):
        text = (config_dir() / 'gaits' / f'{name}.yaml').read_text()
        for p in OMNI:
            line = next(li for li in text.splitlines() if li.strip().startswith(p + ':'))
            assert 'neutral default' in line and 'not in Table 1' in line


def _initial() -> dict:
    return dict(load_gait(config_dir() / 'gaits' / 'ers210_table1_initial.yaml').values)


@pytest.mark.parametrize('change, expected', [
    (lambda v: v.update(bogus=1.0), "unknown parameter 'bogus'"),
    (lambda v: v.pop('step_size'), "missing parameter 'step_size'"),
    (lambda v: v.update(step_duration=math.nan), "'step_duration' is not finite (nan)"),
    (lambda v: v.update(front_tilt=math.inf), "'front_tilt' is not finite (inf)"),
    (lambda v: v.update(rear_z_offset=-math.inf), "'rear_z_offset' is not finite (-inf)"),
    (lambda v: v.update(step_size=1000.0), "'step_size' = 1000.0 mm is outside"),
    (lambda v: v.update(front_ground_phase=-0.5), "'front_ground_phase' = -0.5 ratio is outside"),
    (lambda v: v.update(step_size='fast'), "'step_size' must be a number, got 'fast'"),
], ids=['unknown', 'missing', 'nan', 'inf', '-inf', 'above', 'below', 'not-a-number'])
def test_bad_gait_input_raises_clear_error(change, expected):
    """Each kind of bad input raises GaitParameterError naming the parameter and value."""
    values = _initial()
    change(values)
    with pytest.raises(GaitParameterError) as err:
        validate_gait(values)
    assert expected in str(err.value)


def test_bad_gait_file_raises_clear_error(tmp_path):
    """A file with a NaN, or not YAML at all, gives the error naming file and parameter."""
    values = _initial()
    values['rear_tilt'] = float('nan')
    p = tmp_path / 'bad.yaml'
    p.write_text(yaml.safe_dump({'parameters': values}))
    with pytest.raises(GaitParameterError, match=r"bad\.yaml: parameter 'rear_tilt' is not finite"):
        load_gait(p)
    p.write_text('parameters: [1, 2')
    with pytest.raises(GaitParameterError, match='not valid YAML'):
        load_gait(p)
    with pytest.raises(GaitParameterError, match='cannot read'):
        load_gait(tmp_path / 'missing.yaml')


def test_save_then_load_round_trips(tmp_path):
    """save_gait writes a file load_gait reads back to identical values."""
    s = load_schema()
    g = gait_from_array(s.clip(_initial_array() + 0.5 * s.radius), 'x', s, robot='ers7')
    p = save_gait(g, tmp_path / 'best_gait.yaml', comment='test')
    back = load_gait(p)
    assert back.gait_id == 'best_gait' and back.robot == 'ers7'
    np.testing.assert_array_equal(back.as_array(s), g.as_array(s))


def test_gait_from_array_rejects_wrong_length():
    """A gene vector of the wrong length is a clear error, not an index error."""
    with pytest.raises(GaitParameterError, match='expected 26 genes'):
        gait_from_array(np.zeros(25), 'short')


def _initial_array() -> np.ndarray:
    s = load_schema()
    return np.array([_initial()[n] for n in s.names])
