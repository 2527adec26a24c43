"""The sensor bridge's pacing, free of ROS: lock-step frames, switch edges, the pause hold.

Accelerated mode (docs/design.md, "Lock-step"): each published frame carries its sim time; the
bridge advances one frame as soon as the joint command carrying that frame's stamp arrives,
or, after ``timeout`` seconds on the steady (wall) clock, with the last valid command held —
sim time is frozen while it waits, so a sim-time timeout would never fire. Real-time mode:
frames at 125 Hz of the steady clock, as a real robot sends them.
"""
from __future__ import annotations

from dataclasses import dataclass

#: how frames are paced: in lock-step with the walking engine on the robot's own sim time, or at
#: wall-clock pace as with a real robot (the sensor bridge's and the walking engine's clock_mode)
CLOCK_MODES = ('accelerated', 'realtime')

#: s of sim time at which the sensor bridge (re)starts the robot on the first command in
#: accelerated mode; the walking engine's ``start_time`` in the learn graph
START_TIME = 10.0


def stamp_ns(t: float) -> int:
    """Seconds -> integer nanoseconds, the unit stamps are compared in."""
    return int(round(t * 1e9))


@dataclass
class LockStep:
    """Which frame the bridge waits for, and since when (steady clock)."""

    timeout: float
    waiting_ns: int | None = None
    since: float = 0.0
    timeouts: int = 0

    def published(self, stamp: float, steady_now: float) -> None:
        self.waiting_ns, self.since = stamp_ns(stamp), steady_now

    def answers(self, command_stamp_ns: int) -> bool:
        """True if a command with this stamp answers the frame being waited for."""
        return self.waiting_ns is not None and command_stamp_ns == self.waiting_ns

    def timed_out(self, steady_now: float) -> bool:
        if self.waiting_ns is not None and steady_now - self.since >= self.timeout:
            self.timeouts += 1
            return True
        return False

    def advanced(self) -> None:
        self.waiting_ns = None


@dataclass
class EdgeDetector:
    """Rising and falling edges of a boolean signal (the back switch)."""

    state: bool = False

    def update(self, value: bool) -> bool | None:
        """The new value on an edge, None otherwise."""
        value = bool(value)
        if value != self.state:
            self.state = value
            return value
        return None
