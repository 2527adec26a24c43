"""Matching ``~/pause`` calls to the back-switch edges they answer: the stamp a pause takes.

The sensor bridge publishes each back-switch edge on ``back_switch/edge``, stamped with the
frame at which the switch changed, and then calls the assessor's ``~/pause`` service. The pause
takes effect at the edge's stamp, not at the call's arrival (:meth:`~aibo_gait_ros.core.fitness.
assessor.FitnessAssessor.pause`), so the two must be paired, whichever arrives first:

* an edge that arrives first waits, unclaimed, for its call (:meth:`PauseMatcher.claim`; older
  edges of the other direction are stale and dropped, and at most ``keep`` edges are kept);
* a call that arrives first waits for its edge (:meth:`PauseMatcher.wait`) for at most
  ``edge_wait`` s of steady time (:meth:`PauseMatcher.expired`); then it takes effect at the
  newest step phase seen.

A press that takes effect with no edge (a stray call, a user's own, or one whose edge never
came) is *unconfirmed*: unless an edge to pressed confirms it or a release ends it, it expires
after ``unconfirmed`` s of steady time (:meth:`PauseMatcher.press_expired`) and the assessment
resumes, so that one stray call cannot stop assessment for good.

Each waiting call carries an opaque token (the node's future). No ROS here.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any


@dataclass
class PauseMatcher:
    """Pairs pause calls with stamped back-switch edges (see the module docstring)."""

    edge_wait: float = 0.5          # s (steady) a call waits for its edge
    keep: int = 16                  # unclaimed edges kept at most
    unconfirmed: float = 30.0       # s (steady) an unconfirmed press lasts; 0: until released
    #: steady deadline of the unconfirmed press in effect, else None
    unconfirmed_until: float | None = None
    #: stamped edges (pressed, stamp) not yet claimed by a call
    edges: deque[tuple[bool, float]] = field(default_factory=deque)
    #: calls waiting for their edge: (pressed, token, steady deadline)
    waiting: deque[tuple[bool, Any, float]] = field(default_factory=deque)

    def on_edge(self, pressed: bool, stamp: float) -> Any | None:
        """A stamped edge. Returns the token of the waiting call it answers (its pause takes
        effect at ``stamp``), or None: the edge waits for its call."""
        if pressed:
            self.unconfirmed_until = None       # the switch is really pressed
        if self.waiting and self.waiting[0][0] == pressed:
            return self.waiting.popleft()[1]
        self.edges.append((bool(pressed), float(stamp)))
        while len(self.edges) > self.keep:
            self.edges.popleft()
        return None

    def claim(self, pressed: bool) -> float | None:
        """The stamp of the oldest unclaimed edge to ``pressed`` (older edges the other way are
        stale and dropped), or None."""
        while self.edges:
            value, stamp = self.edges.popleft()
            if value == pressed:
                return stamp
        return None

    def wait(self, pressed: bool, token: Any, steady_now: float) -> None:
        """A call with no edge yet: it waits until ``steady_now + edge_wait``."""
        self.waiting.append((bool(pressed), token, steady_now + self.edge_wait))

    def applied(self, pressed: bool, stamp: float | None, steady_now: float) -> None:
        """A pause took effect (``stamp`` None: no edge confirmed it)."""
        if pressed and stamp is None:
            if self.unconfirmed_until is None and self.unconfirmed > 0:
                self.unconfirmed_until = steady_now + self.unconfirmed
        else:
            self.unconfirmed_until = None

    def press_expired(self, steady_now: float) -> bool:
        """True (once) when the unconfirmed press in effect has lasted ``unconfirmed`` s."""
        if self.unconfirmed_until is not None and steady_now >= self.unconfirmed_until:
            self.unconfirmed_until = None
            return True
        return False

    def expired(self, steady_now: float) -> list[tuple[bool, Any]]:
        """The waiting calls whose edge did not come in time, oldest first."""
        out = []
        while self.waiting and steady_now >= self.waiting[0][2]:
            pressed, token, _ = self.waiting.popleft()
            out.append((pressed, token))
        return out
