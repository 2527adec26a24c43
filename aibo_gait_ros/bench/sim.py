"""Benchmark of the simulator core alone: physics steps per second and real-time factor.

Drives ``AiboSim`` with precomputed sinusoidal joint targets (a diagonal trot, no IK, no ROS),
so the number is the cost of the model, its contacts and its sensor models. The baseline,
measured in the same run on the same compiled model and the same targets, is the raw
``mujoco.mj_step`` loop (``ctrl`` set per frame, nothing else): ``core_cost_ratio`` is the
core's wall time over the baseline's (1.0 = no overhead beyond MuJoCo itself).
"""
from __future__ import annotations

import math
import time
from typing import Any

import mujoco
import numpy as np

from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS, load_robot
from aibo_gait_ros.core.sim import AiboSim, SimOptions, standing_pose


def _trot_targets(q0: np.ndarray, frames: int, freq: float = 2.0, amp: float = 0.25,
                  lift: float = 0.5) -> np.ndarray:
    """(frames, 12) joint targets of a sinusoidal diagonal trot around pose q0."""
    t = (np.arange(frames) + 1) * FRAME_DT
    out = np.repeat(q0[None, :], frames, axis=0)
    for i, leg in enumerate(LEGS):
        th = 2 * math.pi * freq * t + (0.0 if leg in ('lf', 'rh') else math.pi)
        sign = -1.0 if leg[1] == 'f' else 1.0
        out[:, 3 * i] += sign * amp * np.cos(th)
        out[:, 3 * i + 2] += lift * np.maximum(0.0, np.sin(th))
    return out


def run(seconds: float = 20.0, robot: str = 'ers7', seed: int = 0,
        substeps: int = 4) -> dict[str, Any]:
    """Simulate ``seconds`` of trotting; return the JSON fields of ``bench sim``."""
    cfg = load_robot(robot)
    t_build = time.perf_counter()
    sim = AiboSim(cfg, seed=seed, options=SimOptions(substeps=substeps))
    build_s = time.perf_counter() - t_build
    frames = max(1, int(round(seconds / FRAME_DT)))
    targets = _trot_targets(standing_pose(cfg), frames)
    sim.reset()
    t0 = time.perf_counter()
    frame = None
    for k in range(frames):
        frame = sim.step(targets[k])
    wall = time.perf_counter() - t0
    # baseline: raw mj_step on the same model, same targets, same substeps
    sim.reset()
    m, d = sim.model, sim.data
    t1 = time.perf_counter()
    for k in range(frames):
        d.ctrl[:] = targets[k]
        mujoco.mj_step(m, d, substeps)
    base_wall = time.perf_counter() - t1
    sim_s = frames * FRAME_DT
    assert frame is not None and frame.truth is not None
    return {
        'benchmark': 'sim',
        'robot': robot,
        'sim_seconds': sim_s,
        'wall_seconds': wall,
        'frames': frames,
        'substeps': substeps,
        'physics_timestep': FRAME_DT / substeps,
        'steps_per_second': frames * substeps / wall,
        'frames_per_second': frames / wall,
        'real_time_factor': sim_s / wall,
        'baseline': 'raw mujoco.mj_step of the same model and targets',
        'baseline_steps_per_second': frames * substeps / base_wall,
        'baseline_real_time_factor': sim_s / base_wall,
        'core_cost_ratio': wall / base_wall,
        'model_build_seconds': build_s,
        'distance_ground_truth': float(np.hypot(*frame.truth.pose[:2])),
        'fallen': frame.truth.fallen,
    }


def summary(result: dict[str, Any]) -> str:
    """Human-readable lines of ``bench sim``: the core against the raw mj_step baseline."""
    return (f"sim ({result['robot']}, {result['sim_seconds']:.0f} s simulated): core "
            f"{result['real_time_factor']:.1f}x real time, raw mj_step baseline "
            f"{result['baseline_real_time_factor']:.1f}x; core cost ratio "
            f"{result['core_cost_ratio']:.2f} (core wall time / baseline wall time, same run)")
