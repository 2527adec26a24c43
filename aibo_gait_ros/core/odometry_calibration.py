"""Odometry calibration: per-axis gains and measured step noise for the ``odom`` output.

The hind-foot odometry of one gait reads each axis with a gain that is not 1 (on the
simulated ERS-7 start gait: forward 1.05, sideways 0.85, turning 0.88 of the truth; docs/
NOTES-odometry-fitness.md, "Calibration"), and its noise per step is what a localization
filter needs as the twist covariance. A team measures both the way it calibrates any
odometry: walk the gait forward, sideways and turning, measure where the robot really went
(tape measure, an overhead camera, or here the simulator's ground truth), and fit.

* :func:`step_samples` — per valid step of a :class:`~aibo_gait_ros.core.evaluate.Trial`: the
  measured twist (the ``odom_source`` variant), the executed request and the true twist over
  the same frames (in the step's mean heading).
* :func:`fit_calibration` — the weighted least-squares gain of each axis (truth ≈ g · measured,
  through the origin, weights = step durations), and the residual variance per axis.
* :func:`calibrate` — simulated walks of one gait in the standard motions on training seeds,
  then :func:`fit_calibration`.
* :func:`save_calibration` / :func:`load_calibration` — a small YAML file (the odometry node's
  ``calibration_file``), :meth:`OdometryCalibration.apply` — an :class:`OdometryConfig` with it.
* A real robot's walks: the odometry node writes every step to a JSON-lines file (its
  parameter ``step_log``; :func:`step_record` / :func:`read_step_log`); a walks file names
  each walk's log and where the robot really went, tape-measured (:func:`load_walks`), and
  :func:`calibrate_from_walks` fits the same calibration from them (``aibo-gait
  calibrate-odometry --walks FILE``). Each walk counts as one sample: its mean measured twist
  against the constant twist that ends at the measured pose (:func:`constant_twist`).

A calibration belongs to one robot, one gait and one carpet. No rclpy here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import yaml

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry import (OdometryConfig, StepResult, calibrated_twist,
                                         linear_calibration, step_speeds)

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
    odom_source: str = 'exact'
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


def _truth_twist(trial: Any, start: float, end: float) -> np.ndarray:
    i0, i1 = trial.frame_at(start), trial.frame_at(end)
    p0, p1 = trial.truth_pose[i0], trial.truth_pose[i1]
    t = max(end - start, 1e-9)
    from aibo_gait_ros.core.evaluate import turned
    dyaw = turned(trial.truth_pose[i0:i1 + 1, 2])
    h = float(p0[2]) + 0.5 * dyaw
    c, s = math.cos(h), math.sin(h)
    dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
    return np.array([(c * dx + s * dy) / t, (-s * dx + c * dy) / t, dyaw / t])


def step_samples(trial: Any, *, odom_source: str = 'exact', skip: float = 1.0
                 ) -> dict[str, np.ndarray]:
    """Valid steps of ``trial`` after ``skip`` s: ``measured`` (n, 3), ``executed`` (n, 3),
    ``truth`` (n, 3) and ``duration`` (n,)."""
    rows: dict[str, list] = {'measured': [], 'executed': [], 'truth': [], 'duration': []}
    for st in trial.steps:
        m = step_speeds(st, odom_source)
        if st.start < skip - 1e-9 or not st.valid or not np.all(np.isfinite(m)) \
                or not np.all(np.isfinite(st.executed)) or st.duration <= 0:
            continue
        rows['measured'].append(np.asarray(m, dtype=float))
        rows['executed'].append(np.asarray(st.executed, dtype=float))
        rows['truth'].append(_truth_twist(trial, st.start, st.end))
        rows['duration'].append(float(st.duration))
    return {k: np.array(v, dtype=float).reshape(-1, 3) if k != 'duration'
            else np.array(v, dtype=float) for k, v in rows.items()}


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
    den = float(np.sum(w * m ** 2))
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
                    odom_source: str = 'exact', heading_source: str = 'measured',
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
    error (docs/NOTES-odometry-fitness.md, "Calibration").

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


def calibration_walks(robot: str, gait: Any, *, seeds: Sequence[int], seconds: float = 8.0,
                      motions: Sequence[tuple[float, float, float]] = MOTIONS,
                      robot_config: Any = None, pose_jitter: float = 0.03) -> list[Any]:
    """Simulated walks (field protocol off, sensor noise on, the start pose perturbed by
    ±``pose_jitter`` rad per joint) of ``gait`` in each of ``motions`` for every seed: the
    trials :func:`calibrate` fits on."""
    from aibo_gait_ros.core.evaluate import as_fast_as_possible, run_trial
    from aibo_gait_ros.core.sim import FieldOptions, SimOptions
    top = as_fast_as_possible(robot)[0]
    trials = []
    for seed in seeds:
        for fx, fy, th in motions:
            trials.append(run_trial(robot_config or robot, gait, seconds=seconds,
                                    request=(fx * top, fy * top, th), seed=int(seed),
                                    sim_options=SimOptions(field=FieldOptions(enabled=False)),
                                    fitness_odometry=(), until_reported=0.0,
                                    pose_jitter=pose_jitter))
    return trials


def calibrate(robot: str, gait: Any, *, seeds: Sequence[int] = (1, 2, 3),
              seconds: float = 8.0, odom_source: str = 'exact',
              heading_source: str = 'measured', skip: float = 1.0,
              cross: bool = False, table: bool = False) -> OdometryCalibration:
    """Calibrate ``gait`` (a GaitSet) on the simulated ``robot`` from :func:`calibration_walks`
    on ``seeds`` against the simulator's ground truth."""
    trials = calibration_walks(robot, gait, seeds=seeds, seconds=seconds)
    samples = merge_samples(step_samples(tr, odom_source=odom_source, skip=skip)
                            for tr in trials)
    return fit_calibration(samples, robot=robot, gait=getattr(gait, 'gait_id', str(gait)),
                           odom_source=odom_source, heading_source=heading_source,
                           cross=cross, table=table,
                           truth=f'simulator ground truth, {len(MOTIONS)} walks of {seconds:g} s '
                                 f'on seeds {" ".join(str(s) for s in seeds)}')


def save_calibration(cal: OdometryCalibration, path: str | Path) -> Path:
    """Write ``cal`` as YAML (units in the keys' comments of the file header)."""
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
    path.write_text(header + yaml.safe_dump(data, sort_keys=False))
    return path


def _number(v: Any, path: Path) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise OdometryError(f'{path}: executed_turn_gain must be a number, got {v!r}') from None


def load_calibration(path: str | Path) -> OdometryCalibration:
    """Read a file written by :func:`save_calibration` (or by hand: robot, gait, scale with
    x/y/theta; the rest optional). Raises :class:`OdometryError` with the reason."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise OdometryError(f'cannot read calibration {path}: {exc}') from None
    if not isinstance(data, dict) or 'scale' not in data:
        raise OdometryError(f'{path}: not an odometry calibration (no "scale")')

    def triple(key: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
        v = data.get(key)
        if v is None:
            return default
        try:
            out = tuple(float(v[a]) for a in AXES) if isinstance(v, dict) else tuple(
                float(x) for x in v)
        except (KeyError, TypeError, ValueError):
            raise OdometryError(f'{path}: {key} must have x, y, theta numbers') from None
        if len(out) != 3 or not all(math.isfinite(x) and x > 0 for x in out):
            raise OdometryError(f'{path}: {key} must be three positive numbers, got {v}')
        return out  # type: ignore[return-value]

    cross = data.get('cross') or {}
    try:
        terms = tuple(float(cross.get(k, 0.0)) for k in CROSS_KEYS)
    except (AttributeError, TypeError, ValueError):
        raise OdometryError(f'{path}: cross must have {", ".join(CROSS_KEYS)} numbers') from None
    if not all(math.isfinite(v) for v in terms):
        raise OdometryError(f'{path}: cross must be finite numbers, got {cross}')
    try:
        slip = tuple(tuple(float(v) for v in (*e['executed'], *e['correction']))
                     for e in data.get('slip_table') or ())
    except (KeyError, TypeError, ValueError):
        raise OdometryError(f'{path}: slip_table entries need executed and correction, '
                            f'three numbers each') from None
    cal = OdometryCalibration(
        robot=str(data.get('robot', '')), gait=str(data.get('gait', '')), cross=terms,
        slip_table=slip, slip_width=triple('slip_width', OdometryConfig.slip_width),
        odom_source=str(data.get('odom_source', 'exact')),
        heading_source=str(data.get('heading_source', 'measured')),
        scale=triple('scale', (1.0, 1.0, 1.0)),
        executed_turn_gain=_number(data.get('executed_turn_gain', 1.0), path),
        twist_variance=triple('twist_variance', OdometryCalibration.twist_variance),
        steps=int(data.get('steps', 0)), truth=str(data.get('truth', '')))
    cal.apply()     # validates source, heading source and gains
    return cal


# -- a real robot's walks: step logs and tape-measured poses ---------------------------------

_TRIPLES = ('measured', 'measured_swing', 'measured_exact', 'measured_forearm',
            'measured_rigid', 'requested', 'executed')


def step_record(step: StepResult) -> dict[str, Any]:
    """One step as a JSON-able dict (a line of the node's ``step_log``); NaN → null."""
    def num(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None
    rec: dict[str, Any] = {'gait_id': step.gait_id, 'step_index': int(step.step_index),
                           'start': float(step.start), 'end': float(step.end),
                           'duration': float(step.duration), 'valid': bool(step.valid),
                           'reason': step.reason}
    for k in _TRIPLES:
        rec[k] = [num(float(v)) for v in getattr(step, k)]
    rec['contact_fraction'] = [num(float(v)) for v in step.contact_fraction]
    return rec


def step_from_record(rec: dict[str, Any]) -> StepResult:
    """The inverse of :func:`step_record`; raises ValueError/KeyError/TypeError on a bad one."""
    def arr(key: str, n: int) -> np.ndarray:
        v = rec.get(key)
        if v is None:       # a field an older log lacks
            return np.full(n, math.nan)
        out = np.array([math.nan if x is None else float(x) for x in v], dtype=float)
        if out.shape != (n,):
            raise ValueError(f'{key} must have {n} numbers, got {len(out)}')
        return out
    start, end, duration = float(rec['start']), float(rec['end']), float(rec['duration'])
    if not (math.isfinite(start) and math.isfinite(end) and math.isfinite(duration)):
        raise ValueError('start, end and duration must be finite')
    return StepResult(gait_id=str(rec['gait_id']), step_index=int(rec['step_index']),
                      start=start, end=end, duration=duration, valid=bool(rec['valid']),
                      reason=str(rec.get('reason', '')),
                      **{k: arr(k, 3) for k in _TRIPLES},
                      contact_fraction=arr('contact_fraction', 2))


def read_step_log(path: str | Path) -> tuple[list[StepResult], list[str]]:
    """The steps of a ``step_log`` file, and one line per line it could not read (a log cut
    off mid-line by a crash keeps every complete step before it)."""
    import json
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise OdometryError(f'cannot read step log {path}: {exc.strerror or exc}') from None
    steps: list[StepResult] = []
    problems: list[str] = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            steps.append(step_from_record(json.loads(line)))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            problems.append(f'{path}:{n}: skipped, not a step record ({exc})')
    return steps, problems


def constant_twist(moved: Sequence[float], seconds: float) -> np.ndarray:
    """The constant body twist (x, y, θ) that moves the robot by ``moved`` — the end pose
    (x, y in m, the total turn θ in rad, unwrapped) in the start pose's frame — in ``seconds``.
    The inverse of :func:`core.odometry._advance`. Raises :class:`OdometryError` when the turn
    is so close to whole circles that the translation is not determined."""
    dx, dy, dth = (float(v) for v in moved)
    if not (seconds > 0 and all(math.isfinite(v) for v in (dx, dy, dth))):
        raise OdometryError(f'a walk needs a finite end pose and a positive time, got '
                            f'{list(moved)} in {seconds} s')
    w = dth / seconds
    if abs(dth) > 1e-9:
        s, c = math.sin(dth) / w, (1.0 - math.cos(dth)) / w
    else:
        s, c = seconds * (1.0 - dth * dth / 6.0), seconds * dth / 2.0
    det = s * s + c * c          # the chord of the arc over its length, squared, × T²
    if det < (0.05 * seconds) ** 2:
        raise OdometryError(f'a turn of {dth:.2f} rad is too close to whole circles: where '
                            f'the robot ended says nothing of its speed; end the walk a '
                            f'half turn earlier or later')
    return np.array([(s * dx + c * dy) / det, (s * dy - c * dx) / det, w])


@dataclass(frozen=True)
class Walk:
    """One calibration walk of a real robot: its steps (from the node's ``step_log``) and
    where it really went over them."""

    name: str
    steps: tuple[StepResult, ...]
    moved: tuple[float, float, float]   # m, m, rad (total turn) in the start pose's frame


def walk_samples(walk: Walk, *, odom_source: str = 'exact', min_valid: float = 0.8
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """``(mean, per_step)``: the walk as one sample (its duration-weighted mean measured twist
    and executed request over its valid steps, against the constant twist that ends at
    ``walk.moved`` over the whole walk, first step start to last step end), and its valid
    steps each against that same truth (for the step noise). A walk whose valid steps cover
    less than ``min_valid`` of its time is refused: its invalid steps moved the robot too."""
    if not walk.steps:
        raise OdometryError(f'walk {walk.name}: no steps')
    t0 = min(s.start for s in walk.steps)
    t1 = max(s.end for s in walk.steps)
    ok = []                     # (step, its measured twist), valid steps only
    for s in walk.steps:
        if s.valid and s.duration > 0 and np.all(np.isfinite(s.executed)):
            m = np.asarray(step_speeds(s, odom_source), dtype=float)
            if np.all(np.isfinite(m)):
                ok.append((s, m))
    valid_time = sum(s.duration for s, _ in ok)
    if not ok or valid_time < min_valid * (t1 - t0):
        raise OdometryError(
            f'walk {walk.name}: valid {odom_source} steps cover {valid_time:.2f} s of '
            f'{t1 - t0:.2f} s (at least {100 * min_valid:.0f} % needed)')
    truth = constant_twist(walk.moved, t1 - t0)
    m = np.array([mi for _, mi in ok], dtype=float)
    e = np.array([s.executed for s, _ in ok], dtype=float)
    d = np.array([s.duration for s, _ in ok], dtype=float)
    per_step = {'measured': m, 'executed': e, 'truth': np.tile(truth, (len(ok), 1)),
                'duration': d}
    mean = {'measured': (m * d[:, None]).sum(0)[None] / d.sum(),
            'executed': (e * d[:, None]).sum(0)[None] / d.sum(),
            'truth': truth[None], 'duration': np.array([d.sum()])}
    return mean, per_step


def trial_walk(trial: Any, *, skip: float = 1.0, name: str = '') -> Walk:
    """A simulated walk as a team records a real one: its steps after ``skip`` s, and where
    the trunk really went over them (the end pose in the start pose's frame, the turn
    unwrapped), as a tape measure and a count of turns would give it; nothing per step."""
    from aibo_gait_ros.core.evaluate import relative_pose, turned
    steps = tuple(s for s in trial.steps if s.start >= skip - 1e-9)
    if not steps:
        raise OdometryError(f'walk {name}: no steps after {skip:g} s')
    i0, i1 = trial.frame_at(steps[0].start), trial.frame_at(steps[-1].end)
    x, y, _ = relative_pose(trial.truth_pose[i0], trial.truth_pose[i1])
    return Walk(name, steps, (float(x), float(y),
                              float(turned(trial.truth_pose[i0:i1 + 1, 2]))))


def load_walks(path: str | Path) -> tuple[dict[str, str], list[Walk], list[str]]:
    """Read a walks file: ``robot``, ``gait`` and ``walks``, each a ``log`` (a step_log file,
    relative to the walks file), ``moved`` ([x m, y m, turn rad]: the end pose in the start
    pose's frame, the turn unwrapped) and optionally ``from`` / ``to`` (s, the log's stamps:
    only the steps inside). Returns the labels, the walks and the logs' unreadable lines."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise OdometryError(f'cannot read walks file {path}: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('walks'), list) \
            or not data['walks']:
        raise OdometryError(f'{path}: not a walks file (no "walks" list)')
    walks: list[Walk] = []
    problems: list[str] = []
    for i, w in enumerate(data['walks'], 1):
        if not isinstance(w, dict) or 'log' not in w or 'moved' not in w:
            raise OdometryError(f'{path}: walk {i} needs "log" and "moved"')
        try:
            moved = tuple(float(v) for v in w['moved'])
            lo = float(w.get('from', -math.inf))
            hi = float(w.get('to', math.inf))
        except (TypeError, ValueError):
            raise OdometryError(f'{path}: walk {i}: moved must be [x, y, turn] numbers, '
                                f'from/to numbers') from None
        if len(moved) != 3:
            raise OdometryError(f'{path}: walk {i}: moved must be [x, y, turn], got '
                                f'{w["moved"]}')
        steps, bad = read_step_log(path.parent / str(w['log']))
        problems += bad
        inside = tuple(s for s in steps if s.start >= lo - 1e-9 and s.end <= hi + 1e-9)
        walks.append(Walk(name=str(w.get('name', f'{i} ({w["log"]})')), steps=inside,
                          moved=moved))  # type: ignore[arg-type]
    labels = {'robot': str(data.get('robot', '')), 'gait': str(data.get('gait', ''))}
    return labels, walks, problems


def calibrate_from_walks(walks: Sequence[Walk], *, robot: str, gait: str,
                         odom_source: str = 'exact', heading_source: str = 'measured',
                         cross: bool = False, table: bool = False, truth: str = ''
                         ) -> OdometryCalibration:
    """:func:`fit_calibration` with one sample per walk (:func:`walk_samples`), at least 3
    walks; the step noise (``twist_variance``) over the walks' valid steps, each against its
    walk's constant twist."""
    if len(walks) < 3:
        raise OdometryError(f'calibration needs at least 3 walks, got {len(walks)}')
    pairs = [walk_samples(w, odom_source=odom_source) for w in walks]
    cal = fit_calibration(merge_samples(p[0] for p in pairs), robot=robot, gait=gait,
                          odom_source=odom_source, heading_source=heading_source,
                          cross=cross, table=table,
                          truth=truth or f'{len(walks)} measured walks')
    steps = merge_samples(p[1] for p in pairs)
    return dataclasses.replace(cal, steps=int(len(steps['duration'])),
                               twist_variance=twist_variance(cal.apply(), steps))
