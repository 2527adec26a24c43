"""The sensor bridge's logic, free of ROS: lock-step pacing, switch edges, backend options.

Lock-step (DESIGN.md §2, accelerated mode): each published frame carries its sim time; the
bridge advances one frame as soon as the joint command carrying that frame's stamp arrives,
or, after ``timeout`` seconds on the steady (wall) clock, with the last valid command held —
sim time is frozen while it waits, so a sim-time timeout would never fire.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from aibo_gait_ros.core.errors import BackendError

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


@dataclass
class SimBridgeOptions:
    """The sim backend's options as flat bridge parameters (all documented in the node)."""

    noise: bool = True
    field_protocol: bool = True
    fall_at: float = -1.0          # s of sim time; < 0: no fall
    overload: bool = False
    overload_time: float = -1.0    # s; < 0: the robot yaml's value
    power_off_time: float = -1.0   # s; < 0: the robot yaml's value
    substeps: int = 4
    extra: dict[str, Any] = field(default_factory=dict)


def sim_backend_kwargs(opts: SimBridgeOptions, *, seed: int) -> dict[str, Any]:
    """Keyword arguments for ``create_backend('sim', robot, ...)``."""
    from aibo_gait_ros.core.sim import FaultOptions, FieldOptions, NoiseOptions, SimOptions
    if opts.substeps < 4:
        raise BackendError(f'substeps must be >= 4 (physics steps of at most 2 ms), '
                           f'got {opts.substeps}')
    faults = FaultOptions(
        fall_at=opts.fall_at if opts.fall_at >= 0 else None,
        overload=opts.overload,
        overload_time=opts.overload_time if opts.overload_time >= 0 else None,
        power_off_time=opts.power_off_time if opts.power_off_time >= 0 else None)
    sim_opts = SimOptions(substeps=opts.substeps, noise=NoiseOptions(enabled=opts.noise),
                          field=FieldOptions(enabled=opts.field_protocol), faults=faults)
    return {'seed': seed, 'options': sim_opts}


def parse_flat_options(cls: type, values: Mapping[str, Any]) -> Any:
    """A dataclass from a flat mapping, rejecting unknown keys with a clear error."""
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise BackendError(f'unknown option {unknown[0]!r} for {cls.__name__}')
    return cls(**values)
