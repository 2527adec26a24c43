"""Gait table: interpolation by requested direction, continuity, validity."""
from __future__ import annotations

import math

import numpy as np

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
