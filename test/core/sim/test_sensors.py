"""Tests of aibo_gait_ros.core.sim.sensors: paw switch hysteresis/bounce, encoders, accelerometer."""
from __future__ import annotations

import numpy as np

from aibo_gait_ros.core.sim.sensors import Accelerometer, Encoders, PawSwitches


def test_paw_switch_hysteresis() -> None:
    """Without bounce a switch closes at on_force and opens only below off_force."""
    sw = PawSwitches(1.0, 0.6, 0.0)
    rng = np.random.default_rng(0)
    forces = [0.0, 0.9, 1.0, 0.7, 0.61, 0.59, 0.9, 1.2]
    got = [bool(sw.update(np.full(4, f), rng)[0]) for f in forces]
    assert got == [False, False, True, True, True, False, False, True]


def test_paw_switch_bounce() -> None:
    """With bounce probability 1 every change reads the old state once more (on-off-on)."""
    sw = PawSwitches(1.0, 0.6, 1.0)
    rng = np.random.default_rng(0)
    got = [bool(sw.update(np.full(4, f), rng)[0]) for f in [0, 2, 2, 2, 0, 0, 0]]
    assert got == [False, True, False, True, False, True, False]


def test_encoder_quantisation() -> None:
    """Noise-free encoders return multiples of the resolution nearest the true angle."""
    enc = Encoders(0.0, 0.001)
    out = enc.read(np.array([0.0104, -0.0026]), np.random.default_rng(0))
    np.testing.assert_allclose(out, [0.010, -0.003])


def test_accelerometer_clips_to_range() -> None:
    """Readings are clipped to the sensor's ±range (the ERS-7's ±2 g)."""
    acc = Accelerometer(0.0, 19.6)
    np.testing.assert_allclose(acc.read(np.array([30.0, -25.0, 9.81]), np.random.default_rng(0)),
                               [19.6, -19.6, 9.81])
