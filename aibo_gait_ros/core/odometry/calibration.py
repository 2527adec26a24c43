"""Odometry calibration: per-axis gains, cross terms, a slip table and the step noise.

The proprioceptive odometry of one gait reads each axis with a gain that is not 1, crabs
sideways where no contact senses it, and slides differently per motion; its noise per step is
what a localization filter needs as the twist covariance. A team calibrates it the way it
calibrates any odometry: walk the gait forward, sideways and turning, measure where the robot
really went, and fit (docs/odometry.md).

* :func:`fit_calibration` — the weighted least-squares gain of each axis (truth ≈ g · measured,
  through the origin, weights = step durations), optional cross terms and slip table, and the
  residual variance per axis, from samples of (measured, executed, truth, duration).
* :func:`save_calibration` / :func:`load_calibration` — the YAML file the odometry node reads
  (``calibration_file``); :meth:`OdometryCalibration.apply` — an :class:`OdometryConfig` with it.

Samples come from simulated walks against the simulator's truth
(:mod:`aibo_gait_ros.core.trial.calibration`) or from a real robot's measured walks
(:mod:`aibo_gait_ros.core.odometry.walks`). A calibration belongs to one robot, one gait and one
carpet.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
import yaml

from aibo_gait_ros.core.errors import (
    OdometryError,
    file_error,
    load_yaml,
    number,
    one_line,
    shown,
    write_atomic,
)
from aibo_gait_ros.core.odometry.config import DEFAULT_ODOM_SOURCE, OdometryConfig
from aibo_gait_ros.core.odometry.pose import calibrated_twist, linear_calibration

#: The walks of :func:`calibrate`, as fractions of the robot's "as fast as possible" forward
#: speed (x, y) and rad/s (θ): forward, both sideways, both turns, two curves, a diagonal.
MOTIONS: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0), (0.0, 0.5, 0.0), (0.0, -0.5, 0.0), (0.0, 0.0, 2.0), (0.0, 0.0, -2.0),
    (0.5, 0.0, 1.0), (0.5, 0.0, -1.0), (0.5, 0.25, 0.0))

AXES = ('x', 'y', 'theta')


@dataclass(frozen=True)
class OdometryCalibration:
    """Gains and step noise of one gait's odometry (SI: m/s, rad/s)."""

    robot: str
    gait: str
    odom_source: str = DEFAULT_ODOM_SOURCE
    heading_source: str = 'measured'
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    #: cross terms (x from y, y from x, θ from y), OdometryConfig.cross; zero unless fitted
    cross: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: OdometryConfig.slip_table: per calibration walk (executed x, y, θ, correction x, y, θ)
    slip_table: tuple[tuple[float, ...], ...] = ()
    slip_width: tuple[float, float, float] = OdometryConfig.slip_width
    #: gain on the executed turn rate (heading_source 'executed' and 'blend')
    executed_turn_gain: float = 1.0
    #: variance of the calibrated step twist's error, per axis: (m/s)², (m/s)², (rad/s)²
    twist_variance: tuple[float, float, float] = (0.02 ** 2, 0.02 ** 2, 0.1 ** 2)
    steps: int = 0
    #: where the truth came from (e.g. "simulator ground truth, seeds 1 2 3")
    truth: str = ''

    def apply(self, config: OdometryConfig | None = None) -> OdometryConfig:
        """``config`` (default settings if None) with this calibration's source, heading
        source, gains and twist variance."""
        base = config or OdometryConfig()
        return dataclasses.replace(base, odom_source=self.odom_source,
                                   heading_source=self.heading_source, scale=self.scale,
                                   cross=self.cross, slip_table=self.slip_table,
                                   slip_width=self.slip_width,
                                   executed_turn_gain=self.executed_turn_gain,
                                   twist_variance=self.twist_variance)


def merge_samples(samples: Iterable[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate the arrays of several :func:`step_samples` results; ``walk`` (n,) numbers
    the walk each step came from (the blend of heading_source 'blend' restarts per walk)."""
    items = list(samples)
    if not items:
        raise OdometryError('no step samples to merge')
    out = {k: np.concatenate([s[k] for s in items]) for k in items[0] if k != 'walk'}
    out['walk'] = np.concatenate([np.full(len(s['duration']), k) for k, s in enumerate(items)])
    return out


def _gain(m: np.ndarray, t: np.ndarray, w: np.ndarray, axis: str, min_signal: float) -> float:
    with np.errstate(all='ignore'):      # samples past float's range give a gain that is not
        den = float(np.sum(w * m ** 2))  # finite: refused below
        g = float(np.sum(w * m * t) / den) if den > min_signal else 1.0
    if not (math.isfinite(g) and 0.0 < g < 10.0):
        raise OdometryError(f'calibration gain of {axis} is {g:.3g}: the measured {axis} '
                            f'speed does not follow the truth')
    return g


#: the regressor of each axis's cross term (OdometryConfig.cross): x from y, y from x, θ from y
CROSS_FROM = (1, 0, 1)
CROSS_KEYS = ('x_from_y', 'y_from_x', 'theta_from_y')


def _gain_cross(m: np.ndarray, t: np.ndarray, w: np.ndarray, k: int, min_signal: float
                ) -> tuple[float, float]:
    """Weighted least squares t_k ≈ g·m_k + c·m_j (j = CROSS_FROM[k]), through the origin."""
    j = CROSS_FROM[k]
    X = np.stack([m[:, k], m[:, j]], axis=1) * np.sqrt(w)[:, None]
    if float(np.sum(w * m[:, j] ** 2)) <= min_signal or np.linalg.cond(X) > 1e6:
        return _gain(m[:, k], t[:, k], w, AXES[k], min_signal), 0.0
    (g, c), *_ = np.linalg.lstsq(X, t[:, k] * np.sqrt(w), rcond=None)
    if not (math.isfinite(g) and 0.0 < g < 10.0 and math.isfinite(c) and abs(c) < 10.0):
        raise OdometryError(f'calibration of {AXES[k]} gives gain {g:.3g} and cross term '
                            f'{c:.3g}: the measured speeds do not follow the truth')
    return float(g), float(c)


def fit_calibration(samples: dict[str, np.ndarray], *, robot: str, gait: str,
                    odom_source: str = DEFAULT_ODOM_SOURCE, heading_source: str = 'measured',
                    truth: str = '', min_signal: float = 1e-4,
                    heading_blend: float = OdometryConfig.heading_blend,
                    cross: bool = False, table: bool = False) -> OdometryCalibration:
    """Per-axis gains g = Σ w·m·t / Σ w·m² (weights w = step durations) of the measured x, y,
    θ and of the executed θ, and the residual variance Σ w·(t − ω̂)² / Σ w of each axis of the
    calibrated odom twist, its θ as ``heading_source`` makes it (for 'blend' the filter runs
    over each walk's steps in order). An axis the walks hardly moved along (Σ w·m² below
    ``min_signal``) keeps gain 1. At least 3 steps are needed.

    ``cross``: each axis also gets one cross term (OdometryConfig.cross: x from y, y from x,
    θ from y), fitted jointly with its gain. θ from x is left out on purpose: a full 3×3
    matrix fitted the training walks' spurious rotations and doubled the held-out forward
    error (docs/odometry.md, "Calibration").

    ``table``: after the gains (and cross terms), a slip table (OdometryConfig.slip_table)
    with one entry per walk (``samples['walk']``; all steps one walk without it): the walk's
    duration-weighted mean executed request and mean remaining error, truth − the linearly
    calibrated twist."""
    m, t, w = samples['measured'], samples['truth'], samples['duration']
    if len(w) < 3:
        raise OdometryError(f'calibration needs at least 3 valid steps, got {len(w)}')
    if cross:
        fitted = [_gain_cross(m, t, w, k, min_signal) for k in range(3)]
        gains = tuple(g for g, _ in fitted)
        terms = tuple(c for _, c in fitted)
    else:
        gains = tuple(_gain(m[:, k], t[:, k], w, AXES[k], min_signal) for k in range(3))
        terms = (0.0, 0.0, 0.0)
    g_exec = _gain(samples['executed'][:, 2], t[:, 2], w, 'the executed theta', min_signal)
    cal = OdometryCalibration(robot=robot, gait=gait, odom_source=odom_source,
                              heading_source=heading_source, scale=gains, cross=terms,
                              executed_turn_gain=g_exec, steps=int(len(w)), truth=truth)
    walk = samples.get('walk', np.zeros(len(w)))
    if table:
        cal = dataclasses.replace(cal, slip_table=_slip_table(cal, samples, walk))
    cfg = dataclasses.replace(cal.apply(), heading_blend=heading_blend)
    return dataclasses.replace(cal, twist_variance=twist_variance(cfg, samples))


def twist_variance(cfg: OdometryConfig, samples: dict[str, np.ndarray]
                   ) -> tuple[float, float, float]:
    """Σ w·(t − ω̂)² / Σ w per axis: the error variance of ``cfg``'s calibrated twist ω̂ over
    ``samples`` (heading 'blend' restarts its filter per walk)."""
    m, t, w = samples['measured'], samples['truth'], samples['duration']
    walk = samples.get('walk', np.zeros(len(w)))
    est = np.empty_like(m)
    bias, last = 0.0, None
    for i in range(len(w)):
        if walk[i] != last:
            bias, last = 0.0, walk[i]
        est[i], bias = calibrated_twist(cfg, m[i], samples['executed'][i], bias)
    var = np.sum(w[:, None] * (t - est) ** 2, axis=0) / np.sum(w)
    return tuple(max(float(v), 1e-8) for v in var)  # type: ignore[return-value]


def _slip_table(cal: OdometryCalibration, samples: dict[str, np.ndarray], walk: np.ndarray
                ) -> tuple[tuple[float, ...], ...]:
    cfg = cal.apply()
    m, t, w, e = samples['measured'], samples['truth'], samples['duration'], samples['executed']
    rest = t - np.array([linear_calibration(cfg, mi) for mi in m]).reshape(-1, 3)
    entries = []
    for k in np.unique(walk):
        sel = (walk == k) & np.all(np.isfinite(e), axis=1)
        if not sel.any():
            continue
        ww = w[sel][:, None]
        entries.append((float(ww.sum()), (e[sel] * ww).sum(axis=0) / ww.sum(),
                        (rest[sel] * ww).sum(axis=0) / ww.sum()))
    # walks of the same motion (the training seeds) have the same executed request: one entry
    merged: list[list] = []
    close = 0.1 * np.asarray(cfg.slip_width)
    for wt, ex, corr in entries:
        for m_ in merged:
            if np.all(np.abs(m_[1] - ex) <= close):
                tot = m_[0] + wt
                m_[1] = (m_[0] * m_[1] + wt * ex) / tot
                m_[2] = (m_[0] * m_[2] + wt * corr) / tot
                m_[0] = tot
                break
        else:
            merged.append([wt, ex, corr])
    return tuple(tuple(float(v) for v in np.concatenate([ex, corr])) for _, ex, corr in merged)


def save_calibration(cal: OdometryCalibration, path: str | Path) -> Path:
    """Write ``cal`` as YAML (units in the keys' comments of the file header), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {'robot': cal.robot, 'gait': cal.gait, 'odom_source': cal.odom_source,
            'heading_source': cal.heading_source,
            'scale': {a: float(v) for a, v in zip(AXES, cal.scale)},
            'cross': {k: float(v) for k, v in zip(CROSS_KEYS, cal.cross)},
            'slip_table': [{'executed': [float(v) for v in e[:3]],
                            'correction': [float(v) for v in e[3:]]} for e in cal.slip_table],
            'slip_width': {a: float(v) for a, v in zip(AXES, cal.slip_width)},
            'executed_turn_gain': float(cal.executed_turn_gain),
            'twist_variance': {a: float(v) for a, v in zip(AXES, cal.twist_variance)},
            'steps': cal.steps, 'truth': cal.truth}
    header = ('# Odometry calibration of one gait (aibo-gait calibrate-odometry).\n'
              '# scale: gains on the odom twist (1 = uncalibrated), executed_turn_gain: on the\n'
              '# executed turn rate (heading_source executed/blend); cross: x += x_from_y * y,\n'
              '# y += y_from_x * x, theta += theta_from_y * y; slip_table: per calibration walk\n'
              '# its executed request and the correction added near it (m/s, m/s, rad/s),\n'
              '# slip_width: the kernel widths over the request; twist_variance: (m/s)^2,\n'
              '# (m/s)^2, (rad/s)^2 of a calibrated step. Load with the odometry_estimator\n'
              '# parameter calibration_file.\n')
    write_atomic(path, header + yaml.safe_dump(data, sort_keys=False))
    return path


#: the keys of a calibration file (save_calibration writes them all)
CALIBRATION_KEYS = ('robot', 'gait', 'odom_source', 'heading_source', 'scale', 'cross',
                    'slip_table', 'slip_width', 'executed_turn_gain', 'twist_variance', 'steps',
                    'truth')


def load_calibration(path: str | Path) -> OdometryCalibration:
    """Read a file written by :func:`save_calibration` (or by hand: robot, gait, scale with
    x/y/theta; the rest optional). A file that does not fit is a one-line
    :class:`OdometryError` naming the file and what is wrong."""
    path = Path(path)
    data = load_yaml(path, OdometryError, 'odometry calibration')
    if not isinstance(data, dict) or 'scale' not in data:
        raise file_error(OdometryError, path, 'not an odometry calibration (no "scale")')

    def bad(what: str) -> OdometryError:
        return file_error(OdometryError, path, what)

    unknown = [k for k in data if k not in CALIBRATION_KEYS]
    if unknown:
        raise bad(f'unknown key {shown(unknown[0])} (known: {", ".join(CALIBRATION_KEYS)})')

    def triple(key: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
        v = data.get(key)
        if v is None:
            return default
        try:
            if isinstance(v, dict):
                extra = [k for k in v if k not in AXES]
                if extra:
                    raise ValueError(f'unknown axis {shown(extra[0])}')
                out = tuple(number(v[a], key) for a in AXES)
            elif isinstance(v, list):
                out = tuple(number(x, key) for x in v)
            else:
                raise ValueError(f'got {shown(v)}')
        except (KeyError, ValueError) as exc:
            raise bad(f'{key} must have x, y, theta numbers ({one_line(str(exc), 80)})') from None
        if len(out) != 3 or not all(x > 0 for x in out):
            raise bad(f'{key} must be three positive numbers, got {shown(v)}')
        return out  # type: ignore[return-value]

    def text(key: str, default: str) -> str:
        v = data.get(key, default)
        if not isinstance(v, str):
            raise bad(f'{key} must be a string, got {shown(v)}')
        return v

    cross = data.get('cross') or {}
    try:
        if not isinstance(cross, dict) or any(k not in CROSS_KEYS for k in cross):
            raise ValueError
        terms = tuple(number(cross.get(k, 0.0), k) for k in CROSS_KEYS)
    except ValueError:
        raise bad(f'cross must map {", ".join(CROSS_KEYS)} to finite numbers, '
                  f'got {shown(cross)}') from None
    slip = []
    entries = data.get('slip_table') or []
    if not isinstance(entries, list):
        raise bad(f'slip_table must be a list, got {shown(entries)}')
    for k, e in enumerate(entries, 1):
        try:
            if not isinstance(e, dict) or sorted(e) != ['correction', 'executed'] \
                    or not all(isinstance(e[f], list) and len(e[f]) == 3 for f in e):
                raise ValueError
            slip.append(tuple(number(v, 'slip_table') for v in (*e['executed'],
                                                                *e['correction'])))
        except ValueError:
            raise bad(f'slip_table entry {k} needs executed and correction, three finite '
                      f'numbers each') from None
    try:
        gain = number(data.get('executed_turn_gain', 1.0), 'executed_turn_gain')
        steps = number(data.get('steps', 0), 'steps', integer=True)
    except ValueError as exc:
        raise bad(str(exc)) from None
    if steps < 0:
        raise bad(f'steps must not be negative, got {steps}')
    cal = OdometryCalibration(
        robot=text('robot', ''), gait=text('gait', ''), cross=terms,  # type: ignore[arg-type]
        slip_table=tuple(slip), slip_width=triple('slip_width', OdometryConfig.slip_width),
        odom_source=text('odom_source', DEFAULT_ODOM_SOURCE),
        heading_source=text('heading_source', 'measured'),
        scale=triple('scale', (1.0, 1.0, 1.0)),
        executed_turn_gain=gain,
        twist_variance=triple('twist_variance', OdometryCalibration.twist_variance),
        steps=int(steps), truth=text('truth', ''))
    try:
        cal.apply()     # validates source, heading source and gains
    except OdometryError as exc:
        raise bad(str(exc)) from None
    return cal
