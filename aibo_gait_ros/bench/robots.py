"""Benchmark of several simulated robots under one evolution manager: evaluations per minute.

Runs ``aibo-gait learn --robots 2`` and ``--robots 1`` (the baseline) alternately in the same
invocation, the same seed, the same budget, and compares the evaluations told per wall
minute of the learning part (``bench graph``'s timing: from the first report to the last).
On a machine with a core per robot graph the ratio approaches 2.
"""
from __future__ import annotations

import os
from typing import Any

from aibo_gait_ros.bench.graph import median, run_learn


def run(evaluations: int = 12, seed: int = 0, repeats: int = 1, robots: int = 2
        ) -> dict[str, Any]:
    """``repeats`` × (``robots`` robots, then one robot), ``evaluations`` each."""
    many: list[dict[str, Any]] = []
    one: list[dict[str, Any]] = []
    for _ in range(repeats):
        many.append(run_learn(evaluations=evaluations, seed=seed,
                              extra_args=('--robots', str(robots))))
        one.append(run_learn(evaluations=evaluations, seed=seed, extra_args=('--robots', '1')))
    rate = median([r['evaluations_per_minute'] for r in many])
    base = median([r['evaluations_per_minute'] for r in one])
    return {
        'benchmark': 'robots',
        'robots': robots,
        'evaluations': evaluations,
        'repeats': repeats,
        'cpu_count': os.cpu_count(),
        'evaluations_per_minute': rate,
        'baseline': 'aibo-gait learn --robots 1, alternated with it',
        'baseline_evaluations_per_minute': base,
        'ratio': rate / base,
        'cpu_share_total': median([r['cpu_share_total'] for r in many]),
        'baseline_cpu_share_total': median([r['cpu_share_total'] for r in one]),
        'runs': many,
        'baseline_runs': one,
    }


def summary(result: dict[str, Any]) -> str:
    return (f"robots ({result['evaluations']} evaluations, {result['repeats']} run(s) each, "
            f"{result['cpu_count']} CPUs): --robots {result['robots']} "
            f"{result['evaluations_per_minute']:.1f} evaluations/min "
            f"({100 * result['cpu_share_total']:.0f} % of a core), --robots 1 "
            f"{result['baseline_evaluations_per_minute']:.1f}/min "
            f"({100 * result['baseline_cpu_share_total']:.0f} %): x{result['ratio']:.2f}")
