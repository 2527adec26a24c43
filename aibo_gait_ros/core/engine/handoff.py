"""The walking engine's gait queue and its hold for the next gait: which frame may be answered.

Gaits arrive on ``gait_parameters`` with a take-over stamp (the evolution manager's: the robot's
sim time of the previous gait's fitness report plus ``handoff_delay``); each waits in arrival
order until the frame stamped at or after its take-over stamp, and then takes over at the next
step start (:meth:`Handoff.due`). A zero stamp means "at the next step start".

While learning in accelerated mode (``hold``), sim time must wait for the rest of the graph so
that every gait takes over at the same sim time however loaded the machine is:

* once the current gait's fitness report is out (stamp T, from ``fitness`` or the assessor's
  ``fitness/progress``), no frame stamped at or after T + ``handoff_delay`` is answered until
  the next gait has arrived;
* no frame stamped more than ``handoff_delay`` after the assessor's frontier (``fitness/progress``:
  every report up to it is out) is answered, so a report computed late under load cannot let
  the engine walk past the hand-off with the old gait.

A frame that may not be answered is held (:meth:`Handoff.hold_frame`); :meth:`Handoff.release`
gives it back as soon as it may. Each wait lasts at most ``hold_timeout`` s on the steady clock
(:meth:`Handoff.check_timeout`): without a next gait the engine walks on with the current one;
without the assessor's progress it stops waiting for the assessor until progress returns.
At most ``max_pending`` gaits wait (the oldest are dropped). Stamps are integer nanoseconds of
sim time; the steady time is the caller's. No ROS here.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

Frame = TypeVar('Frame')


@dataclass
class Handoff(Generic[Frame]):
    """The gait queue and hold of one walking engine (see the module docstring)."""

    current_id: str                  # the gait walked at start (or the newest received)
    hold: bool = False               # hold_for_next_gait: accelerated mode, learning
    handoff_ns: int = 1_000_000_000  # handoff_delay, ns of sim time
    hold_timeout: float = 4.0        # s of steady time a hold lasts at most
    #: (take-over stamp ns, gait), in arrival order
    pending: list[tuple[int, Any]] = field(default_factory=list)
    last_frame_ns: int = 0           # the newest frame answered
    hold_at: int | None = None       # sim time (ns) from which frames wait for the next gait
    settled_ns: int | None = None    # fitness/progress: every report up to it is out
    progress_lost: bool = False      # a hold timed out without progress: do not wait for it
    given_up: str | None = None      # the gait whose hold for a successor timed out
    held: Frame | None = None        # the frame waiting to be answered
    held_ns: int = 0
    held_since: float = 0.0
    #: gaits waiting at most (a flood of gaits drops the oldest: of gaits due together the
    #: newest takes over anyway); :attr:`dropped` counts those dropped
    max_pending: int = 16
    dropped: int = 0

    @property
    def latest_id(self) -> str:
        return self.current_id

    def on_gait(self, gait: Any, gait_id: str, not_before_ns: int) -> float | None:
        """A new gait, taking over from ``not_before_ns`` (0: at once). Returns how late it came
        (s of sim time past its take-over stamp: that switch is not reproducible), else None."""
        late = None
        if not_before_ns and self.last_frame_ns >= not_before_ns:
            late = (self.last_frame_ns - not_before_ns) * 1e-9
        self.pending.append((not_before_ns, gait))
        if len(self.pending) > self.max_pending:
            del self.pending[:len(self.pending) - self.max_pending]
            self.dropped += 1
        self.current_id = gait_id
        self.hold_at = None
        return late

    def on_report(self, gait_id: str, stamp_ns: int) -> None:
        """The report of ``gait_id`` stamped ``stamp_ns``: the next gait takes over
        ``handoff_ns`` later, if it is the current gait's (and not one given up on)."""
        if gait_id == self.current_id and gait_id != self.given_up:
            self.hold_at = stamp_ns + self.handoff_ns

    def on_progress(self, upto_ns: int) -> bool:
        """The assessor's frontier; True if it returns after a hold gave up waiting for it."""
        if self.settled_ns is None or upto_ns > self.settled_ns:
            self.settled_ns = upto_ns
        if self.progress_lost:
            self.progress_lost = False
            return True
        return False

    def may_step(self, ns: int) -> bool:
        """Whether the frame stamped ``ns`` can be answered now."""
        if not self.hold:
            return True
        if self.hold_at is not None:
            return ns < self.hold_at          # the next gait takes over at hold_at
        if self.settled_ns is None:
            self.settled_ns = ns              # nothing can be reported before the first frame
        # a report not out yet is stamped after settled_ns: its hold starts after this frame
        return self.progress_lost or ns - self.handoff_ns <= self.settled_ns

    def hold_frame(self, frame: Frame, ns: int, steady_now: float) -> None:
        """Keep ``frame`` (stamped ``ns``) until :meth:`release` lets it through."""
        self.held, self.held_ns, self.held_since = frame, ns, steady_now

    def release(self) -> Frame | None:
        """The held frame, once it may be answered (and no longer held); else None."""
        if self.held is not None and self.may_step(self.held_ns):
            frame, self.held = self.held, None
            return frame
        return None

    def check_timeout(self, steady_now: float) -> str | None:
        """After ``hold_timeout`` s of a hold: stop holding. Returns what was given up —
        ``'gait'`` (no next gait: walk on with the current one) or ``'progress'`` (no
        assessor progress: walk on without waiting for it) — else None."""
        if self.held is None or steady_now - self.held_since <= self.hold_timeout:
            return None
        if self.hold_at is not None:
            self.hold_at = None
            self.given_up = self.current_id
            return 'gait'
        self.progress_lost = True
        return 'progress'

    def due(self, now_ns: int) -> list[Any]:
        """The pending gaits whose take-over stamp has come at frame ``now_ns``, oldest first
        (each takes over at the next step start, the last one winning)."""
        self.last_frame_ns = now_ns
        out = []
        while self.pending and self.pending[0][0] <= now_ns:
            out.append(self.pending.pop(0)[1])
        return out
