"""Benchmark: does the proprioceptive fitness rank gaits as ground truth does?

``n`` random perturbations of a starting gait (the robot's own, core.paths.default_gait: the
ERS-7's ``config/gaits/ers7_initial.yaml`` by default; ``-o robot=ers210`` walks the paper's
Table 1 initial gait on the ERS-210; ``-o gait=FILE`` any other),
each gene moved by U(−r, r) with the schema's mutation radius r (eq. 9) and clipped to the
bounds, walk the forward experiment ("as fast as possible", 5 s, 2 s ignored) on the
simulator. For each odometry choice (swing, exact) the Spearman rank correlation is reported
between the fitness and the ground-truth forward speed over the assessed window, and between
the vibration (eq. 14) and the ground-truth body shaking (Σ std of the trunk's world-frame
acceleration, from second differences of its position). Goal: ρ(fitness, speed) ≥ 0.8.

Beside them, not the paper's: ``swing_forearm``, the swing odometry's x and y averaged per
step with the front legs' cowling measurement (core.odometry.forearm, core.odometry.
step_speeds), the same fitness otherwise.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from aibo_gait_ros.core.evolution.paper import mutate
from aibo_gait_ros.core.fitness.config import FitnessConfig
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.robot.config import FRAME_DT
from aibo_gait_ros.core.schema import gait_from_array, load_gait, load_schema
from aibo_gait_ros.core.trial.walk import run_trial, truth_shaking, truth_speed

CHOICES = ('swing', 'exact', 'swing_forearm', 'rigid')


def spearman(a: np.ndarray | list[float], b: np.ndarray | list[float]) -> float:
    """Spearman's ρ: Pearson correlation of the ranks (ties get their mean rank); NaN pairs
    are dropped."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        return math.nan

    def ranks(v: np.ndarray) -> np.ndarray:
        order = np.argsort(v, kind='mergesort')
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for u in np.unique(v):          # mean rank of ties
            m = v == u
            if m.sum() > 1:
                r[m] = r[m].mean()
        return r
    rx, ry = ranks(x), ranks(y)
    rx -= rx.mean()
    ry -= ry.mean()
    den = math.sqrt(float((rx * rx).sum() * (ry * ry).sum()))
    return float((rx * ry).sum() / den) if den > 0 else math.nan


def run(n: int = 100, seed: int = 0, robot: str = 'ers7', seconds: float = 5.0,
        ignore: float = 2.0, scale: float = 1.0, gait: str = '') -> dict[str, Any]:
    """Evaluate ``n`` perturbations (radius × ``scale``) of ``gait`` (a YAML file; default the
    robot's start gait); the JSON of the benchmark."""
    schema = load_schema()
    gait_file = Path(gait) if gait else default_gait(robot)
    start = load_gait(gait_file)
    g0 = start.as_array(schema)
    rng = np.random.default_rng(seed)
    cfg = FitnessConfig(transition=ignore, assess=seconds - ignore)
    rows = []
    t0 = time.perf_counter()
    for k in range(n):
        genes = g0 if k == 0 else schema.clip(mutate(g0, schema.radius * scale, rng))
        gait_k = gait_from_array(genes, f'perturbation{k}', schema)
        trial = run_trial(robot, gait_k, seconds=seconds, request=as_fast_as_possible(robot),
                          seed=seed + k, fitness=cfg, fitness_odometry=CHOICES)
        i0, i1 = int(round(ignore / FRAME_DT)), int(round(seconds / FRAME_DT))
        row: dict[str, Any] = {
            'speed_truth': float(truth_speed(trial, i0, i1)[0]),
            'shaking_truth': truth_shaking(trial, i0 + 1, i1),
            'fell': bool(trial.fallen[:i1 + 1].any()),
        }
        for c in CHOICES:
            rep = trial.fitness[c][0] if trial.fitness[c] else None
            row[f'fitness_{c}'] = rep.fitness if rep is not None else math.nan
            row[f'status_{c}'] = rep.status if rep is not None else 'none'
            row[f'vibration_{c}'] = rep.vibration if rep is not None else math.nan
            row[f'speed_{c}'] = float(rep.measured_mean[0]) if rep is not None else math.nan
        rows.append(row)
    wall = time.perf_counter() - t0
    col = {k: np.array([r[k] for r in rows], dtype=float)
           for k in rows[0] if not k.startswith('status') and k != 'fell'}
    out: dict[str, Any] = {
        'benchmark': 'fitness-validity', 'n': n, 'seed': seed, 'robot': robot,
        'gait': gait_file.stem,
        'seconds': seconds, 'ignore': ignore, 'radius_scale': scale,
        'wall_seconds': wall, 'fell': int(sum(r['fell'] for r in rows)),
        'speed_truth_range': [float(np.nanmin(col['speed_truth'])),
                              float(np.nanmax(col['speed_truth']))],
        'goal_spearman_fitness_speed': 0.8,
    }
    for c in CHOICES:
        out[c] = {
            'spearman_fitness_speed': spearman(col[f'fitness_{c}'], col['speed_truth']),
            'spearman_measured_speed_truth_speed': spearman(col[f'speed_{c}'],
                                                            col['speed_truth']),
            'spearman_vibration_shaking': spearman(col[f'vibration_{c}'],
                                                   col['shaking_truth']),
            'mean_ratio_measured_to_truth': float(np.nanmean(col[f'speed_{c}'])
                                                  / np.nanmean(col['speed_truth'])),
            'valid_reports': int(sum(r[f'status_{c}'] == 'ok' for r in rows)),
            'statuses': {s: int(sum(r[f'status_{c}'] == s for r in rows))
                         for s in sorted({r[f'status_{c}'] for r in rows})},
        }
        out[c]['goal_met'] = bool(out[c]['spearman_fitness_speed'] >= 0.8)
    out['rows'] = rows
    return out


def summary(result: dict[str, Any]) -> str:
    lines = [f'{result["n"]} perturbations of {result.get("gait", "ers7_initial")} on the '
             f'{result.get("robot", "ers7")}, true forward speed '
             f'{result["speed_truth_range"][0]:.3f}..{result["speed_truth_range"][1]:.3f} m/s, '
             f'{result["fell"]} fell, {result["wall_seconds"]:.0f} s']
    for c in CHOICES:
        r = result[c]
        lines.append(f'{c:13s} ρ(fitness, speed) {r["spearman_fitness_speed"]:.3f} '
                     f'(goal 0.8: {"met" if r["goal_met"] else "MISSED"}), '
                     f'ρ(measured, true speed) {r["spearman_measured_speed_truth_speed"]:.3f}, '
                     f'ρ(vibration, shaking) {r["spearman_vibration_shaking"]:.3f}, '
                     f'statuses {r["statuses"]}')
    return '\n'.join(lines)
