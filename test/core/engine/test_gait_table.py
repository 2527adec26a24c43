"""Gait table: interpolation by requested direction, continuity, validity."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.engine.gait_table import load_gait_table
from aibo_gait_ros.core.schema import load_schema


def test_default_table_loads_and_picks_by_direction():
    """Forward requests weigh the forward entry most, sideways the sideways one."""
    t = load_gait_table()
    names = [e.name for e in t.entries]
    assert names[int(np.argmax(t.weights((0.3, 0.0, 0.0))))] == 'forward'
    assert names[int(np.argmax(t.weights((0.0, 0.15, 0.0))))] == 'left'
    assert names[int(np.argmax(t.weights((0.0, 0.0, -1.5))))] == 'turn_cw'
    assert abs(t.weights((0.1, 0.05, 0.2)).sum() - 1.0) < 1e-12


def test_interpolation_continuous_across_neighbouring_sets():
    """Sweeping the direction from forward through left to backward changes every gene by at most
    a Lipschitz bound per step (softmax: |dw| <= kappa·|ds|), no jumps between neighbouring sets."""
    t = load_gait_table()
    schema = load_schema()
    span = schema.upper - schema.lower
    angles = np.linspace(0.0, math.pi, 721)
    genes = np.array([t.genes_for((0.3 * math.cos(a), 0.15 * math.sin(a), 0.0)) for a in angles])
    step = np.abs(np.diff(genes, axis=0)) / span
    # bound: kappa=4, |ds| = π/720 per sample, genes differ by at most the whole range
    assert step.max() <= 4.0 * (math.pi / 720) * 1.0 + 1e-12
    assert np.all(genes >= schema.lower - 1e-9) and np.all(genes <= schema.upper + 1e-9)


def test_blended_gait_is_valid_and_between_entries():
    """A blended set validates and each gene lies between the entries' extremes."""
    t = load_gait_table()
    g = t.gait_for((0.2, 0.1, 0.5))
    arr = g.as_array()
    entries = np.stack([e.gait.as_array() for e in t.entries])
    assert np.all(arr >= entries.min(0) - 1e-9) and np.all(arr <= entries.max(0) + 1e-9)


def _table_file(tmp_path, change=None, text=None):
    """The default table with one change applied to its data (or replaced by ``text``)."""
    import yaml

    from aibo_gait_ros.core.paths import config_dir
    data = yaml.safe_load((config_dir() / 'gait_tables' / 'ers7_default.yaml').read_text())
    if change:
        change(data)
    p = tmp_path / 'table.yaml'
    p.write_text(text if text is not None else yaml.safe_dump(data))
    return p


@pytest.mark.parametrize('change, text, reason', [
    (lambda d: d['reference'].update(x=0), None, 'reference x must be in [0.001, 100], got 0'),
    (lambda d: d['entries'][1]['overrides'].update(step_sise=70.0), None,
     "entry 'backward': overrides: unknown key 'step_sise'"),
    (lambda d: d.update(sharpnes=8.0), None, "unknown key 'sharpnes'"),
    (lambda d: d['entries'][0].update(prior=0.0), None, "entry 'forward': prior must be in"),
    (lambda d: d['entries'][0].update(direction=[0, 0, 0]), None, 'non-zero direction'),
    (lambda d: d.update(sharpness=float('inf')), None, 'sharpness must be a finite number'),
    (None, 'entries:\n  - {name: forward\n', 'not valid YAML: '),
    (None, 'entries: [{name: a, direction: [1, 0, 0], gait: ers7_initial.yaml}]\n\x00', 'not valid YAML'),
])
def test_a_bad_gait_table_is_a_one_line_error_at_load(tmp_path, change, text, reason):
    """A zero reference speed (it was a ZeroDivisionError at the walking engine's first
    step), an override or a key the format does not know (they were dropped silently), a
    zero prior or direction, an endless sharpness, broken YAML (it was a traceback): each a
    one-line GaitParameterError naming the table file when it is loaded."""
    from aibo_gait_ros.core.errors import GaitParameterError
    p = _table_file(tmp_path, change, text)
    with pytest.raises(GaitParameterError) as err:
        load_gait_table(p)
    msg = str(err.value)
    assert msg.startswith(f'{p}: ') and reason in msg and '\n' not in msg, msg


def test_a_valid_table_file_loads_and_blends_everywhere(tmp_path):
    """The default table written to a file of its own loads and blends valid sets for
    standstill and for requests far beyond its reference speeds (the loaded checks keep
    the blend finite)."""
    t = load_gait_table(_table_file(tmp_path))
    for request in ((0.0, 0.0, 0.0), (30.0, -30.0, 100.0), (-1e-9, 0.0, 0.0)):
        assert np.all(np.isfinite(t.gait_for(request).as_array()))
