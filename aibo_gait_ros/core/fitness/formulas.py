"""The paper's fitness equations (Röfer 2004, section 3.1), each a pure function:
:func:`motion_error` (eq. 13), :func:`vibration` (eq. 14, population standard deviations),
:func:`fitness` (eq. 15). Their weights and units: :mod:`aibo_gait_ros.core.fitness.config`.
"""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.errors import FitnessError


def motion_error(measured: np.ndarray, requested: np.ndarray, alpha: float) -> float:
    """Eq. (13) for one step: ``|x_m − x_r| + |y_m − y_r| + α·|θ_m − θ_r|``, m/s.

    ``measured`` and ``requested`` are (x, y, θ) in m/s, m/s, rad/s; ``alpha`` in m/rad.
    """
    m = np.asarray(measured, dtype=float)
    r = np.asarray(requested, dtype=float)
    if m.shape != (3,) or r.shape != (3,):
        raise FitnessError(f'measured and requested must be (3,), got {m.shape}, {r.shape}')
    return float(abs(m[0] - r[0]) + abs(m[1] - r[1]) + alpha * abs(m[2] - r[2]))


def vibration(ax: np.ndarray, ay: np.ndarray, az: np.ndarray) -> float:
    """Eq. (14): ``std(a_x) + std(a_y) + std(a_z)`` (population std, ddof 0), m/s²."""
    arrays = [np.asarray(a, dtype=float).ravel() for a in (ax, ay, az)]
    if any(len(a) == 0 for a in arrays):
        raise FitnessError('vibration needs at least one accelerometer sample per axis')
    return float(sum(np.std(a) for a in arrays))


def fitness(error: float, vibration: float, phi: float, beta: float, gamma: float) -> float:
    """Eq. (15): ``exp(φ − β·w − γ·v)`` (positive, for proportional selection)."""
    return float(math.exp(phi - beta * error - gamma * vibration))
