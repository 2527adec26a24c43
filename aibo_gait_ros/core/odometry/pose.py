"""Integrating measured steps into ``odom``: the pose, its covariance, the calibrated twist.

A valid step moves the pose with its calibrated twist (:func:`calibrated_twist`: gains, cross
terms and the slip table of a calibration, :func:`slip_correction`); an invalid one with the
executed request (forward odometry) or not at all. Pose geometry helpers for evaluation
(:func:`relative_pose`, :func:`turned`) live here too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.steps import StepResult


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


def advance(pose: np.ndarray, twist: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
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
    new, _ = advance(state.pose, state.twist, dt)
    return new


def turned(yaw: np.ndarray) -> float:
    """Signed yaw change (rad) along a sequence of frame yaws, each step wrapped to (−π, π]:
    more than half a turn in a window is counted, not folded (2 rad/s for 3 s is 6 rad)."""
    y = np.asarray(yaw, dtype=float)
    if len(y) < 2:
        return 0.0
    return float(np.sum(np.remainder(np.diff(y) + math.pi, 2.0 * math.pi) - math.pi))


def relative_pose(pose0: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``pose`` (x, y, yaw) expressed in the frame of ``pose0``, the yaw wrapped to (−π, π]."""
    c, s = math.cos(pose0[2]), math.sin(pose0[2])
    dx, dy = pose[0] - pose0[0], pose[1] - pose0[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy,
                     math.remainder(pose[2] - pose0[2], 2 * math.pi)])
