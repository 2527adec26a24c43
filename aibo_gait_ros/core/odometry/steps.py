"""What the odometry estimator works on and produces per step, and the odometry choices.

:class:`JointFrame` and :class:`PhaseSample` are its inputs (one 8 ms frame; one ``step_phase``
message); :class:`StepResult` is one complete step, mirroring the ``StepOdometry`` message.
An invalid step carries a reason code (``StepResult.reason`` is ``"<code>: <detail>"``):

* ``frame_gap`` — a boundary frame is missing or two successive frames are further apart than
  ``max_gap_frames`` frames; all speeds are NaN: the data are incomplete.
* ``phase_gap`` — the step's ``step_phase`` samples have a gap; speeds are computed, the
  requested/executed means are NaN.
* ``contact_chatter`` — after debouncing a foot still switches more than
  ``max_contact_switches`` times in one step; all speeds are NaN.
* ``no_contact`` — neither hind foot touched the ground; ``low_contact`` — one foot's contact
  fraction is below ``min_contact_fraction``. The paper's numbers (``measured``,
  ``measured_swing``) are kept — they are what eqs. (1)/(12) give, zero displacement for a foot
  without contact — but the exact variant is NaN (underdetermined).

:data:`ODOMETRY_SOURCES` names the odometry choices and :func:`step_speeds` picks a step's
speeds for one of them: the hind feet's (``exact``, ``swing``, ``paper``), those averaged with
the forearms' x and y (``swing_forearm``, ``exact_forearm``), or the rigid-body fit over the
hind paws and the forearm contacts together (``rigid``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry.formulas import NAN3

#: reason codes of an invalid step
FRAME_GAP = 'frame_gap'
PHASE_GAP = 'phase_gap'
CONTACT_CHATTER = 'contact_chatter'
NO_CONTACT = 'no_contact'
LOW_CONTACT = 'low_contact'
#: codes for which the paper's numbers are still the paper's answer (the gait, not the data, is
#: at fault); the fitness may count such steps, see aibo_gait_ros.core.fitness
CONTACT_REASONS = frozenset({NO_CONTACT, LOW_CONTACT})


@dataclass(frozen=True)
class JointFrame:
    """One 8 ms frame: both hind paws' positions in the body frame (m) and their paw switches;
    optionally the front legs' angles (2, 3) rad (lf, rf: ``Forearms.angles``)."""

    stamp: float
    left: np.ndarray            # (2,) or (3,) left hind paw (lh)
    right: np.ndarray           # (2,) or (3,) right hind paw (rh)
    contact_left: bool
    contact_right: bool
    front: np.ndarray | None = None


@dataclass(frozen=True)
class PhaseSample:
    """One ``step_phase`` message: the engine's step clock and the request of this frame."""

    stamp: float
    gait_id: str
    step_index: int
    phase: float
    step_start: bool
    requested: np.ndarray       # (3,) vx, vy, ω as asked, m/s, m/s, rad/s
    executed: np.ndarray        # (3,) after the engine's limits


@dataclass(frozen=True)
class StepResult:
    """The odometry of one complete step; mirrors ``StepOdometry`` (plus ``measured_exact``).

    Speeds are (x, y, θ) in m/s, m/s, rad/s. ``start``/``end`` are the step's boundary stamps
    (sim time); ``StepOdometry.header.stamp`` carries ``end``, and ``start = end − duration``.
    """

    gait_id: str
    step_index: int
    start: float
    end: float
    duration: float
    valid: bool
    reason: str
    measured: np.ndarray          # eqs. (1) + (6)–(8)
    measured_swing: np.ndarray    # eqs. (12) + (6)–(8)
    measured_exact: np.ndarray    # exact variant (docs/design.md, the note on exactness)
    requested: np.ndarray         # request as asked, mean over the step's phase samples
    executed: np.ndarray          # after the engine's limits, mean likewise (forward odometry)
    contact_fraction: np.ndarray  # (2,) left, right: contact time / duration
    #: the front legs' cowling measurement (x, y, NaN); NaN without a Forearms adapter, without
    #: front angles in every frame of the step, or where all speeds are NaN
    measured_forearm: np.ndarray = field(default_factory=lambda: np.array(NAN3))
    #: the rigid-body twist that best explains the two hind stance paws and the forearm
    #: contacts together (:func:`rigid_motion`; not the paper's); NaN without a Forearms
    #: adapter, front angles in every frame, both hind feet in stance and a forearm contact
    measured_rigid: np.ndarray = field(default_factory=lambda: np.array(NAN3))

    @property
    def reason_code(self) -> str:
        """The machine-readable part of ``reason`` ('' for a valid step)."""
        return self.reason.split(':', 1)[0].strip()


#: the odometry choices: the hind feet's speeds, those averaged with the forearms' (x, y), and
#: the rigid-body fit over the hind paws and the forearm contacts together
ODOMETRY_SOURCES = ('exact', 'swing', 'paper', 'swing_forearm', 'exact_forearm', 'rigid')


def step_speeds(step: StepResult, source: str) -> np.ndarray:
    """The (x, y, θ) speeds of ``step`` for the odometry choice ``source`` (ODOMETRY_SOURCES).

    ``<base>_forearm``: x and y are the mean of the base's and ``measured_forearm``'s, θ is the
    base's. The two measure with different legs, and their errors are nearly independent
    (core.odometry.forearm); NaN when either is. ``rigid`` is ``measured_rigid``.
    """
    if source not in ODOMETRY_SOURCES:
        raise OdometryError(f'odometry must be one of {ODOMETRY_SOURCES}, got {source!r}')
    if source == 'rigid':
        return np.asarray(step.measured_rigid, dtype=float)
    base, _, forearm = source.partition('_')
    m = {'exact': step.measured_exact, 'swing': step.measured_swing, 'paper': step.measured}[base]
    if not forearm:
        return np.asarray(m, dtype=float)
    out = np.array(m, dtype=float)
    out[:2] = 0.5 * (out[:2] + np.asarray(step.measured_forearm, dtype=float)[:2])
    return out
