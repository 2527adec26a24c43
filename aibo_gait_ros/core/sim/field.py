"""The paper's field protocol: near the end of the field a person picks the robot up.

The robot walks on a 4.2 m × 2.7 m field (world origin at its centre, x along its length).
When it comes within ``margin`` of an edge while moving towards it (filtered ground-truth
velocity), the protocol runs: *press* (back switch pressed, robot still on the ground),
*lift* (raised by ``lift_height``), *turn* (yaw + 180°, moved ``setback`` towards the field's
inside), *lower* (set down where it was lifted, shifted by the setback), *release* (standing
on the floor, switch still pressed), then the switch is released and walking resumes. While
lifted, turning and lowering, a "hand" holds the trunk: a PD force/torque towards the
scripted pose plus gravity compensation, applied as an external force, so the physics and the
accelerometer stay consistent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class FieldOptions:
    """Field size (m) and protocol timings (s)."""

    enabled: bool = True
    length: float = 4.2
    width: float = 2.7
    margin: float = 0.3
    min_speed: float = 0.02        # m/s towards the edge (filtered) before the protocol fires
    velocity_filter: float = 0.5   # s, time constant of the velocity filter
    press_time: float = 0.3
    lift_time: float = 0.6
    turn_time: float = 1.0
    lower_time: float = 0.6
    release_time: float = 0.4
    lift_height: float = 0.10
    setback: float = 0.1


PHASES = ('walk', 'press', 'lift', 'turn', 'lower', 'release')


def _smooth(s: float) -> float:
    """Smoothstep 0..1 with zero slope at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


class FieldProtocol:
    """State machine of the pick-up-and-turn protocol, stepped once per frame."""

    def __init__(self, options: FieldOptions) -> None:
        self.options = options
        self.phase = 'walk'
        self.turns = 0
        self._t_phase = 0.0
        self._vel = [0.0, 0.0]   # filtered velocity, Python floats (updated every frame)
        self._start = np.zeros(3)
        self._start_yaw = 0.0
        self._shift = np.zeros(2)
        o = options
        self._hx = 0.5 * o.length - o.margin   # half the field less the margin
        self._hy = 0.5 * o.width - o.margin
        self._next = {'press': ('lift', o.press_time), 'lift': ('turn', o.lift_time),
                      'turn': ('lower', o.turn_time), 'lower': ('release', o.lower_time),
                      'release': ('walk', o.release_time)}

    def reset(self) -> None:
        """Back to walking, filter cleared."""
        self.phase = 'walk'
        self._vel = [0.0, 0.0]

    @property
    def switch_pressed(self) -> bool:
        """The back switch is pressed in every phase but walking."""
        return self.phase != 'walk'

    @property
    def holding(self) -> bool:
        """The hand holds the trunk (lift, turn, lower)."""
        return self.phase in ('lift', 'turn', 'lower')

    def update(self, t: float, dt: float, position: Sequence[float] | np.ndarray, yaw: float,
               velocity: Sequence[float] | np.ndarray) -> None:
        """Advance the state machine at the end of a frame (ground-truth pose and velocity:
        (3,) world position and linear velocity)."""
        o = self.options
        if not o.enabled:
            return
        a = dt / max(o.velocity_filter, dt)
        vx, vy = self._vel
        self._vel = [vx + a * (float(velocity[0]) - vx), vy + a * (float(velocity[1]) - vy)]
        if self.phase == 'walk':
            x, y = float(position[0]), float(position[1])
            if -self._hx <= x <= self._hx and -self._hy <= y <= self._hy:
                return   # inside the margins (the common case; a NaN goes on)
            out = self._outward(position[:2])
            if out is not None and float(np.array(self._vel) @ out) > o.min_speed:
                self._begin('press', t)
                self._start = np.array(position, dtype=float)
                self._start_yaw = yaw
                self._shift = -o.setback * out
            return
        elapsed = t - self._t_phase
        nxt = self._next[self.phase]
        if elapsed >= nxt[1] - 1e-9:
            if self.phase == 'release':
                self.turns += 1
                self._vel = [0.0, 0.0]
            self._begin(nxt[0], t)

    def _begin(self, phase: str, t: float) -> None:
        self.phase = phase
        self._t_phase = t

    def _outward(self, xy: Sequence[float] | np.ndarray) -> np.ndarray | None:
        """Unit outward normal of the nearest edge within the margin, else None."""
        hx, hy = self._hx, self._hy
        n = np.zeros(2)
        if xy[0] > hx:
            n[0] = 1.0
        elif xy[0] < -hx:
            n[0] = -1.0
        if xy[1] > hy:
            n[1] = 1.0
        elif xy[1] < -hy:
            n[1] = -1.0
        norm = float(np.linalg.norm(n))
        return None if norm == 0.0 else n / norm

    def target(self, t: float) -> tuple[np.ndarray, float]:
        """Scripted trunk position (3,) and yaw at time t while holding."""
        x, y, z, yaw = self.target_values(t)
        return np.array([x, y, z]), yaw

    def target_values(self, t: float) -> tuple[float, float, float, float]:
        """:meth:`target` as Python floats x, y, z, yaw (the hand evaluates it every physics
        step)."""
        o = self.options
        elapsed = t - self._t_phase
        x, y, z = self._start.tolist()
        yaw = self._start_yaw
        if self.phase == 'lift':
            z += o.lift_height * _smooth(elapsed / o.lift_time)
        elif self.phase == 'turn':
            s = _smooth(elapsed / o.turn_time)
            z += o.lift_height
            sx, sy = self._shift.tolist()
            x += s * sx
            y += s * sy
            yaw += math.pi * s
        elif self.phase == 'lower':
            z += o.lift_height * (1.0 - _smooth(elapsed / o.lower_time)) + 0.003
            sx, sy = self._shift.tolist()
            x += sx
            y += sy
            yaw += math.pi
        return x, y, z, yaw
