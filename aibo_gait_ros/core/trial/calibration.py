"""Calibration walks on the simulator: the odometry calibration against ground truth.

:func:`calibration_walks` walks one gait in the standard motions (:data:`~aibo_gait_ros.core.
odometry.calibration.MOTIONS`) on training seeds; :func:`step_samples` turns a trial's valid
steps into (measured, executed, truth, duration) samples; :func:`calibrate` fits them
(``aibo-gait calibrate-odometry``). :func:`trial_walk` turns a simulated walk into what a tape
measure gives on a real one (its end pose only), for the measured-walks path.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from aibo_gait_ros.core.errors import OdometryError
from aibo_gait_ros.core.odometry.calibration import (
    MOTIONS,
    OdometryCalibration,
    fit_calibration,
    merge_samples,
)
from aibo_gait_ros.core.odometry.config import DEFAULT_ODOM_SOURCE
from aibo_gait_ros.core.odometry.steps import step_speeds
from aibo_gait_ros.core.odometry.walks import Walk


def _truth_twist(trial: Any, start: float, end: float) -> np.ndarray:
    i0, i1 = trial.frame_at(start), trial.frame_at(end)
    p0, p1 = trial.truth_pose[i0], trial.truth_pose[i1]
    t = max(end - start, 1e-9)
    from aibo_gait_ros.core.odometry.pose import turned
    dyaw = turned(trial.truth_pose[i0:i1 + 1, 2])
    h = float(p0[2]) + 0.5 * dyaw
    c, s = math.cos(h), math.sin(h)
    dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
    return np.array([(c * dx + s * dy) / t, (-s * dx + c * dy) / t, dyaw / t])


def step_samples(trial: Any, *, odom_source: str = DEFAULT_ODOM_SOURCE, skip: float = 1.0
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


def calibration_walks(robot: str, gait: Any, *, seeds: Sequence[int], seconds: float = 8.0,
                      motions: Sequence[tuple[float, float, float]] = MOTIONS,
                      robot_config: Any = None, pose_jitter: float = 0.03) -> list[Any]:
    """Simulated walks (field protocol off, sensor noise on, the start pose perturbed by
    ±``pose_jitter`` rad per joint) of ``gait`` in each of ``motions`` for every seed: the
    trials :func:`calibrate` fits on."""
    from aibo_gait_ros.core.requests import as_fast_as_possible
    from aibo_gait_ros.core.sim import FieldOptions, SimOptions
    from aibo_gait_ros.core.trial.walk import run_trial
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
              seconds: float = 8.0, odom_source: str = DEFAULT_ODOM_SOURCE,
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


def trial_walk(trial: Any, *, skip: float = 1.0, name: str = '') -> Walk:
    """A simulated walk as a team records a real one: its steps after ``skip`` s, and where
    the trunk really went over them (the end pose in the start pose's frame, the turn
    unwrapped), as a tape measure and a count of turns would give it; nothing per step."""
    from aibo_gait_ros.core.odometry.pose import relative_pose, turned
    steps = tuple(s for s in trial.steps if s.start >= skip - 1e-9)
    if not steps:
        raise OdometryError(f'walk {name}: no steps after {skip:g} s')
    i0, i1 = trial.frame_at(steps[0].start), trial.frame_at(steps[-1].end)
    x, y, _ = relative_pose(trial.truth_pose[i0], trial.truth_pose[i1])
    return Walk(name, steps, (float(x), float(y),
                              float(turned(trial.truth_pose[i0:i1 + 1, 2]))))
