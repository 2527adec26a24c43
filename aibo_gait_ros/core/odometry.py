"""Proprioceptive odometry from the hind feet (Röfer 2004, section 2.2; DESIGN.md §3).

Two layers:

* Pure functions on arrays, one per equation of the paper, hand-checkable:
  :func:`ground_offset` (eq. 1), :func:`swing_compensated_offset` (eq. 12),
  :func:`measured_speeds` (eqs. 6–8, exactly as the paper writes them) and the exact variant
  :func:`exact_speeds` (rigid-body least squares, DESIGN.md §3 "Note on exactness").
* :class:`OdometryEstimator`, an event-driven state machine that a ROS node feeds message by
  message (joint positions, foot contacts, step phases) and that returns one
  :class:`StepResult` per complete step plus the integrated :class:`OdomState`.

Frames and units: SI, REP-103 body frame (x forward, y left, z up), stamps in seconds of sim
time. A foot position is the paw's (x, y) in the body frame; a foot standing on the ground
while the body moves with the twist (vx, vy, ω) moves in the body frame with the velocity
(−vx + ω·py, −vy − ω·px).

Step segmentation. In ``phase`` mode (the default) a step runs from one ``step_start`` phase
sample (stamp ``ta``) to the next (``tb``); its frame pairs are those with the later frame in
(ta, tb], i.e. the paper's ``t = ta+1 .. tb``, so consecutive steps share the boundary frame and
every frame pair belongs to exactly one step. The engine stamps ``step_phase`` with the stamp of
the joint frame it answers (lock-step); a boundary is snapped to the joint frame within half a
frame of it. In ``contact`` mode (for an engine that publishes no ``step_phase``) a step runs
from one touchdown of the reference hind foot to its next touchdown.

Robustness. Each step is checked, in this order, and marked invalid with a reason code
(``StepResult.reason`` is ``"<code>: <detail>"``):

* ``frame_gap`` — a boundary frame is missing or two successive frames are further apart than
  ``max_gap_frames`` frames (a dropped frame, or one that arrived after its step was closed);
  all speeds are NaN: the data are incomplete.
* ``phase_gap`` — the step's ``step_phase`` samples have a gap; speeds are computed, the
  requested/executed means are NaN.
* ``contact_chatter`` — after debouncing (runs shorter than ``debounce_frames`` frames are
  removed, gaps first, then contacts) a foot still switches more than
  ``max_contact_switches`` times in one step; all speeds are NaN.
* ``no_contact`` — neither hind foot touched the ground (after debouncing); ``low_contact`` —
  one foot's contact fraction is below ``min_contact_fraction``. The paper's numbers
  (``measured``, ``measured_swing``) are kept — they are what eqs. (1)/(12) give, zero
  displacement for a foot without contact — but the exact variant is NaN (underdetermined).

Beside the hind feet, not the paper's: given a :class:`~aibo_gait_ros.core.forearm_odometry.
Forearms` adapter and the front legs' angles with each frame, every step also carries
``measured_forearm``, the body's (x, y) speed from the front legs' cowling contact gated by the
diagonal hind switch (θ NaN: one forearm at a time is on the ground). :func:`step_speeds`
names the speeds of each odometry choice; ``swing_forearm`` and ``exact_forearm`` average the
hind feet's x and y with the forearms' and keep the hind feet's θ.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.robot import JOINT_NAMES, JOINTS

#: one sensor frame of the Aibo, s
FRAME_DT = 0.008

#: reason codes of an invalid step
FRAME_GAP = 'frame_gap'
PHASE_GAP = 'phase_gap'
CONTACT_CHATTER = 'contact_chatter'
NO_CONTACT = 'no_contact'
LOW_CONTACT = 'low_contact'
#: codes for which the paper's numbers are still the paper's answer (the gait, not the data, is
#: at fault); the fitness may count such steps, see aibo_gait_ros.core.fitness
CONTACT_REASONS = frozenset({NO_CONTACT, LOW_CONTACT})

_NAN3 = (math.nan, math.nan, math.nan)
#: s of step clock past a step's end after which it closes even if no frame arrived at all
_FRAMELESS_WAIT = 2.0
#: s of frames kept at most while no step is pending (e.g. no step_phase at all)
_BUFFER_SECONDS = 10.0


# ---------------------------------------------------------------------------------------------
# The paper's equations
# ---------------------------------------------------------------------------------------------

def _positions(positions: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """(T, 2) float array of the x, y components of (T, 2) or (T, 3) positions."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise OdometryError(f'positions must be (T, 2) or (T, 3), got shape {p.shape}')
    return p[:, :2]


def _contact(contact: np.ndarray | Sequence[bool], n: int, name: str = 'contact') -> np.ndarray:
    c = np.asarray(contact, dtype=bool)
    if c.shape != (n,):
        raise OdometryError(f'{name} must have shape ({n},), got {c.shape}')
    return c


def _pair_mask(contact: np.ndarray) -> np.ndarray:
    """(T−1,) mask of the frame pairs (t−1, t) with ``g_t ∧ g_{t−1}``."""
    return contact[1:] & contact[:-1]


def ground_offset(positions: np.ndarray | Sequence[Sequence[float]],
                  contact: np.ndarray | Sequence[bool]) -> np.ndarray:
    """Eq. (1): the offset ``d^h`` a foot moved while on the ground, (2,) m.

    ``d = Σ_{t=1..T−1} (p_t − p_{t−1})`` over the frames with ``g_t ∧ g_{t−1}``. ``positions``
    (T, 2) or (T, 3) (z is ignored), ``contact`` (T,) bool. Frame 0 is the paper's ``ta``.
    """
    p = _positions(positions)
    c = _contact(contact, len(p))
    if len(p) < 2:
        return np.zeros(2)
    return np.diff(p, axis=0)[_pair_mask(c)].sum(axis=0)


def swing_compensated_offset(positions: np.ndarray | Sequence[Sequence[float]],
                             contact: np.ndarray | Sequence[bool],
                             other_contact: np.ndarray | Sequence[bool]) -> np.ndarray:
    """Eq. (12): ``d'^h = Σ_t (d^{h,h}_t − d^{h,other(h)}_t) / 2``, (2,) m.

    ``d^{h,h'}_t`` is foot h's displacement in frame t counted only while foot h' is on the
    ground (``g^{h'}_t ∧ g^{h'}_{t−1}``). ``positions`` are foot h's, ``contact`` its own
    contact, ``other_contact`` the other hind foot's. A swing foot that moves opposite to the
    stance foot adds to the offset; one that moves with it (the wrong way) subtracts.
    """
    p = _positions(positions)
    own = _contact(contact, len(p))
    other = _contact(other_contact, len(p), 'other_contact')
    return (ground_offset(p, own) - ground_offset(p, other)) / 2.0


def measured_speeds(d_left: np.ndarray | Sequence[float], d_right: np.ndarray | Sequence[float],
                    r: float, duration: float) -> np.ndarray:
    """Eqs. (6)–(8) exactly as the paper writes them: (x_m, y_m, θ_m), m/s, m/s, rad/s.

    ``x = −(dx_r + dx_l)/T``, ``y = −(dy_r + dy_l + dx_r − dx_l)/T``,
    ``θ = −(dx_r − dx_l)/(r·T)``. No division by 2: each foot is assumed on the ground half of
    the step. ``r`` is the radius of the feet to the body centre (m), ``duration`` T (s).
    """
    dl = np.asarray(d_left, dtype=float)[:2]
    dr = np.asarray(d_right, dtype=float)[:2]
    if not duration > 0.0:
        raise OdometryError(f'duration must be positive, got {duration}')
    if not r > 0.0:
        raise OdometryError(f'radius r must be positive, got {r}')
    x = -(dr[0] + dl[0]) / duration
    y = -(dr[1] + dl[1] + dr[0] - dl[0]) / duration
    theta = -(dr[0] - dl[0]) / (r * duration)
    return np.array([x, y, theta])


# ---------------------------------------------------------------------------------------------
# The exact variant
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StanceStats:
    """What one foot did on the ground during a step."""

    offset: np.ndarray          # (2,) eq. (1), m
    contact_time: float         # s, sum of the frame intervals with g_t ∧ g_{t−1}
    mean_position: np.ndarray   # (2,) time-averaged position while on the ground, m (NaN if none)
    switches: int               # contact changes between successive frames
    #: (2,) m/s, least-squares slope of position over time within the contact runs (one
    #: slope, an intercept per run); offset / contact_time if no run has 2 frames
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, math.nan))


def stance_stats(stamps: np.ndarray | Sequence[float],
                 positions: np.ndarray | Sequence[Sequence[float]],
                 contact: np.ndarray | Sequence[bool]) -> StanceStats:
    """Offset, contact time and mean stance position of one foot over frames (T,)."""
    t = np.asarray(stamps, dtype=float)
    p = _positions(positions)
    c = _contact(contact, len(p))
    if t.shape != (len(p),):
        raise OdometryError(f'stamps must have shape ({len(p)},), got {t.shape}')
    if len(p) < 2:
        return StanceStats(np.zeros(2), 0.0, np.full(2, math.nan), 0)
    m = _pair_mask(c)
    dt = np.diff(t)[m]
    offset = np.diff(p, axis=0)[m].sum(axis=0)
    tau = float(dt.sum())
    if tau > 0.0:
        mid = 0.5 * (p[1:] + p[:-1])[m]
        mean = (mid * dt[:, None]).sum(axis=0) / tau
        velocity = _run_slope(t, p, c)
        if not np.all(np.isfinite(velocity)):
            velocity = offset / tau
    else:
        mean = velocity = np.full(2, math.nan)
    return StanceStats(offset, tau, mean, int(np.count_nonzero(c[1:] != c[:-1])), velocity)


def _run_slope(t: np.ndarray, p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """One least-squares velocity for positions ``p`` (T, 2) over the contact runs of ``c``,
    each run with its own intercept (pooled within-run regression); NaN without a 2-frame run.

    For a foot moving at constant velocity it equals the runs' displacement over their time;
    with per-frame encoder noise σ its variance is 12σ²/(n³Δt²) for a run of n frames, against
    2σ²/(n²Δt²) for the end-to-end difference: a 20-frame stance run gives 0.55× the error."""
    edges = np.flatnonzero(np.diff(c.astype(np.int8))) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [len(c)]))
    sxy = np.zeros(2)
    sxx = 0.0
    for a, b in zip(starts, ends):
        if c[a] and b - a >= 2:
            tt = t[a:b] - t[a:b].mean()
            sxy += (tt[:, None] * (p[a:b] - p[a:b].mean(axis=0))).sum(axis=0)
            sxx += float(tt @ tt)
    return sxy / sxx if sxx > 0.0 else np.full(2, math.nan)


def rigid_motion(velocities: np.ndarray | Sequence[Sequence[float]],
                 positions: np.ndarray | Sequence[Sequence[float]],
                 weights: np.ndarray | Sequence[float] | None = None,
                 min_separation: float = 0.01) -> np.ndarray:
    """The body twist (vx, vy, ω) that best explains feet on the ground (weighted least squares).

    A foot at (px, py) standing still on the ground while the body moves with (vx, vy, ω) has
    the body-frame velocity (−vx + ω·py, −vy − ω·px). ``velocities`` and ``positions`` are
    (k, 2); ``weights`` (k,) (default equal). Returns NaN (3,) when the system is
    underdetermined: fewer than two feet, or feet closer than ``min_separation`` m.
    """
    u = np.asarray(velocities, dtype=float).reshape(-1, 2)
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    w = np.ones(len(u)) if weights is None else np.asarray(weights, dtype=float)
    ok = np.isfinite(u).all(axis=1) & np.isfinite(p).all(axis=1) & (w > 0)
    u, p, w = u[ok], p[ok], w[ok]
    if len(u) < 2 or np.max(np.linalg.norm(p - p[0], axis=1)) < min_separation:
        return np.array(_NAN3)
    rows = []
    rhs = []
    for (ux, uy), (px, py), wi in zip(u, p, w):
        s = math.sqrt(wi)
        rows.append([-s, 0.0, s * py])
        rhs.append(s * ux)
        rows.append([0.0, -s, -s * px])
        rhs.append(s * uy)
    sol, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return sol


def trimmed_mean(values: np.ndarray | Sequence[Sequence[float]], fraction: float = 0.2
                 ) -> np.ndarray:
    """Column means of (n, k) ``values`` without the lowest and the highest ``fraction`` of
    each column (nothing trimmed below 5 rows); NaN (k,) for no rows."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise OdometryError(f'values must be (n, k), got {v.shape}')
    if len(v) == 0:
        return np.full(v.shape[1], math.nan)
    cut = int(fraction * len(v)) if len(v) >= 5 else 0
    return np.sort(v, axis=0)[cut:len(v) - cut].mean(axis=0)


def contact_velocity(stamps: np.ndarray | Sequence[float],
                     positions: np.ndarray | Sequence[Sequence[float]],
                     contact: np.ndarray | Sequence[bool], trim: float = 0.2
                     ) -> tuple[np.ndarray, np.ndarray, float]:
    """A foot's velocity on the ground, robust to the frames where it starts to slide or lift:
    the :func:`trimmed_mean` of its velocity over every frame pair with ``contact`` in both
    frames; with its time-mean position over those pairs and their total time (s). NaN
    velocity and position, time 0, without such a pair."""
    t = np.asarray(stamps, dtype=float)
    p = _positions(positions)
    c = _contact(contact, len(p))
    pairs = np.flatnonzero(_pair_mask(c)) if len(p) >= 2 else np.zeros(0, dtype=int)
    dt = np.diff(t)[pairs] if len(pairs) else np.zeros(0)
    ok = dt > 0.0
    pairs, dt = pairs[ok], dt[ok]
    if not len(pairs):
        return np.full(2, math.nan), np.full(2, math.nan), 0.0
    vel = (p[pairs + 1] - p[pairs]) / dt[:, None]
    mid = 0.5 * (p[pairs + 1] + p[pairs])
    tau = float(dt.sum())
    return trimmed_mean(vel, trim), (mid * dt[:, None]).sum(axis=0) / tau, tau


def exact_speeds(left: StanceStats, right: StanceStats, velocity: str = 'slope') -> np.ndarray:
    """The exact variant: (vx, vy, ω) from each stance foot's velocity over its own contact time.

    Each foot's velocity is its stance velocity (``StanceStats.velocity``: the least-squares
    slope over its contact frames, which for a foot moving steadily is ``d^h / τ^h``, the eq. 1
    offset over its contact time) at its mean stance position; both feet are weighted by their
    contact time; ``velocity='displacement'`` uses ``d^h / τ^h`` itself. NaN if a foot never
    touched. The slope instead of ``d^h / τ^h`` (session 4):
    over ERS-7 forward walks on 3 seeds the straight-walk distance error fell from 23.7 % to
    16.8 %, sideways 16.8 → 12.3 %, the turn's heading error 18 → 11 %, the ERS-210 Table 1
    walk 20.4 → 7.4 % (uncalibrated; docs/NOTES-odometry-fitness.md).
    """
    if left.contact_time <= 0.0 or right.contact_time <= 0.0:
        return np.array(_NAN3)
    if velocity == 'slope':
        vel = np.stack([left.velocity, right.velocity])
    else:
        vel = np.stack([left.offset / left.contact_time, right.offset / right.contact_time])
    pos = np.stack([left.mean_position, right.mean_position])
    return rigid_motion(vel, pos, [left.contact_time, right.contact_time])


def debounce_contacts(contact: np.ndarray | Sequence[bool], min_frames: int) -> np.ndarray:
    """Contact with runs shorter than ``min_frames`` removed: no-contact gaps first, then contacts.

    Only runs bounded on both sides are changed (a run touching either end of the array may be
    longer than it looks). ``min_frames <= 1`` returns the input unchanged.
    """
    c = np.asarray(contact, dtype=bool).copy()
    if min_frames <= 1 or len(c) < 3:
        return c
    for value in (False, True):
        edges = np.flatnonzero(np.diff(c.astype(np.int8))) + 1
        starts = np.concatenate(([0], edges))
        ends = np.concatenate((edges, [len(c)]))
        for s, e in zip(starts, ends):
            if s == 0 or e == len(c) or bool(c[s]) != value or e - s >= min_frames:
                continue
            c[s:e] = not value
    return c


def stance_runs(contact: np.ndarray | Sequence[bool], min_frames: int, trim: int = 0
                ) -> np.ndarray:
    """Contact reduced to the stance runs: runs of at least ``min_frames`` frames, each with
    ``trim`` frames removed at both ends (touchdown and lift-off transients).

    For the exact variant: on the simulated carpet a swing paw scrapes the ground for one to
    three frames at a time while it moves forward fast, and the switch closes while the paw is
    still decelerating; counting those frames as stance biases the foot's velocity.
    """
    c = np.asarray(contact, dtype=bool)
    out = np.zeros_like(c)
    if len(c) == 0:
        return out
    edges = np.flatnonzero(np.diff(c.astype(np.int8))) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [len(c)]))
    for a, b in zip(starts, ends):
        if c[a] and b - a >= max(min_frames, 1) and b - a > 2 * trim:
            out[a + trim:b - trim] = True
    return out


# ---------------------------------------------------------------------------------------------
# Event-driven estimator
# ---------------------------------------------------------------------------------------------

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
    measured_exact: np.ndarray    # exact variant (DESIGN.md §3 note)
    requested: np.ndarray         # request as asked, mean over the step's phase samples
    executed: np.ndarray          # after the engine's limits, mean likewise (forward odometry)
    contact_fraction: np.ndarray  # (2,) left, right: contact time / duration
    #: the front legs' cowling measurement (x, y, NaN); NaN without a Forearms adapter, without
    #: front angles in every frame of the step, or where all speeds are NaN
    measured_forearm: np.ndarray = field(default_factory=lambda: np.array(_NAN3))
    #: the rigid-body twist that best explains the two hind stance paws and the forearm
    #: contacts together (:func:`rigid_motion`; not the paper's); NaN without a Forearms
    #: adapter, front angles in every frame, both hind feet in stance and a forearm contact
    measured_rigid: np.ndarray = field(default_factory=lambda: np.array(_NAN3))

    @property
    def reason_code(self) -> str:
        """The machine-readable part of ``reason`` ('' for a valid step)."""
        return self.reason.split(':', 1)[0].strip()


def covariance_6x6(cov3: np.ndarray, unobserved_variance: float = 1e6) -> np.ndarray:
    """A planar (x, y, yaw) 3×3 covariance laid out as ROS's 6×6 (x, y, z, roll, pitch, yaw)."""
    out = np.zeros((6, 6))
    idx = [0, 1, 5]
    out[np.ix_(idx, idx)] = cov3
    for i in (2, 3, 4):
        out[i, i] = unobserved_variance
    return out


@dataclass(frozen=True)
class OdomState:
    """The integrated odometry after a step (REP-105: pose in ``odom``, twist in ``base_link``)."""

    stamp: float
    pose: np.ndarray              # (3,) x, y (m), yaw (rad)
    twist: np.ndarray             # (3,) vx, vy (m/s), ω (rad/s) of the last step, body frame
    pose_covariance: np.ndarray   # (3, 3) over (x, y, yaw)
    twist_covariance: np.ndarray  # (3, 3) over (vx, vy, ω)
    forward_pose: np.ndarray      # (3,) the forward-odometry baseline (executed requests)
    source: str                   # which speeds moved the pose: an ODOMETRY_SOURCES choice,
    #                               'forward' (fallback for an invalid step) or 'hold'
    distance: float               # path length integrated so far, m

    def pose_covariance_6x6(self) -> np.ndarray:
        return covariance_6x6(self.pose_covariance)

    def twist_covariance_6x6(self) -> np.ndarray:
        return covariance_6x6(self.twist_covariance)


@dataclass(frozen=True)
class StepUpdate:
    """What the estimator returns for each completed step."""

    step: StepResult
    odom: OdomState


_SEGMENTATIONS = ('phase', 'contact')
#: the odometry choices: the hind feet's speeds, those averaged with the forearms' (x, y), and
#: the rigid-body fit over the hind paws and the forearm contacts together
ODOMETRY_SOURCES = ('exact', 'swing', 'paper', 'swing_forearm', 'exact_forearm', 'rigid')


def step_speeds(step: StepResult, source: str) -> np.ndarray:
    """The (x, y, θ) speeds of ``step`` for the odometry choice ``source`` (ODOMETRY_SOURCES).

    ``<base>_forearm``: x and y are the mean of the base's and ``measured_forearm``'s, θ is the
    base's. The two measure with different legs, and their errors are nearly independent
    (core.forearm_odometry); NaN when either is. ``rigid`` is ``measured_rigid``.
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


_INVALID_POLICIES = ('forward', 'hold')
_HEADING_SOURCES = ('measured', 'executed', 'blend')
_STANCE_VELOCITIES = ('slope', 'displacement')


@dataclass(frozen=True)
class OdometryConfig:
    """Static settings of :class:`OdometryEstimator` (keyword-only; SI units)."""

    #: 'phase': steps from step_phase's step_start; 'contact': from touchdowns of one hind foot
    segmentation: str = 'phase'
    frame_dt: float = FRAME_DT
    #: a gap between successive frames longer than this many frames marks the step invalid
    max_gap_frames: float = 1.5
    #: contact runs (and gaps) shorter than this many frames are chatter and removed
    debounce_frames: int = 2
    #: more contact changes than this per foot and step (after debouncing) → contact_chatter;
    #: a clean step has 2 (one lift-off, one touchdown); on the simulated carpet a swing paw
    #: scrapes the ground, giving 8–10 changes per step after debouncing (ERS-7 start gait),
    #: which is the gait's doing, not a sensor fault
    max_contact_switches: int = 16
    #: exact variant only: contact runs shorter than this many frames are not stance …
    min_stance_frames: int = 6
    #: … and this many frames at both ends of a stance run are transients (see stance_runs)
    stance_trim_frames: int = 1
    #: exact variant: a stance foot's velocity as the least-squares 'slope' of its position
    #: over the stance frames, or as its 'displacement' over its contact time (d^h / τ^h, the
    #: DESIGN.md §3 wording); equal for a foot moving steadily, the slope is less sensitive to
    #: the noise of a run's end frames (exact_speeds: 23.7 → 16.8 % straight on the ERS-7)
    stance_velocity: str = 'slope'
    #: ``measured_rigid``: each contact's velocity is the mean of its per-frame-pair velocities
    #: without the lowest and highest this fraction (a paw that starts to slide or lift inside
    #: its stance; trimmed_mean). 0.2: on the simulated ERS-7 walking straight the rigid fit's
    #: heading error fell from 2.8 to 0.6 °/m against the untrimmed mean
    rigid_trim: float = 0.2
    #: a foot on the ground for less than this fraction of a step → low_contact
    min_contact_fraction: float = 0.05
    #: r of eqs. (6)–(8), m; None: the mean lateral distance |y| of the two hind feet in the step
    radius: float | None = None
    #: which speeds move the ``odom`` pose
    odom_source: str = 'exact'
    #: an invalid step moves the pose by the executed request ('forward') or not at all ('hold')
    invalid_policy: str = 'forward'
    #: calibration gains on the ``odom`` twist (x, y, θ) of a valid step, from walks with a
    #: measured truth (``aibo-gait calibrate-odometry``, core.odometry_calibration); (1, 1, 1):
    #: uncalibrated. The step results (``step_odometry``) are never scaled.
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    #: calibration cross terms on the same twist (x from y, y from x, θ from y): x += c₀·y,
    #: y += c₁·x, θ += c₂·y, each of the measured (unscaled) speeds. A gait that crabs (the
    #: simulated ERS-7 walking forward drifts sideways at 7 % of its speed, which no foot
    #: senses) or turns while it walks sideways; (0, 0, 0): none
    cross: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: calibration slip table: entries (executed x, y, θ, correction x, y, θ), each a
    #: calibration walk's mean executed request and its mean remaining error (truth − the
    #: calibrated twist). A valid step adds the table's kernel-weighted correction for its own
    #: executed request (slip_correction): how the contacts slide depends on the motion, not
    #: linearly (the simulated ERS-7 reads x 6 % high walking forward and 0 % on a curve).
    #: Far from every entry the correction fades to 0. (): none
    slip_table: tuple[tuple[float, ...], ...] = ()
    #: the slip table's kernel widths over the executed request (m/s, m/s, rad/s); the
    #: calibration motions differ by at least 0.15 m/s or 1 rad/s
    slip_width: tuple[float, float, float] = (0.05, 0.05, 0.3)
    #: where ``odom``'s turn rate comes from: 'measured' (the hind feet, as ``odom_source``,
    #: × scale[2]), 'executed' (the request after the engine's limits × executed_turn_gain) or
    #: 'blend' (the executed turn rate plus the feet's low-passed disagreement with it, see
    #: heading_blend). The feet's turn rate rests on two feet 0.12 m apart whose stances do not
    #: overlap in a trot, so walking straight it is noisy (0.15 rad/s per step on the simulated
    #: ERS-7), while the executed one misses every turn the engine did not plan (docs/NOTES-
    #: odometry-fitness.md, "Calibration"). Without an executed turn rate (no step_phase) the
    #: measured one is used.
    heading_source: str = 'measured'
    #: calibration gain on the executed turn rate ('executed' and 'blend')
    executed_turn_gain: float = 1.0
    #: 'blend': per valid step the disagreement d = measured − executed turn rate (both with
    #: their gains) is low-passed, b ← (1 − k)·b + k·d, and odom turns at executed + b
    #: (k = 0.2: a time constant of about 5 steps; the per-step noise of b is 1/3 of d's)
    heading_blend: float = 0.2
    #: s of sim time past a step's end after which it is closed even if a stream lags behind
    max_wait: float = 0.5
    #: contact mode: the hind foot whose touchdowns delimit steps ('left' or 'right')
    reference_foot: str = 'left'
    #: contact mode: touchdowns closer than this are one touchdown (s)
    min_step_duration: float = 0.1
    #: contact mode: no touchdown for this long closes an invalid no_contact step (s)
    max_step_duration: float = 2.0
    #: pose covariance growth: variance of x and y per metre walked (m²/m)
    cov_xy_per_m: float = 1e-3
    #: yaw variance per metre walked (rad²/m) and per radian turned (rad²/rad)
    cov_yaw_per_m: float = 5e-4
    cov_yaw_per_rad: float = 2e-3
    #: the step noise of an invalid (fallback) step is this many times larger
    invalid_cov_factor: float = 10.0
    #: twist covariance diagonal of a valid step: (m/s)², (m/s)², (rad/s)²
    twist_variance: tuple[float, float, float] = (0.02 ** 2, 0.02 ** 2, 0.1 ** 2)

    def __post_init__(self) -> None:
        if self.segmentation not in _SEGMENTATIONS:
            raise OdometryError(f'segmentation must be one of {_SEGMENTATIONS}')
        if self.stance_velocity not in _STANCE_VELOCITIES:
            raise OdometryError(f'stance_velocity must be one of {_STANCE_VELOCITIES}')
        if self.odom_source not in ODOMETRY_SOURCES:
            raise OdometryError(f'odom_source must be one of {ODOMETRY_SOURCES}')
        if self.invalid_policy not in _INVALID_POLICIES:
            raise OdometryError(f'invalid_policy must be one of {_INVALID_POLICIES}')
        if self.reference_foot not in ('left', 'right'):
            raise OdometryError("reference_foot must be 'left' or 'right'")
        if self.heading_source not in _HEADING_SOURCES:
            raise OdometryError(f'heading_source must be one of {_HEADING_SOURCES}')
        scale = tuple(float(v) for v in self.scale)
        if len(scale) != 3 or not all(math.isfinite(v) and 0.0 < v < 10.0 for v in scale):
            raise OdometryError(f'scale must be three gains in (0, 10), got {list(self.scale)}')
        object.__setattr__(self, 'scale', scale)
        cross = tuple(float(v) for v in self.cross)
        if len(cross) != 3 or not all(math.isfinite(v) and abs(v) < 10.0 for v in cross):
            raise OdometryError(f'cross must be three numbers in (-10, 10), '
                                f'got {list(self.cross)}')
        object.__setattr__(self, 'cross', cross)
        try:
            table = tuple(tuple(float(v) for v in e) for e in self.slip_table)
        except (TypeError, ValueError):
            raise OdometryError('slip_table entries must be 6 numbers each') from None
        if not all(len(e) == 6 and all(math.isfinite(v) for v in e) for e in table):
            raise OdometryError('slip_table entries must be 6 finite numbers each '
                                '(executed x, y, theta, correction x, y, theta)')
        object.__setattr__(self, 'slip_table', table)
        width = tuple(float(v) for v in self.slip_width)
        if len(width) != 3 or not all(math.isfinite(v) and v > 0 for v in width):
            raise OdometryError(f'slip_width must be three positive numbers, '
                                f'got {list(self.slip_width)}')
        object.__setattr__(self, 'slip_width', width)
        if not (math.isfinite(self.executed_turn_gain) and 0.0 < self.executed_turn_gain < 10.0):
            raise OdometryError(f'executed_turn_gain must be in (0, 10), '
                                f'got {self.executed_turn_gain}')
        if not 0.0 < self.heading_blend <= 1.0:
            raise OdometryError(f'heading_blend must be in (0, 1], got {self.heading_blend}')
        if not self.frame_dt > 0 or not self.max_gap_frames >= 1.0:
            raise OdometryError('frame_dt must be > 0 and max_gap_frames >= 1')
        if self.debounce_frames < 0 or self.max_contact_switches < 2:
            raise OdometryError('debounce_frames must be >= 0, max_contact_switches >= 2')
        if self.radius is not None and not self.radius > 0:
            raise OdometryError('radius must be positive or None')
        if not 0.0 <= self.rigid_trim < 0.5:
            raise OdometryError(f'rigid_trim must be in [0, 0.5), got {self.rigid_trim}')
        if not 0.0 <= self.min_contact_fraction < 1.0:
            raise OdometryError('min_contact_fraction must be in [0, 1)')


class HindFeet:
    """Adapter from measured joint angles to hind-paw positions (forward kinematics).

    ``forward(leg, angles (3,)) -> (3,)`` is any callable with the signature of
    ``LegKinematics(robot).forward``; ``legs`` the (left, right) pair, default the hind legs
    (``lh``, ``rh``). Angles come as a mapping joint name → rad
    (``lh_rotator`` …) or a (12,) array ordered as ``JOINT_NAMES``.
    """

    def __init__(self, forward: Callable[[str, np.ndarray], np.ndarray],
                 legs: tuple[str, str] = ('lh', 'rh')) -> None:
        if len(legs) != 2 or legs[0] == legs[1]:
            raise OdometryError(f'legs must be two different legs (left, right), got {legs}')
        self._forward = forward
        self.legs = tuple(legs)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The six joint names whose angles :meth:`positions` reads."""
        return tuple(f'{leg}_{j}' for leg in self.legs for j in JOINTS)

    def positions(self, angles: Mapping[str, float] | np.ndarray | Sequence[float]
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(left (3,), right (3,)) paw positions in the body frame, m."""
        q = leg_angles(angles, self.legs)
        return (np.asarray(self._forward(self.legs[0], q[0]), dtype=float),
                np.asarray(self._forward(self.legs[1], q[1]), dtype=float))


def leg_angles(angles: Mapping[str, float] | np.ndarray | Sequence[float],
               legs: Sequence[str]) -> np.ndarray:
    """(len(legs), 3) joint angles (rad) of ``legs`` out of a mapping joint name → rad
    (``lh_rotator`` …) or a (12,) array in ``JOINT_NAMES`` order; OdometryError if one is
    missing or the array has another shape."""
    if isinstance(angles, Mapping):
        try:
            return np.array([[angles[f'{leg}_{j}'] for j in JOINTS] for leg in legs],
                            dtype=float)
        except KeyError as exc:
            raise OdometryError(f'joint angle {exc.args[0]} missing') from None
    a = np.asarray(angles, dtype=float)
    if a.shape != (len(JOINT_NAMES),):
        raise OdometryError(f'angles must be ({len(JOINT_NAMES)},), got {a.shape}')
    first = [JOINT_NAMES.index(f'{leg}_{JOINTS[0]}') for leg in legs]
    return np.stack([a[i:i + 3] for i in first])


def _key(stamp: float) -> int:
    """Stamps of the same frame on two topics match to the microsecond."""
    return int(round(stamp * 1e6))


@dataclass
class _Pending:
    """A frame half-received: positions or contacts still missing."""

    stamp: float
    left: np.ndarray | None = None
    right: np.ndarray | None = None
    contact: tuple[bool, bool] | None = None
    front: np.ndarray | None = None


@dataclass
class _Step:
    start: float
    end: float
    gait_id: str
    step_index: int
    forced_reason: str = ''


@dataclass
class _Pose:
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cov: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))


def slip_correction(table: Sequence[Sequence[float]], width: Sequence[float],
                    executed: np.ndarray | Sequence[float]) -> np.ndarray:
    """The slip table's correction (x, y, θ) for a step with this executed request: the
    entries' corrections weighted by w = exp(−½ Σ ((e − eᵢ) / width)²), divided by
    max(Σ w, 1), so that near one entry (or several alike) it is theirs and far from all it
    fades to 0. Zero without entries or with a non-finite request."""
    e = np.asarray(executed, dtype=float)
    if not len(table) or not np.all(np.isfinite(e)):
        return np.zeros(3)
    tab = np.asarray(table, dtype=float)
    w = np.exp(-0.5 * np.sum(((tab[:, :3] - e) / np.asarray(width, dtype=float)) ** 2, axis=1))
    return (w[:, None] * tab[:, 3:]).sum(axis=0) / max(float(w.sum()), 1.0)


def linear_calibration(cfg: OdometryConfig, measured: np.ndarray) -> np.ndarray:
    """``measured`` (x, y, θ) × ``cfg.scale`` plus ``cfg.cross``'s terms."""
    m = np.asarray(measured, dtype=float)
    out = m * np.asarray(cfg.scale)
    if any(cfg.cross):
        out += np.asarray(cfg.cross) * m[[1, 0, 1]]
    return out


def calibrated_twist(cfg: OdometryConfig, measured: np.ndarray, executed: np.ndarray,
                     bias: float = 0.0) -> tuple[np.ndarray, float]:
    """The ``odom`` twist of a valid step and the new heading bias (``heading_source``
    'blend'; 0 otherwise): :func:`linear_calibration` of ``measured`` plus the slip table's
    :func:`slip_correction` for ``executed``, its θ replaced per ``cfg.heading_source`` when
    the executed turn rate is finite."""
    out = linear_calibration(cfg, measured)
    if cfg.slip_table:
        out += slip_correction(cfg.slip_table, cfg.slip_width, executed)
    w_exec = float(executed[2]) * cfg.executed_turn_gain
    if cfg.heading_source == 'measured' or not math.isfinite(w_exec):
        return out, bias
    if cfg.heading_source == 'executed':
        out[2] = w_exec
        return out, 0.0
    bias = (1.0 - cfg.heading_blend) * bias + cfg.heading_blend * (float(out[2]) - w_exec)
    out[2] = w_exec + bias
    return out, bias


def _advance(pose: np.ndarray, twist: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Pose after moving with a constant body twist for ``duration``; also the body-frame delta."""
    vx, vy, w = (float(v) for v in twist)
    dth = w * duration
    if abs(dth) > 1e-9:
        s = math.sin(dth) / w
        c = (1.0 - math.cos(dth)) / w
    else:
        s = duration * (1.0 - dth * dth / 6.0)
        c = duration * dth / 2.0
    delta = np.array([vx * s - vy * c, vx * c + vy * s, dth])
    yaw = pose[2]
    cy, sy = math.cos(yaw), math.sin(yaw)
    new = np.array([pose[0] + cy * delta[0] - sy * delta[1],
                    pose[1] + sy * delta[0] + cy * delta[1],
                    math.atan2(math.sin(yaw + dth), math.cos(yaw + dth))])
    return new, delta


def extrapolate(state: OdomState, stamp: float) -> np.ndarray:
    """The pose (3,) at ``stamp``: ``state.pose`` moved on with ``state.twist`` from its stamp.

    Dead reckoning between steps (the method measures whole steps); a stamp before the
    state's returns the state's pose unchanged.
    """
    dt = float(stamp) - state.stamp
    if not dt > 0.0:
        return state.pose.copy()
    new, _ = _advance(state.pose, state.twist, dt)
    return new


class OdometryEstimator:
    """Event-driven proprioceptive odometry; feed it messages in any order within reason.

    Inputs (each returns the steps completed by it, as :class:`StepUpdate`):
    :meth:`add_frame` (positions and contacts together), or :meth:`add_positions` and
    :meth:`add_contacts` separately (matched by stamp), and :meth:`add_phase`. A step closes once
    both frame streams have passed its end by the debounce look-ahead (or one stream by
    ``max_wait`` more). Frames are buffered by stamp; a frame older than the buffer's start
    (its step already closed) is counted in :attr:`late_frames` and dropped — that step was
    already reported as ``frame_gap``.
    """

    def __init__(self, config: OdometryConfig | None = None, forearms=None) -> None:
        """``forearms``: a :class:`~aibo_gait_ros.core.forearm_odometry.Forearms` (anything
        with its ``measure``) to measure ``measured_forearm`` and ``measured_rigid`` from the
        frames' front angles."""
        self.config = config or OdometryConfig()
        self._forearms = forearms
        self._pending: dict[int, _Pending] = {}
        self._stamps: list[float] = []
        self._left: list[np.ndarray] = []
        self._right: list[np.ndarray] = []
        self._front: list[np.ndarray | None] = []
        self._cl: list[bool] = []
        self._cr: list[bool] = []
        self._pos_frontier = -math.inf
        self._con_frontier = -math.inf
        self._phases: list[PhaseSample] = []
        self._phase_stamps: list[float] = []
        self._last_start: PhaseSample | None = None
        self._steps: list[_Step] = []
        self._horizon = -math.inf          # frames older than this are late
        self._closed_until = -math.inf
        self._pose = _Pose()
        self._forward = np.zeros(3)
        self._twist = np.zeros(3)
        self._twist_cov = np.diag(self.config.twist_variance)
        self._distance = 0.0
        self._heading_bias = 0.0
        self._source = 'hold'
        self._last_stamp = 0.0
        # contact mode
        self._cm_anchor: float | None = None
        self._cm_anchor_touchdown = False
        self._cm_counter = 0
        #: frames that arrived after their step was closed
        self.late_frames = 0

    # -- inputs --------------------------------------------------------------------------------

    def add_frame(self, frame: JointFrame) -> list[StepUpdate]:
        """A frame with both hind paws' positions and paw switches."""
        self._store(frame.stamp, left=frame.left, right=frame.right,
                    contact=(bool(frame.contact_left), bool(frame.contact_right)),
                    front=frame.front)
        return self._process()

    def add_positions(self, stamp: float, left: np.ndarray, right: np.ndarray,
                      front: np.ndarray | None = None) -> list[StepUpdate]:
        """Hind paw positions (from ``joint_states`` via forward kinematics, see :class:`HindFeet`),
        and optionally the front legs' angles (2, 3) of the same message."""
        self._store(stamp, left=left, right=right, front=front)
        return self._process()

    def add_contacts(self, stamp: float, left: bool, right: bool) -> list[StepUpdate]:
        """Hind paw switches (``foot_contacts`` lh, rh)."""
        self._store(stamp, contact=(bool(left), bool(right)))
        return self._process()

    def add_phase(self, sample: PhaseSample) -> list[StepUpdate]:
        """A ``step_phase`` sample. In contact mode only its request and gait id are used."""
        if self._phase_stamps and sample.stamp <= self._phase_stamps[-1]:
            return []   # a duplicate or out-of-order phase sample: the step clock is monotone
        self._phases.append(sample)
        self._phase_stamps.append(sample.stamp)
        if self.config.segmentation == 'phase' and sample.step_start:
            prev = self._last_start
            if prev is not None:
                self._steps.append(_Step(prev.stamp, sample.stamp, prev.gait_id,
                                         int(prev.step_index)))
            self._last_start = sample
        return self._process()

    @property
    def state(self) -> OdomState:
        """The integrated odometry now."""
        return OdomState(self._last_stamp, self._pose.pose.copy(), self._twist.copy(),
                         self._pose.cov.copy(), self._twist_cov.copy(), self._forward.copy(),
                         self._source, self._distance)

    # -- buffering -----------------------------------------------------------------------------

    def _store(self, stamp: float, *, left: np.ndarray | None = None,
               right: np.ndarray | None = None, contact: tuple[bool, bool] | None = None,
               front: np.ndarray | None = None) -> None:
        stamp = float(stamp)
        if stamp < self._horizon - 1e-6:
            self.late_frames += 1
            return
        k = _key(stamp)
        pend = self._pending.get(k)
        if pend is None:
            pend = self._pending[k] = _Pending(stamp)
        if left is not None and right is not None:
            l3 = np.asarray(left, dtype=float)
            r3 = np.asarray(right, dtype=float)
            if l3.shape not in ((2,), (3,)) or r3.shape not in ((2,), (3,)):
                raise OdometryError('foot positions must be (2,) or (3,)')
            pend.left, pend.right = l3[:2].copy(), r3[:2].copy()
            if front is not None:
                f = np.asarray(front, dtype=float)
                if f.shape != (2, 3):
                    raise OdometryError(f'front angles must be (2, 3), got {f.shape}')
                pend.front = f.copy()
            self._pos_frontier = max(self._pos_frontier, stamp)
        if contact is not None:
            pend.contact = contact
            self._con_frontier = max(self._con_frontier, stamp)
        if pend.left is not None and pend.contact is not None:
            del self._pending[k]
            i = bisect.bisect_left(self._stamps, stamp)
            if i < len(self._stamps) and _key(self._stamps[i]) == k:
                return   # a duplicate frame
            self._stamps.insert(i, stamp)
            self._left.insert(i, pend.left)
            self._right.insert(i, pend.right)   # type: ignore[arg-type]
            self._front.insert(i, pend.front)
            self._cl.insert(i, pend.contact[0])
            self._cr.insert(i, pend.contact[1])

    def _frontiers(self) -> tuple[float, float]:
        return min(self._pos_frontier, self._con_frontier), max(self._pos_frontier,
                                                                self._con_frontier)

    def _lookahead(self) -> float:
        return self.config.debounce_frames * self.config.frame_dt

    def _process(self) -> list[StepUpdate]:
        if self.config.segmentation == 'contact':
            self._detect_touchdowns()
        out: list[StepUpdate] = []
        lo, hi = self._frontiers()
        tol = 0.5 * self.config.frame_dt
        phase_frontier = self._phase_stamps[-1] if self._phase_stamps else -math.inf
        while self._steps:
            step = self._steps[0]
            need = step.end + self._lookahead()
            if not (lo >= need - tol or hi >= need + self.config.max_wait
                    or phase_frontier >= need + _FRAMELESS_WAIT):
                break
            self._steps.pop(0)
            out.append(self._close(step))
        # bound the buffers when a stream is missing (no step_phase, or no frames)
        if self._stamps and self._stamps[-1] - self._stamps[0] > _BUFFER_SECONDS and (
                not self._steps):
            keep_from = self._stamps[-1] - _BUFFER_SECONDS
            if self._last_start is not None:
                keep_from = max(keep_from, min(self._last_start.stamp, self._stamps[-1]) - 0.1)
            self._prune_frames(keep_from)
        return out

    def _prune_frames(self, before: float) -> None:
        self._horizon = max(self._horizon, before)
        i = bisect.bisect_left(self._stamps, before)
        del self._stamps[:i], self._left[:i], self._right[:i], self._cl[:i], self._cr[:i]
        del self._front[:i]

    def _prune(self, before: float) -> None:
        margin = (self.config.debounce_frames + 2) * self.config.frame_dt
        self._horizon = before - margin
        i = bisect.bisect_left(self._stamps, self._horizon)
        del self._stamps[:i], self._left[:i], self._right[:i], self._cl[:i], self._cr[:i]
        del self._front[:i]
        for k in [k for k, p in self._pending.items() if p.stamp < self._horizon]:
            del self._pending[k]
        j = bisect.bisect_left(self._phase_stamps, before - 1e-9)
        del self._phases[:j], self._phase_stamps[:j]

    # -- contact-mode segmentation ---------------------------------------------------------------

    def _detect_touchdowns(self) -> None:
        cfg = self.config
        if not self._stamps:
            return
        if self._cm_anchor is None:
            self._cm_anchor = self._stamps[0]
        decided = self._stamps[-1] - self._lookahead()
        t = np.array(self._stamps)
        c = np.array(self._cl if cfg.reference_foot == 'left' else self._cr)
        c = debounce_contacts(c, cfg.debounce_frames)
        while True:
            anchor = self._cm_anchor
            earliest = anchor + (cfg.min_step_duration if self._cm_anchor_touchdown else 0.0)
            rises = np.flatnonzero(~c[:-1] & c[1:]) + 1
            rises = rises[(t[rises] > earliest + 1e-9) & (t[rises] <= decided + 1e-9)]
            if len(rises):
                td = float(t[rises[0]])
                if self._cm_anchor_touchdown:
                    self._steps.append(self._contact_step(anchor, td, ''))
                self._cm_anchor, self._cm_anchor_touchdown = td, True
                continue
            if decided - anchor > cfg.max_step_duration:
                # no touchdown for too long: close a step over the stretch, marked no_contact
                end_i = int(np.argmin(np.abs(t - (anchor + cfg.max_step_duration))))
                end = float(t[end_i])
                if end <= anchor:
                    break
                self._steps.append(self._contact_step(
                    anchor, end, f'{NO_CONTACT}: no touchdown of the {cfg.reference_foot} hind '
                                 f'foot for {end - anchor:.3f} s'))
                self._cm_anchor, self._cm_anchor_touchdown = end, False
                continue
            break

    def _contact_step(self, start: float, end: float, reason: str) -> _Step:
        i = bisect.bisect_left(self._phase_stamps, start - 1e-9)
        gait = self._phases[i].gait_id if i < len(self._phases) else ''
        self._cm_counter += 1
        return _Step(start, end, gait, self._cm_counter - 1, reason)

    # -- one step ------------------------------------------------------------------------------

    def _snap(self, t: np.ndarray, stamp: float) -> int | None:
        if len(t) == 0:
            return None
        i = int(np.argmin(np.abs(t - stamp)))
        return i if abs(t[i] - stamp) <= 0.5 * self.config.frame_dt + 1e-9 else None

    def _close(self, step: _Step) -> StepUpdate:
        cfg = self.config
        dt = cfg.frame_dt
        look = self._lookahead()
        t_all = np.array(self._stamps)
        win = (t_all >= step.start - look - 0.5 * dt) & (t_all <= step.end + look + 0.5 * dt)
        idx = np.flatnonzero(win)
        t = t_all[idx]
        requested, executed, phase_reason = self._requests(step)
        reason = step.forced_reason
        i0 = self._snap(t, step.start)
        i1 = self._snap(t, step.end)
        nan = np.array(_NAN3)
        measured = swing = exact = forearm = rigid = nan
        fractions = np.full(2, math.nan)
        duration = step.end - step.start
        if not reason:
            if i0 is None or i1 is None or i1 <= i0:
                which = 'start' if i0 is None else 'end'
                reason = f'{FRAME_GAP}: no frame at the step {which}'
            else:
                gaps = np.diff(t[i0:i1 + 1])
                bad = np.flatnonzero(gaps > cfg.max_gap_frames * dt + 1e-9)
                if len(bad):
                    missing = int(round(float(np.sum(gaps[bad])) / dt)) - len(bad)
                    reason = (f'{FRAME_GAP}: {missing} frame(s) missing after '
                              f't={t[i0 + bad[0]]:.3f}')
        if i0 is not None and i1 is not None and i1 > i0 and not reason.startswith(FRAME_GAP):
            sel = idx[i0:i1 + 1]
            lo_i, hi_i = idx[0], idx[-1] + 1
            raw_lw, raw_rw = np.array(self._cl[lo_i:hi_i]), np.array(self._cr[lo_i:hi_i])
            cl_w = debounce_contacts(raw_lw, cfg.debounce_frames)
            cr_w = debounce_contacts(raw_rw, cfg.debounce_frames)
            off = sel[0] - lo_i
            n = len(sel)
            cl, cr = cl_w[off:off + n], cr_w[off:off + n]
            ts = t_all[sel]
            pl = np.array([self._left[i] for i in sel])
            pr = np.array([self._right[i] for i in sel])
            duration = float(ts[-1] - ts[0])
            sl = stance_stats(ts, pl, cl)
            sr = stance_stats(ts, pr, cr)
            fractions = np.array([sl.contact_time, sr.contact_time]) / duration
            r = cfg.radius if cfg.radius is not None else float(
                0.5 * (np.mean(np.abs(pl[:, 1])) + np.mean(np.abs(pr[:, 1]))))
            if not r > 0:
                r = 1e-3
            measured = measured_speeds(sl.offset, sr.offset, r, duration)
            swing = measured_speeds(swing_compensated_offset(pl, cl, cr),
                                    swing_compensated_offset(pr, cr, cl), r, duration)
            runs_l = stance_runs(cl, cfg.min_stance_frames, cfg.stance_trim_frames)
            runs_r = stance_runs(cr, cfg.min_stance_frames, cfg.stance_trim_frames)
            exact = exact_speeds(stance_stats(ts, pl, runs_l), stance_stats(ts, pr, runs_r),
                                 cfg.stance_velocity)
            fronts = [self._front[i] for i in sel] if self._forearms is not None else [None]
            if all(f is not None for f in fronts):
                # gated by the raw switches: with the debounced ones (2 frames) the ERS-7 start
                # gait's steps read 0.20 m/s instead of 0.25, against a true 0.29
                speed, contacts = self._forearms.measure(
                    ts, np.array(fronts), raw_lw[off:off + n], raw_rw[off:off + n],
                    cfg.rigid_trim)
                forearm = np.array([*speed, math.nan])
                rigid = self._rigid(ts, pl, pr, runs_l, runs_r, contacts)
            worst = max(sl.switches, sr.switches)
            if not reason and worst > cfg.max_contact_switches:
                side = 'left' if sl.switches >= sr.switches else 'right'
                reason = (f'{CONTACT_CHATTER}: the {side} hind foot switched {worst} times '
                          f'(debounce {cfg.debounce_frames} frames)')
                measured = swing = exact = forearm = rigid = nan
            elif not reason and sl.contact_time <= 0 and sr.contact_time <= 0:
                reason = f'{NO_CONTACT}: neither hind foot touched the ground'
            elif not reason and min(fractions) < cfg.min_contact_fraction:
                side = 'left' if fractions[0] < fractions[1] else 'right'
                reason = (f'{LOW_CONTACT}: the {side} hind foot was on the ground '
                          f'{100 * min(fractions):.1f} % of the step')
                exact = rigid = nan
            elif step.forced_reason:
                exact = rigid = nan
        if not reason and phase_reason:
            reason = phase_reason
        result = StepResult(step.gait_id, step.step_index, step.start, step.end, duration,
                            not reason, reason, measured, swing, exact, requested, executed,
                            fractions, forearm, rigid)
        self._closed_until = step.end
        self._prune(step.end)
        odom = self._integrate(result)
        return StepUpdate(result, odom)

    def _rigid(self, ts: np.ndarray, pl: np.ndarray, pr: np.ndarray, runs_l: np.ndarray,
               runs_r: np.ndarray, fore: list[tuple[np.ndarray, np.ndarray, float]]
               ) -> np.ndarray:
        """``measured_rigid``: :func:`rigid_motion` over both hind paws in their stance runs
        and the forearm contacts ``fore`` (each its foot velocity, position and time)."""
        trim = self.config.rigid_trim
        hind = [contact_velocity(ts, pl, runs_l, trim), contact_velocity(ts, pr, runs_r, trim)]
        fore = [c for c in fore if c[2] > 0.0]
        if any(h[2] <= 0.0 for h in hind) or not fore:
            return np.array(_NAN3)
        pts = hind + fore
        return rigid_motion([c[0] for c in pts], [c[1] for c in pts], [c[2] for c in pts])

    def _requests(self, step: _Step) -> tuple[np.ndarray, np.ndarray, str]:
        """Mean requested/executed over the step's phase samples [start, end), and a gap reason."""
        a = bisect.bisect_left(self._phase_stamps, step.start - 1e-9)
        b = bisect.bisect_left(self._phase_stamps, step.end - 1e-9)
        samples = self._phases[a:b]
        nan = np.array(_NAN3)
        if not samples:
            if self.config.segmentation == 'contact':
                return nan, nan, ''
            return nan, nan, f'{PHASE_GAP}: no step_phase samples in the step'
        req = np.mean([np.asarray(s.requested, dtype=float) for s in samples], axis=0)
        exe = np.mean([np.asarray(s.executed, dtype=float) for s in samples], axis=0)
        if self.config.segmentation == 'contact':
            return req, exe, ''
        stamps = np.array([s.stamp for s in samples] + [step.end])
        gap = self.config.max_gap_frames * self.config.frame_dt + 1e-9
        if abs(stamps[0] - step.start) > 1e-6 or np.any(np.diff(stamps) > gap):
            return req, exe, f'{PHASE_GAP}: step_phase samples missing in the step'
        return req, exe, ''

    # -- integration ---------------------------------------------------------------------------

    def _integrate(self, step: StepResult) -> OdomState:
        cfg = self.config
        chosen = step_speeds(step, cfg.odom_source)
        factor = 1.0
        if step.valid and np.all(np.isfinite(chosen)):
            twist, self._heading_bias = calibrated_twist(cfg, chosen, step.executed,
                                                         self._heading_bias)
            source = cfg.odom_source
        elif cfg.invalid_policy == 'forward' and np.all(np.isfinite(step.executed)):
            twist, source, factor = step.executed, 'forward', cfg.invalid_cov_factor
        else:
            twist, source, factor = np.zeros(3), 'hold', cfg.invalid_cov_factor
        T = step.duration if step.duration > 0 else 0.0
        old = self._pose.pose
        new, delta = _advance(old, twist, T)
        dist = float(math.hypot(twist[0], twist[1])) * T   # path length of the step
        # first-order propagation: Σ ← J Σ Jᵀ + G Q Gᵀ, J = ∂new/∂old, G rotates body → odom
        yaw = old[2]
        cy, sy = math.cos(yaw), math.sin(yaw)
        J = np.array([[1.0, 0.0, -sy * delta[0] - cy * delta[1]],
                      [0.0, 1.0, cy * delta[0] - sy * delta[1]],
                      [0.0, 0.0, 1.0]])
        G = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        q = np.diag([cfg.cov_xy_per_m * dist, cfg.cov_xy_per_m * dist,
                     cfg.cov_yaw_per_m * dist + cfg.cov_yaw_per_rad * abs(delta[2])]) * factor
        self._pose.cov = J @ self._pose.cov @ J.T + G @ q @ G.T
        self._pose.pose = new
        if np.all(np.isfinite(step.executed)):
            self._forward, _ = _advance(self._forward, step.executed, T)
        self._twist = np.asarray(twist, dtype=float).copy()
        self._twist_cov = np.diag(cfg.twist_variance) * factor
        self._distance += dist
        self._source = source
        self._last_stamp = step.end
        return self.state
