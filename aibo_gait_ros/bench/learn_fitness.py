"""Benchmark: does a better-ranking fitness learn a faster gait? Core only, no ROS.

The paper's algorithm (``make_optimizer('paper', restart_every=4)``) learns the ERS-7 forward
gait from ``config/gaits/ers7_initial.yaml`` for ``evaluations`` 5 s trials
(:func:`~aibo_gait_ros.core.trial.walk.run_trial`, noise seed 1000·seed + k), once per variant
and seed:

* ``swing`` (the baseline, measured in the same run): the assessor's fitness, the paper's
  swing-compensated odometry;
* ``swing_forearm``: the assessor's fitness choice of that name: per step, x and y are the
  mean of the swing odometry's and the front legs' cowling measurement (core.odometry.forearm,
  core.odometry.step_speeds).

The best individual by fitness and the start gait are each re-walked on 3 fresh seeds; the
result is the best's true speed over the start's, and the ratio of each variant's mean to the
baseline's mean; about 3.5 min a run. The figures: docs/benchmarks.md.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from aibo_gait_ros.core.evolution.registry import make_optimizer
from aibo_gait_ros.core.evolution.registry import run as run_optimizer
from aibo_gait_ros.core.fitness.config import FitnessConfig
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.robot.config import FRAME_DT
from aibo_gait_ros.core.schema import gait_from_array, load_gait, load_schema
from aibo_gait_ros.core.trial.walk import run_trial, truth_speed

BASELINE = 'swing'
VARIANTS = ('swing', 'swing_forearm')


def _learn(variant: str, seed: int, evaluations: int) -> dict[str, Any]:
    schema = load_schema()
    g0 = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml').as_array(schema)
    cfg = FitnessConfig(transition=2.0, assess=3.0)
    i0, i1 = int(round(2.0 / FRAME_DT)), int(round(5.0 / FRAME_DT))
    told: list[tuple[float, float, np.ndarray]] = []

    def gait(x: np.ndarray, name: str):
        return gait_from_array(np.clip(x, schema.lower, schema.upper), name, schema)

    def evaluate(x: np.ndarray) -> float:
        k = len(told) + 1
        tr = run_trial('ers7', gait(x, f'e{k}'), seconds=5.0,
                       request=as_fast_as_possible('ers7'), seed=1000 * seed + k, fitness=cfg,
                       fitness_odometry=(variant,))
        rep = tr.fitness[variant][0] if tr.fitness[variant] else None
        f = rep.fitness if rep is not None and rep.status == 'ok' else 0.0
        told.append((f, float(truth_speed(tr, i0, i1)[0]), np.array(x)))
        return f

    def rewalk(x: np.ndarray) -> float:
        v = [truth_speed(run_trial('ers7', gait(x, 'rewalk'), seconds=5.0,
                                   request=as_fast_as_possible('ers7'), seed=99000 + s,
                                   fitness=cfg, fitness_odometry=()), i0, i1)[0]
             for s in range(3)]
        return float(np.mean(v))

    opt = make_optimizer('paper', g0, schema.lower, schema.upper, schema.radius, seed=seed,
                         restart_every=4)
    t0 = time.perf_counter()
    run_optimizer(opt, evaluate, evaluations)
    best = max(told, key=lambda r: r[0])
    start, best_true = rewalk(g0), rewalk(best[2])
    return {'variant': variant, 'seed': seed, 'start_speed': start, 'best_speed': best_true,
            'speedup': best_true / start, 'fastest_walked': max(r[1] for r in told) / start,
            'wall_seconds': time.perf_counter() - t0}


def run(evaluations: int = 200, seeds: int = 4, first_seed: int = 0) -> dict[str, Any]:
    first = int(first_seed)
    runs = [_learn(v, s, int(evaluations)) for s in range(first, first + int(seeds))
            for v in VARIANTS]
    mean = {v: float(np.mean([r['speedup'] for r in runs if r['variant'] == v]))
            for v in VARIANTS}
    return {'benchmark': 'learn-fitness', 'evaluations': int(evaluations), 'seeds': int(seeds),
            'first_seed': first,
            'baseline': BASELINE, 'mean_speedup': mean,
            'mean_speedup_ratio_to_baseline': {v: mean[v] / mean[BASELINE] for v in VARIANTS},
            'reach_1_2': {v: sum(r['speedup'] >= 1.2 for r in runs if r['variant'] == v)
                          for v in VARIANTS},
            'runs': runs}


def summary(result: dict[str, Any]) -> str:
    first = result.get('first_seed', 0)
    lines = [f'paper algorithm, {result["evaluations"]} evaluations, seeds {first}..'
             f'{first + result["seeds"] - 1}, best re-walked on 3 seeds / start re-walked']
    for v in VARIANTS:
        per = ', '.join(f'{r["speedup"]:.3f}' for r in result['runs'] if r['variant'] == v)
        lines.append(f'{v:14s} {per}  mean {result["mean_speedup"][v]:.3f} '
                     f'(x{result["mean_speedup_ratio_to_baseline"][v]:.3f} of {BASELINE}), '
                     f'{result["reach_1_2"][v]} reach 1.2x')
    return '\n'.join(lines)
