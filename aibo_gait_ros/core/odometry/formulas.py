"""The paper's odometry equations and the exact variant, as pure functions on arrays.

One function per equation of Röfer 2004, section 2.2 (docs/design.md restates them):
:func:`ground_offset` (eq. 1), :func:`swing_compensated_offset` (eq. 12), :func:`measured_speeds`
(eqs. 6–8, exactly as the paper writes them); and the exact variant (docs/odometry.md): each
stance foot's velocity over its own contact time (:func:`stance_stats`, :func:`exact_speeds`),
solved as the rigid-body motion that best explains the feet at their actual positions
(:func:`rigid_motion`). Helpers for the paw switches: :func:`debounce_contacts`,
:func:`stance_runs`; for a sliding contact: :func:`trimmed_mean`, :func:`contact_velocity`.

Frames and units: SI, REP-103 body frame (x forward, y left, z up). A foot position is the
paw's (x, y) in the body frame; a foot standing on the ground while the body moves with the
twist (vx, vy, ω) moves in the body frame with the velocity (−vx + ω·py, −vy − ω·px).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError

NAN3 = (math.nan, math.nan, math.nan)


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
        return np.array(NAN3)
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
    touched. Why the slope and not ``d^h / τ^h``: over ERS-7 forward walks on 3 seeds it reads
    the straight-walk distance within 16.8 % against 23.7 %, sideways 12.3 % against 16.8 %,
    the turn's heading 11 % against 18 %, the ERS-210 Table 1 walk 7.4 % against 20.4 %
    (uncalibrated; docs/odometry.md).
    """
    if left.contact_time <= 0.0 or right.contact_time <= 0.0:
        return np.array(NAN3)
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
