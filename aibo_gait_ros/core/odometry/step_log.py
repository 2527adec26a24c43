"""The estimator's step log: every published step as one JSON line (``step_log``)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from aibo_gait_ros.core.errors import OdometryError, file_error, one_line, read_bytes
from aibo_gait_ros.core.odometry.steps import StepResult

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
    if not isinstance(rec, dict):
        raise TypeError(f'a step record is a JSON object, got {type(rec).__name__}')
    if not isinstance(rec['gait_id'], str) or not isinstance(rec['valid'], bool) \
            or isinstance(rec['step_index'], bool) or not isinstance(rec['step_index'], int) \
            or rec['step_index'] < 0:
        raise ValueError('gait_id must be a string, valid true or false, step_index an '
                         'integer >= 0')
    start, end, duration = float(rec['start']), float(rec['end']), float(rec['duration'])
    if not (math.isfinite(start) and math.isfinite(end) and math.isfinite(duration)):
        raise ValueError('start, end and duration must be finite')
    return StepResult(gait_id=str(rec['gait_id']), step_index=int(rec['step_index']),
                      start=start, end=end, duration=duration, valid=bool(rec['valid']),
                      reason=str(rec.get('reason', '')),
                      **{k: arr(k, 3) for k in _TRIPLES},
                      contact_fraction=arr('contact_fraction', 2))


#: the unreadable lines of a step log named one by one; the rest are counted
MAX_PROBLEMS = 5


def read_step_log(path: str | Path) -> tuple[list[StepResult], list[str]]:
    """The steps of a ``step_log`` file, and one line per line it could not read (a log cut
    off mid-line by a crash keeps every complete step before it): the first
    :data:`MAX_PROBLEMS` by number, then one line counting the others. A file that cannot be
    read, or none of whose lines is a step record, is a one-line :class:`OdometryError`."""
    import json
    path = Path(path)
    data = read_bytes(path, OdometryError, 'step log')
    steps: list[StepResult] = []
    problems: list[str] = []
    skipped = 0
    for n, raw in enumerate(data.split(b'\n'), 1):
        if not raw.strip():
            continue
        try:
            steps.append(step_from_record(json.loads(raw.decode('utf-8'))))
            continue
        except UnicodeDecodeError as exc:
            reason = f'not UTF-8 text (byte {exc.start})'
        except (ValueError, KeyError, TypeError, AttributeError, ArithmeticError,
                RecursionError) as exc:
            reason = one_line(f'{type(exc).__name__}: {exc}', 120)
        skipped += 1
        if skipped <= MAX_PROBLEMS:
            problems.append(f'{path}:{n}: skipped, not a step record ({reason})')
    if skipped and not steps:
        raise file_error(OdometryError, path, f'not a step log: no line is a step record '
                                              f'({problems[0].split(": ", 1)[1]})')
    if skipped > MAX_PROBLEMS:
        problems.append(f'{path}: {skipped - MAX_PROBLEMS} more lines skipped, not step records')
    return steps, problems
