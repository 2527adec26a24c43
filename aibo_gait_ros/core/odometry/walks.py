"""Calibration from a real robot's measured walks (``aibo-gait calibrate-odometry --walks``).

The odometry node writes every step to a JSON-lines file (its parameter ``step_log``); a walks
file names each walk's log and where the robot really went, tape-measured (:func:`load_walks`),
and :func:`calibrate_from_walks` fits the calibration from them. Each walk counts as one sample:
its mean measured twist against the constant twist that ends at the measured pose
(:func:`constant_twist`).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError, file_error, load_yaml, number, shown
from aibo_gait_ros.core.odometry.calibration import (
    OdometryCalibration,
    fit_calibration,
    merge_samples,
    twist_variance,
)
from aibo_gait_ros.core.odometry.config import DEFAULT_ODOM_SOURCE
from aibo_gait_ros.core.odometry.step_log import read_step_log
from aibo_gait_ros.core.odometry.steps import StepResult, step_speeds


def constant_twist(moved: Sequence[float], seconds: float) -> np.ndarray:
    """The constant body twist (x, y, θ) that moves the robot by ``moved`` — the end pose
    (x, y in m, the total turn θ in rad, unwrapped) in the start pose's frame — in ``seconds``.
    The inverse of :func:`core.odometry.pose.advance`. Raises :class:`OdometryError` when the turn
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
        raise OdometryError(f'a turn of {dth:.6g} rad is too close to whole circles: where '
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


def walk_samples(walk: Walk, *, odom_source: str = DEFAULT_ODOM_SOURCE, min_valid: float = 0.8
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


#: the keys of one walk of a walks file
WALK_KEYS = ('log', 'moved', 'from', 'to', 'name')


def load_walks(path: str | Path) -> tuple[dict[str, str], list[Walk], list[str]]:
    """Read a walks file: ``robot``, ``gait`` and ``walks``, each a ``log`` (a step_log file,
    relative to the walks file), ``moved`` ([x m, y m, turn rad]: the end pose in the start
    pose's frame, the turn unwrapped) and optionally ``from`` / ``to`` (s, the log's stamps:
    only the steps inside). Returns the labels, the walks and the logs' unreadable lines."""
    path = Path(path)
    data = load_yaml(path, OdometryError, 'walks file')
    if not isinstance(data, dict) or not isinstance(data.get('walks'), list) \
            or not data['walks']:
        raise file_error(OdometryError, path, 'not a walks file (no "walks" list)')
    unknown = [k for k in data if k not in ('robot', 'gait', 'walks')]
    if unknown:
        raise file_error(OdometryError, path, f'unknown key {shown(unknown[0])} (known: robot, '
                                              f'gait, walks)')
    walks: list[Walk] = []
    problems: list[str] = []
    for i, w in enumerate(data['walks'], 1):
        if not isinstance(w, dict) or 'log' not in w or 'moved' not in w:
            raise file_error(OdometryError, path, f'walk {i} needs "log" and "moved"')
        extra = [k for k in w if k not in WALK_KEYS]
        if extra:
            raise file_error(OdometryError, path, f'walk {i}: unknown key {shown(extra[0])} '
                                                  f'(known: {", ".join(WALK_KEYS)})')
        if not isinstance(w['log'], str) or not isinstance(w.get('name', ''), str):
            raise file_error(OdometryError, path, f'walk {i}: log and name must be strings')
        try:
            if not isinstance(w['moved'], list):
                raise ValueError
            moved = tuple(number(v, 'moved') for v in w['moved'])
            lo = -math.inf if w.get('from') is None else number(w['from'], 'from')
            hi = math.inf if w.get('to') is None else number(w['to'], 'to')
        except ValueError:
            raise file_error(OdometryError, path, f'walk {i}: moved must be [x, y, turn] '
                                                  f'numbers, from/to numbers') from None
        if len(moved) != 3:
            raise file_error(OdometryError, path, f'walk {i}: moved must be [x, y, turn], got '
                                                  f'{shown(w["moved"])}')
        steps, bad = read_step_log(path.parent / w['log'])
        problems += bad
        inside = tuple(s for s in steps if s.start >= lo - 1e-9 and s.end <= hi + 1e-9)
        walks.append(Walk(name=str(w.get('name', f'{i} ({w["log"]})')), steps=inside,
                          moved=moved))  # type: ignore[arg-type]
    for key in ('robot', 'gait'):
        if not isinstance(data.get(key, ''), str):
            raise file_error(OdometryError, path, f'{key} must be a string')
    labels = {'robot': str(data.get('robot', '')), 'gait': str(data.get('gait', ''))}
    return labels, walks, problems


def calibrate_from_walks(walks: Sequence[Walk], *, robot: str, gait: str,
                         odom_source: str = DEFAULT_ODOM_SOURCE, heading_source: str = 'measured',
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
