"""Benchmark of the optimizers on the noisy 26-D test function, against random search.

The problem is the one of ``test/core/test_optimizers.py`` and docs/learning.md: 26 genes
whose scales s_i span 2.5 decades (10^-1 ... 10^1.5, mixed units like a gait schema), bounds
±5 s_i, mutation radius 0.5 s_i, seed z = x/s = 1 (f0 = 26); objective pycma's sphere in z with
pycma's multiplicative noise model f·exp(noise·N(0,1)) (as ``cma.ff.noisysphere``, drawn from an
injected Generator), fitness exp(−k·f_noisy/f0) (the shape of eq. 15), maximised. Every optimizer
gets the same budget of evaluations on the same seeds; quality is the TRUE (noise-free) f of the
reported best divided by f0 (lower is better; 1 = no better than the seed), and each optimizer's
median is divided by random search's median measured in the same run (< 1: better than random).
"""
from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from aibo_gait_ros.core.evolution.registry import OPTIMIZERS, make_optimizer
from aibo_gait_ros.core.evolution.registry import run as run_optimizer

DIM = 26
SCALE = 10.0 ** np.linspace(-1.0, 1.5, DIM)
LOWER, UPPER, RADIUS = -5.0 * SCALE, 5.0 * SCALE, 0.5 * SCALE
X0 = 1.0 * SCALE
BASELINE = 'random'

#: name -> (registry name, settings, re-evaluation settings or None)
VARIANTS: dict[str, tuple[str, dict[str, Any], dict[str, Any] | None]] = {
    **{name: (name, {}, None) for name in sorted(OPTIMIZERS)},
    'paper+reevaluation': ('paper', {}, {}),
    'cmaes+noise_handling': ('cmaes', {'noise_handling': True}, None),
    'one_plus_one+reevaluation': ('one_plus_one', {}, {}),
}


def sphere(x: np.ndarray) -> float:
    """Noise-free objective (minimised) in the scaled coordinates z = x/s."""
    z = np.asarray(x) / SCALE
    return float(np.sum(z * z))


F0 = sphere(X0)


def noisy_fitness(seed: int, noise: float, k: float):
    """Maximised fitness exp(−k f_noisy / f0), noise drawn from its own Generator."""
    rng = np.random.default_rng(seed)

    def evaluate(x: np.ndarray) -> float:
        return float(math.exp(-k * sphere(x) * math.exp(noise * rng.standard_normal()) / F0))
    return evaluate


def run(budget: int = 600, seeds: int = 10, noise: float = 0.1, k: float = 50.0,
        variants: str = '') -> dict[str, Any]:
    """Every variant (comma-separated names, '' = all) on seeds 0..seeds-1; the JSON fields."""
    names = [v for v in variants.split(',') if v] if variants else list(VARIANTS)
    if BASELINE not in names:
        names.append(BASELINE)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise ValueError(f'unknown variants {unknown}; known: {sorted(VARIANTS)}')
    out: dict[str, Any] = {}
    for name in names:
        reg, settings, reeval = VARIANTS[name]
        quality, seconds, evaluations = [], [], []
        for seed in range(int(seeds)):
            opt = make_optimizer(reg, X0, LOWER, UPPER, RADIUS, seed=seed, reevaluation=reeval,
                                 **settings)
            t0 = time.perf_counter()
            res = run_optimizer(opt, noisy_fitness(1000 + seed, noise, k), int(budget))
            seconds.append(time.perf_counter() - t0)
            quality.append(sphere(res.x) / F0)
            evaluations.append(int(res.evaluations))
        out[name] = {'true_f_over_f0': quality, 'median': statistics.median(quality),
                     'worst': max(quality), 'best': min(quality),
                     'evaluations': evaluations,
                     'wall_seconds_per_run': statistics.mean(seconds)}
    base = out[BASELINE]['median']
    for r in out.values():
        r['median_relative_to_random'] = r['median'] / base
    return {'benchmark': 'optimizers', 'budget': int(budget), 'seeds': int(seeds),
            'noise': noise, 'k': k, 'dimension': DIM, 'baseline': BASELINE,
            'quality': 'true f(reported best) / f(seed), lower is better',
            'results': out}


def summary(result: dict[str, Any]) -> str:
    """A table: median / worst true f/f0 and the median relative to random search."""
    lines = [f"optimizers on the noisy {result['dimension']}-D sphere, {result['budget']} "
             f"evaluations, seeds 0..{result['seeds'] - 1}, noise {result['noise']}, "
             f"k {result['k']} (true f(best)/f0, lower is better)",
             f"{'optimizer':28s} {'median':>8s} {'worst':>8s} {'vs random':>10s}"]
    for name, r in sorted(result['results'].items(), key=lambda kv: kv[1]['median']):
        lines.append(f"{name:28s} {r['median']:8.3f} {r['worst']:8.3f} "
                     f"{r['median_relative_to_random']:10.3f}")
    return '\n'.join(lines)
