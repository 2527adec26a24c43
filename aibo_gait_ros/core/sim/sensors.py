"""Sensor models of the simulated Aibo: encoders, paw switches, accelerometer.

Every model draws its noise from the injected ``numpy.random.Generator`` and draws the same
number of values every frame, so a seed fixes the whole sensor stream.

The models run once per 8 ms frame on 3 or 4 values, where a numpy call costs more than the
arithmetic: the paw switches and the accelerometer work on Python floats, one IEEE double
operation for each of numpy's element operations in the same order, so the readings are the
same bits as elementwise numpy would give. The noise is still drawn as one vector per sensor
and frame (the draw order and count fix the stream).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class NoiseOptions:
    """Overrides of the robot yaml's sensor noise; None keeps the yaml value.

    ``enabled=False`` turns every noise source off (encoder noise, switch bounce, accelerometer
    noise); quantisation and thresholds stay.
    """

    enabled: bool = True
    encoder_noise: float | None = None          # rad std
    encoder_resolution: float | None = None     # rad
    accel_noise: float | None = None            # m/s² std
    paw_bounce_probability: float | None = None


class Encoders:
    """Joint angle readings: Gaussian noise, then quantisation to the encoder's resolution."""

    def __init__(self, noise: float, resolution: float) -> None:
        self.noise = float(noise)
        self.resolution = float(resolution)

    def read(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Measured angles for true angles ``q`` (rad): a new array.

        ``q + noise·z``, then ``rint(meas / resolution) · resolution`` (``np.round`` with no
        decimals is ``np.rint``), computed in place in the array that holds the draws."""
        meas = rng.standard_normal(q.shape)
        meas *= self.noise
        meas += q
        if self.resolution > 0.0:
            meas /= self.resolution
            np.rint(meas, out=meas)
            meas *= self.resolution
        return meas

    def values(self, q: Sequence[float], z: Sequence[float]) -> list[float]:
        """:meth:`read` of angles ``q`` with the standard normal draws ``z`` given, on Python
        floats: the same bits as :meth:`read`. ``round`` rounds half to even like ``np.rint``;
        a zero keeps the sign ``rint`` gives it; a NaN or an infinite angle (which ``round``
        refuses) goes through numpy."""
        noise, res = self.noise, self.resolution
        meas = [a + noise * e for a, e in zip(q, z)]
        if res <= 0.0:
            return meas
        copysign = math.copysign
        try:   # round(x) * res is 0.0 (false) exactly when rint(x) is ±0.0
            return [round(x) * res or copysign(0.0, x) * res for x in [v / res for v in meas]]
        except (ValueError, OverflowError):
            a = np.array(meas)
            a /= res
            np.rint(a, out=a)
            a *= res
            return a.tolist()


class PawSwitches:
    """Four binary paw switches: close at ``on_force``, open below ``off_force`` (hysteresis);
    after each change of state a switch bounces with ``bounce_probability``: it reads the old
    state again for one frame (on-off-on / off-on-off), as a microswitch does.
    """

    def __init__(self, on_force: float, off_force: float, bounce_probability: float) -> None:
        self.on_force = float(on_force)
        self.off_force = float(off_force)
        self.bounce_probability = float(bounce_probability)
        self._state = [False] * 4
        self._bounce = [False] * 4

    @property
    def state(self) -> np.ndarray:
        """(4,) bool: the switches' debounced state (a new array)."""
        return np.array(self._state, dtype=bool)

    def reset(self, force: Sequence[float] | np.ndarray) -> np.ndarray:
        """Set the switches from ``force`` without bouncing; return the reading."""
        on = self.on_force
        self._state = [bool(f >= on) for f in _floats(force)]
        self._bounce = [False] * 4
        return self.state

    def update(self, force: Sequence[float] | np.ndarray,
               rng: np.random.Generator) -> np.ndarray:
        """Reading for this frame given the paws' normal forces (N): a new (4,) bool array.

        Four uniform draws every frame, used where a switch changed state."""
        return np.array(self.update_values(force, rng), dtype=bool)

    def update_values(self, force: Sequence[float] | np.ndarray,
                      rng: np.random.Generator) -> list[bool]:
        """:meth:`update` as a new list of 4 bools."""
        draws = rng.random(4).tolist()
        on, off = self.on_force, self.off_force
        state, bounce = self._state, self._bounce
        new = [f >= off if old else f >= on for f, old in zip(_floats(force), state)]
        if new == state and True not in bounce:   # the common frame: nothing to do
            return new
        p = self.bounce_probability
        reading = []
        for i, (n, old, b) in enumerate(zip(new, state, bounce)):
            if n != old:
                reading.append(n)
                bounce[i] = draws[i] < p
            else:   # a bounce scheduled at the previous change reads the old state once
                reading.append(old != b)
                bounce[i] = False
        self._state = new
        return reading


def _floats(values: Sequence[float] | np.ndarray) -> Sequence[float]:
    """Python floats of a short vector (an array's ``tolist``: exact)."""
    return values.tolist() if isinstance(values, np.ndarray) else values


class Accelerometer:
    """3-axis accelerometer: specific force plus Gaussian noise, clipped to its range."""

    def __init__(self, noise: float, limit: float) -> None:
        self.noise = float(noise)
        self.limit = float(limit)

    def read(self, specific_force: Sequence[float] | np.ndarray,
             rng: np.random.Generator) -> np.ndarray:
        """Measured acceleration (m/s², body frame) for the true specific force (3,): a new
        array. ``clip(a + noise·z, -limit, limit)``, per axis (a NaN stays NaN, as in
        ``np.clip``)."""
        return np.array(self.values(specific_force, rng.standard_normal(3).tolist()))

    def values(self, specific_force: Sequence[float] | np.ndarray,
               z: Sequence[float]) -> list[float]:
        """:meth:`read` with the 3 standard normal draws ``z`` given, as Python floats."""
        z0, z1, z2 = z
        a0, a1, a2 = _floats(specific_force)
        noise, hi = self.noise, self.limit
        lo = -hi
        v0, v1, v2 = a0 + noise * z0, a1 + noise * z1, a2 + noise * z2
        return [lo if v0 < lo else (hi if v0 > hi else v0),
                lo if v1 < lo else (hi if v1 > hi else v1),
                lo if v2 < lo else (hi if v2 > hi else v2)]
