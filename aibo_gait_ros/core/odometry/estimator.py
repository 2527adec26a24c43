"""The event-driven odometry estimator that the ``odometry_estimator`` node feeds.

:class:`OdometryEstimator` takes joint positions, foot contacts and step phases message by
message, in any order within reason, and returns one :class:`~aibo_gait_ros.core.odometry.steps.
StepResult` per complete step plus the integrated :class:`~aibo_gait_ros.core.odometry.pose.
OdomState`.

Step segmentation. In ``phase`` mode (the default) a step runs from one ``step_start`` phase
sample (stamp ``ta``) to the next (``tb``); its frame pairs are those with the later frame in
(ta, tb], i.e. the paper's ``t = ta+1 .. tb``, so consecutive steps share the boundary frame and
every frame pair belongs to exactly one step. The engine stamps ``step_phase`` with the stamp of
the joint frame it answers (lock-step); a boundary is snapped to the joint frame within half a
frame of it. In ``contact`` mode (for an engine that publishes no ``step_phase``) a step runs
from one touchdown of the reference hind foot to its next touchdown.

Each step is checked in the order of the reason codes of :mod:`~aibo_gait_ros.core.odometry.
steps`. Beside the hind feet, not the paper's: given a :class:`~aibo_gait_ros.core.odometry.
forearm.Forearms` adapter and the front legs' angles with each frame, every step also carries
``measured_forearm`` and ``measured_rigid``.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry.config import FOREARM_SOURCES, OdometryConfig
from aibo_gait_ros.core.odometry.formulas import (
    NAN3,
    contact_velocity,
    debounce_contacts,
    exact_speeds,
    measured_speeds,
    rigid_motion,
    stance_runs,
    stance_stats,
    swing_compensated_offset,
)
from aibo_gait_ros.core.odometry.pose import OdomState, StepUpdate, advance, calibrated_twist
from aibo_gait_ros.core.odometry.steps import (
    CONTACT_CHATTER,
    FRAME_GAP,
    LOW_CONTACT,
    NO_CONTACT,
    PHASE_GAP,
    JointFrame,
    PhaseSample,
    StepResult,
    step_speeds,
)

#: s of step clock past a step's end after which it closes even if no frame arrived at all
_FRAMELESS_WAIT = 2.0
#: s of frames kept at most while no step is pending (e.g. no step_phase at all)
_BUFFER_SECONDS = 10.0
#: half-received frames (joint angles without paw switches, or the reverse) kept at most (2 s
#: of frames): beyond it the oldest is dropped, so stamps that never pair cannot grow it
_MAX_PENDING = 256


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
        """``forearms``: a :class:`~aibo_gait_ros.core.odometry.forearm.Forearms` (anything
        with its ``measure``) to measure ``measured_forearm`` and ``measured_rigid`` from the
        frames' front angles."""
        self.config = config or OdometryConfig()
        if forearms is None and self.config.odom_source in FOREARM_SOURCES:
            raise OdometryError(f'odom_source {self.config.odom_source} needs the forearms (the '
                                f'front legs\' angles); use exact for the hind feet alone')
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
        #: half-received frames dropped unpaired (more than _MAX_PENDING waited)
        self.unpaired_frames = 0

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

    def add_frames(self, stamps: Sequence[float], left: np.ndarray, right: np.ndarray,
                   contacts: np.ndarray, front: np.ndarray | None = None,
                   front_ok: np.ndarray | None = None) -> list[StepUpdate]:
        """A batch of n frames (a ``sensor_batch``): stamps (n,), hind paw positions (n, 2|3)
        each, hind paw switches (n, 2) (left, right), optionally the front legs' angles
        (n, 2, 3) with ``front_ok`` (n,) saying which rows carry them. The steps it completes
        are those that the same frames added one by one would complete, with the same
        results (the buffers hold the same rows; steps close after the whole batch)."""
        t = [float(x) for x in stamps]
        n = len(t)
        pl, pr = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
        con = np.asarray(contacts, dtype=bool)
        if pl.shape[:1] != (n,) or pr.shape != pl.shape or pl.ndim != 2 or \
                pl.shape[1] not in (2, 3) or con.shape != (n, 2):
            raise OdometryError(f'a batch of {n} frames needs (n, 2|3) positions and (n, 2) '
                                f'contacts, got {pl.shape}, {pr.shape}, {con.shape}')
        if front is not None:
            front = np.asarray(front, dtype=float)
            if front.shape != (n, 2, 3):
                raise OdometryError(f'front angles must be ({n}, 2, 3), got {front.shape}')
        ok = np.ones(n, dtype=bool) if front_ok is None else np.asarray(front_ok, dtype=bool)
        in_order = (not self._pending and n > 0
                    and all(b > a for a, b in zip(t, t[1:]))
                    and (not self._stamps or _key(t[0]) > _key(self._stamps[-1]))
                    and t[0] >= self._horizon - 1e-6)
        if not in_order:      # out of order, duplicates or half-received frames: one by one
            for k in range(n):
                self._store(t[k], left=pl[k], right=pr[k], contact=(bool(con[k, 0]),
                                                                    bool(con[k, 1])),
                            front=front[k] if front is not None and ok[k] else None)
            return self._process()
        # the common case, the next frames in order: append the rows as _store would
        self._stamps += t
        self._left += list(pl[:, :2].copy())
        self._right += list(pr[:, :2].copy())
        self._front += [front[k].copy() if front is not None and ok[k] else None
                        for k in range(n)]
        self._cl += con[:, 0].tolist()
        self._cr += con[:, 1].tolist()
        self._pos_frontier = max(self._pos_frontier, t[-1])
        self._con_frontier = max(self._con_frontier, t[-1])
        return self._process()

    def add_phases(self, samples: Sequence[PhaseSample]) -> list[StepUpdate]:
        """A batch of ``step_phase`` samples (a ``step_phase_batch``), in order; the steps
        they complete, as :meth:`add_phase` one by one would."""
        for sample in samples:
            self._phase(sample)
        return self._process()

    def add_phase(self, sample: PhaseSample) -> list[StepUpdate]:
        """A ``step_phase`` sample. In contact mode only its request and gait id are used."""
        self._phase(sample)
        return self._process()

    def _phase(self, sample: PhaseSample) -> None:
        if self._phase_stamps and sample.stamp <= self._phase_stamps[-1]:
            return      # a duplicate or out-of-order phase sample: the step clock is monotone
        self._phases.append(sample)
        self._phase_stamps.append(sample.stamp)
        if self.config.segmentation == 'phase' and sample.step_start:
            prev = self._last_start
            if prev is not None:
                self._steps.append(_Step(prev.stamp, sample.stamp, prev.gait_id,
                                         int(prev.step_index)))
            self._last_start = sample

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
            if len(self._pending) > _MAX_PENDING:
                del self._pending[next(iter(self._pending))]     # the oldest to arrive
                self.unpaired_frames += 1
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
        nan = np.array(NAN3)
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
            return np.array(NAN3)
        pts = hind + fore
        return rigid_motion([c[0] for c in pts], [c[1] for c in pts], [c[2] for c in pts])

    def _requests(self, step: _Step) -> tuple[np.ndarray, np.ndarray, str]:
        """Mean requested/executed over the step's phase samples [start, end), and a gap reason."""
        a = bisect.bisect_left(self._phase_stamps, step.start - 1e-9)
        b = bisect.bisect_left(self._phase_stamps, step.end - 1e-9)
        samples = self._phases[a:b]
        nan = np.array(NAN3)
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
        new, delta = advance(old, twist, T)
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
            self._forward, _ = advance(self._forward, step.executed, T)
        self._twist = np.asarray(twist, dtype=float).copy()
        self._twist_cov = np.diag(cfg.twist_variance) * factor
        self._distance += dist
        self._source = source
        self._last_stamp = step.end
        return self.state
