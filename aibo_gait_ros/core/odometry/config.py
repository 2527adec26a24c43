"""The odometry estimator's static settings (:class:`OdometryConfig`), and the default source of
``odom``.

``odom``'s speeds come from one of the odometry choices (``odom_source``,
:data:`~aibo_gait_ros.core.odometry.steps.ODOMETRY_SOURCES`). The default,
:data:`DEFAULT_ODOM_SOURCE`, is ``rigid``: the rigid-body fit over the two hind stance paws and
the forearm contacts, the most accurate uncalibrated source on ``bench odometry`` (on the
simulated ERS-7 walking straight it holds the heading at 0.65 °/m where the hind feet alone drift
5.5 °/m), and, calibrated, the best one. It needs the forearms (the front legs' angles with each
frame); a robot without usable forearm contact uses ``exact``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from aibo_gait_ros.core.errors import OdometryError, check_field_types, number, shown
from aibo_gait_ros.core.odometry.steps import ODOMETRY_SOURCES
from aibo_gait_ros.core.robot.config import FRAME_DT

SEGMENTATIONS = ('phase', 'contact')
#: the odometry choices that need the front legs' angles (a Forearms adapter)
FOREARM_SOURCES = ('swing_forearm', 'exact_forearm', 'rigid')
#: the speeds that move ``odom`` unless told otherwise (the module docstring says why)
DEFAULT_ODOM_SOURCE = 'rigid'


INVALID_POLICIES = ('forward', 'hold')
HEADING_SOURCES = ('measured', 'executed', 'blend')
STANCE_VELOCITIES = ('slope', 'displacement')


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
    #: docs/design.md wording); equal for a foot moving steadily, the slope is less sensitive to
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
    odom_source: str = DEFAULT_ODOM_SOURCE
    #: an invalid step moves the pose by the executed request ('forward') or not at all ('hold')
    invalid_policy: str = 'forward'
    #: calibration gains on the ``odom`` twist (x, y, θ) of a valid step, from walks with a
    #: measured truth (``aibo-gait calibrate-odometry``, core.odometry.calibration); (1, 1, 1):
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
    #: ERS-7), while the executed one misses every turn the engine did not plan (docs/
    #: odometry.md, "Calibration"). Without an executed turn rate (no step_phase) the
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
        check_field_types(self, OdometryError)
        if self.segmentation not in SEGMENTATIONS:
            raise OdometryError(f'segmentation must be one of {SEGMENTATIONS}')
        if self.stance_velocity not in STANCE_VELOCITIES:
            raise OdometryError(f'stance_velocity must be one of {STANCE_VELOCITIES}')
        if self.odom_source not in ODOMETRY_SOURCES:
            raise OdometryError(f'odom_source must be one of {ODOMETRY_SOURCES}')
        if self.invalid_policy not in INVALID_POLICIES:
            raise OdometryError(f'invalid_policy must be one of {INVALID_POLICIES}')
        if self.reference_foot not in ('left', 'right'):
            raise OdometryError("reference_foot must be 'left' or 'right'")
        if self.heading_source not in HEADING_SOURCES:
            raise OdometryError(f'heading_source must be one of {HEADING_SOURCES}')
        try:
            scale = tuple(number(v, 'scale') for v in self.scale)
        except ValueError as exc:
            raise OdometryError(str(exc)) from None
        if len(scale) != 3 or not all(math.isfinite(v) and 0.0 < v < 10.0 for v in scale):
            raise OdometryError(f'scale must be three gains in (0, 10), '
                                f'got {shown(list(self.scale))}')
        object.__setattr__(self, 'scale', scale)
        try:
            cross = tuple(number(v, 'cross') for v in self.cross)
        except ValueError as exc:
            raise OdometryError(str(exc)) from None
        if len(cross) != 3 or not all(math.isfinite(v) and abs(v) < 10.0 for v in cross):
            raise OdometryError(f'cross must be three numbers in (-10, 10), '
                                f'got {shown(list(self.cross))}')
        object.__setattr__(self, 'cross', cross)
        try:
            table = tuple(tuple(number(v, 'slip_table') for v in e) for e in self.slip_table)
        except (TypeError, ValueError):
            raise OdometryError('slip_table entries must be 6 numbers each') from None
        if not all(len(e) == 6 and all(math.isfinite(v) for v in e) for e in table):
            raise OdometryError('slip_table entries must be 6 finite numbers each '
                                '(executed x, y, theta, correction x, y, theta)')
        object.__setattr__(self, 'slip_table', table)
        try:
            width = tuple(number(v, 'slip_width') for v in self.slip_width)
        except ValueError as exc:
            raise OdometryError(str(exc)) from None
        if len(width) != 3 or not all(math.isfinite(v) and v > 0 for v in width):
            raise OdometryError(f'slip_width must be three positive numbers, '
                                f'got {shown(list(self.slip_width))}')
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
        if self.min_stance_frames < 1 or self.stance_trim_frames < 0:
            raise OdometryError('min_stance_frames must be >= 1, stance_trim_frames >= 0')
        if not 0.0 < self.min_step_duration <= self.max_step_duration or self.max_wait < 0:
            raise OdometryError('need 0 < min_step_duration <= max_step_duration and '
                                'max_wait >= 0')
        if min(self.cov_xy_per_m, self.cov_yaw_per_m, self.cov_yaw_per_rad) < 0 \
                or self.invalid_cov_factor < 1.0:
            raise OdometryError('the cov_* rates must be >= 0 and invalid_cov_factor >= 1')
        try:
            variance = tuple(number(v, 'twist_variance') for v in self.twist_variance)
        except ValueError as exc:
            raise OdometryError(str(exc)) from None
        if len(variance) != 3 or min(variance) < 0:
            raise OdometryError(f'twist_variance must be three numbers >= 0, '
                                f'got {shown(list(self.twist_variance))}')
        object.__setattr__(self, 'twist_variance', variance)
