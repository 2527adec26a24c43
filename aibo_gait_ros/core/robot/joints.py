"""Validation of joint arrays that arrive from outside (commands, recorded frames).

A bad command never reaches a servo: unknown or missing joint names, arrays of unequal
length, NaN/inf, targets outside the joint limits each raise :class:`JointCommandError`
whose message names the joint.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.core.robot.config import JOINT_NAMES, RobotConfig

# Targets this close outside a limit are clipped, not rejected (float round-off of an IK
# that clips to the same limits): 1e-6 rad.
LIMIT_TOLERANCE = 1e-6


class JointCommandError(AiboGaitError, ValueError):
    """A joint array does not fit the robot (names, lengths, values, limits)."""


def order_joint_array(names: Sequence[str], values: Sequence[float], *,
                      what: str = 'joint array') -> np.ndarray:
    """Values re-ordered to JOINT_NAMES; every one of the 12 names exactly once, finite."""
    names, values = list(names), list(values)
    if len(names) != len(values):
        raise JointCommandError(f'{what}: {len(names)} names but {len(values)} values')
    index = {}
    for i, n in enumerate(names):
        if n not in JOINT_NAMES:
            raise JointCommandError(f'{what}: unknown joint {n!r}')
        if n in index:
            raise JointCommandError(f'{what}: joint {n!r} given twice')
        index[n] = i
    missing = [n for n in JOINT_NAMES if n not in index]
    if missing:
        raise JointCommandError(f'{what}: missing joint {missing[0]!r}'
                                + (f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''))
    out = np.empty(len(JOINT_NAMES))
    for k, n in enumerate(JOINT_NAMES):
        v = float(values[index[n]])
        if not math.isfinite(v):
            raise JointCommandError(f'{what}: joint {n!r} is not finite ({v})')
        out[k] = v
    return out


def validate_command(names: Sequence[str], positions: Sequence[float],
                     robot: RobotConfig) -> np.ndarray:
    """12 joint targets (rad, JOINT_NAMES order) checked against the robot's limits."""
    q = order_joint_array(names, positions, what='joint command')
    lo, hi = robot.joint_lower, robot.joint_upper
    for k, n in enumerate(JOINT_NAMES):
        if q[k] < lo[k] - LIMIT_TOLERANCE or q[k] > hi[k] + LIMIT_TOLERANCE:
            raise JointCommandError(
                f'joint command: joint {n!r} target {q[k]:.6g} rad is outside its limits '
                f'[{lo[k]:.4f}, {hi[k]:.4f}]')
    return np.clip(q, lo, hi)


def validate_commands(commands: np.ndarray, robot: RobotConfig, *,
                      what: str = 'joint command batch') -> np.ndarray:
    """(n, 12) joint targets (rad, JOINT_NAMES order, one row a frame) checked at once: every
    value finite and within the limits (the error names the first bad frame and joint), the
    rows clipped as :func:`validate_command` clips one."""
    q = np.asarray(commands, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(JOINT_NAMES):
        raise JointCommandError(f'{what}: {q.shape} targets, want (n, {len(JOINT_NAMES)})')
    lo, hi = robot.joint_lower, robot.joint_upper
    bad = ~np.isfinite(q) | (q < lo - LIMIT_TOLERANCE) | (q > hi + LIMIT_TOLERANCE)
    if bad.any():
        k, j = (int(i) for i in np.argwhere(bad)[0])
        n, v = JOINT_NAMES[j], q[k, j]
        if not math.isfinite(v):
            raise JointCommandError(f'{what}: frame {k}: joint {n!r} is not finite ({v})')
        raise JointCommandError(f'{what}: frame {k}: joint {n!r} target {v:.6g} rad is outside '
                                f'its limits [{lo[j]:.4f}, {hi[j]:.4f}]')
    return np.clip(q, lo, hi)
