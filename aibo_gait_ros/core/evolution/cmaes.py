"""CMA-ES through pycma, behind the ask/tell contract.

CMA-ES (Hansen & Ostermeier 2001, "Completely derandomized self-adaptation in
evolution strategies", Evol. Comput. 9(2)) through pycma's ``cma.CMAEvolutionStrategy``
ask/tell, with ``bounds`` (pycma's BoundTransform) and ``CMA_stds = radius``. pycma minimises,
so it is told ``-fitness``. Optional uncertainty handling with ``cma.NoiseHandler`` (Hansen,
Niederberger, Guzzella & Koumoutsakos 2009, "A method for handling uncertainty in evolutionary
optimization ...", IEEE TEC 13(1)): its re-evaluations become a second batch per iteration,
so they too run asynchronously on the robots. pycma draws from ``numpy.random``'s global
generator; this wrapper gives it a private sampler (its ``randn`` option) and swaps in its own
legacy state around every pycma call, so runs are reproducible from the injected Generator
and leave the global state untouched.

Its state is data only: the two seeds drawn at the start and the fitnesses of every finished
batch. Restoring rebuilds pycma from the seeds and replays those batches (a few milliseconds a
generation), then checks that the replay arrives at the checkpoint's current batch, so a
checkpoint can neither run code nor silently restore a different strategy.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.asktell import (
    UNIFORM_STD,
    BatchOptimizer,
    jsonable,
)


def _import_cma() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')    # pycma warns when matplotlib is missing
        import cma
    return cma


@dataclass(frozen=True)
class CMAESSettings:
    """Static settings of the CMA-ES peer.

    ``sigma0`` initial step size in units of ``radius`` (default 1/√3: the standard deviation of
    the paper's U(−r, r) mutation); ``popsize`` λ (None: pycma's 4 + 3·ln n, 13 for 26 genes);
    ``noise_handling`` switches ``cma.NoiseHandler`` on; ``noise_evaluations`` its (min, start,
    max) number of evaluations aggregated (median) per solution; ``noise_reevaluations`` how many
    solutions are re-evaluated per iteration to measure the noise (None: pycma's 2 + λ/20);
    ``noise_epsilon`` the relative perturbation of a re-evaluated solution (pycma's default);
    ``max_generations`` stop after that many batches (None: only pycma's own criteria);
    ``cma_options`` further ``cma.CMAOptions``, applied last. By default pycma's absolute
    function-value tolerances (``tolfun``, ``tolfunhist``) are switched off: with eq. (15)'s
    ``exp(...)`` fitness, values of 1e-20 are normal and would stop pycma at once; the budget
    ends a robot run.
    """

    sigma0: float = UNIFORM_STD
    popsize: int | None = None
    noise_handling: bool = False
    noise_evaluations: tuple[int, int, int] = (1, 1, 5)
    noise_reevaluations: float | None = None
    noise_epsilon: float = 1e-7
    max_generations: int | None = None
    cma_options: dict[str, Any] = field(default_factory=dict)


class CMAES(BatchOptimizer):
    """pycma's CMA-ES behind the asynchronous ask/tell contract (maximising)."""

    Settings: ClassVar[type] = CMAESSettings
    name: ClassVar[str] = 'cmaes'
    settings: CMAESSettings

    def _validate_settings(self) -> None:
        s = self.settings
        if not s.sigma0 > 0:
            raise OptimizerError(f'sigma0 must be > 0, got {s.sigma0}')
        if s.popsize is not None and s.popsize < 2:
            raise OptimizerError(f'popsize must be >= 2, got {s.popsize}')
        lo, start, hi = (int(v) for v in s.noise_evaluations)
        if not 1 <= lo <= start <= hi:
            raise OptimizerError(f'noise_evaluations must be (min, start, max) with 1 <= min <= '
                                 f'start <= max, got {s.noise_evaluations}')

    # pycma uses numpy's global generator: give it our own, saved and restored around each call
    def _call_cma(self, fn: Callable[[], Any]) -> Any:
        saved = np.random.get_state()
        np.random.set_state(self._np_state)
        try:
            return fn()
        finally:
            self._np_state = np.random.get_state()
            np.random.set_state(saved)

    def _init_state(self) -> None:
        self._build(int(self.rng.integers(2**32)), int(self.rng.integers(2**32)))

    def _build(self, global_seed: int, sampler_seed: int) -> None:
        """pycma's strategy from its two seeds, before any batch."""
        cma = _import_cma()
        s = self.settings
        self._seeds = (global_seed, sampler_seed)
        self._batches: list[list[float]] = []  # the fitnesses of every finished batch, in order
        self._np_state = np.random.RandomState(global_seed).get_state()
        # pycma's samples come from its 'randn' option: a private RandomState (so a replayed
        # strategy draws the same); its few other draws from numpy's global generator
        # (NoiseHandler, ...) run on self._np_state, swapped in by _call_cma
        sampler = np.random.RandomState(sampler_seed)
        options = {'CMA_stds': list(self.radius), 'bounds': [list(self.lower), list(self.upper)],
                   'randn': sampler.randn,
                   'seed': np.nan, 'verbose': -9, 'verb_log': 0, 'verb_disp': 0,
                   'tolfun': 0, 'tolfunhist': 0}
        if s.popsize is not None:
            options['popsize'] = int(s.popsize)
        options.update(s.cma_options)
        self._es = self._call_cma(lambda: cma.CMAEvolutionStrategy(list(self.x0), s.sigma0, options))
        self._nh = None
        if s.noise_handling:
            lo, start, hi = (int(v) for v in s.noise_evaluations)
            self._nh = cma.NoiseHandler(self._es.N, maxevals=[lo, start, hi],
                                        reevals=s.noise_reevaluations, epsilon=s.noise_epsilon)
        self._phase = 'sample'
        self._X: list[np.ndarray] = []        # the solutions pycma asked, as it returned them
        self._values: list[float] = []         # their pycma values (−fitness, aggregated)
        self._idx: list[int] = []              # indices re-evaluated for the noise measurement
        self._evals = 1                        # evaluations per solution in the current batch

    def _sample_batch(self) -> list[np.ndarray]:
        self._phase = 'sample'
        self._X = [np.asarray(x, dtype=float) for x in self._call_cma(self._es.ask)]
        self._evals = int(self._nh.evaluations) if self._nh is not None else 1
        # each solution is evaluated self._evals times, aggregated by the median (pycma's fmin)
        return [np.clip(x, self.lower, self.upper) for x in self._X for _ in range(self._evals)]

    def _first_batch(self) -> list[np.ndarray]:
        return self._sample_batch()

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        self._batches.append([float(f) for f in fitnesses])
        per = fitnesses.reshape(-1, self._evals)
        if self._phase == 'sample':
            # pycma minimises: tell it −fitness
            self._values = [float(-np.median(row)) for row in per]
            self._call_cma(lambda: self._es.tell(self._X, self._values))
            if self._nh is None:
                return self._sample_batch()
            # NoiseHandler.reeval, split so the re-evaluations are an asynchronous batch
            self._idx = [int(i) for i in self._call_cma(lambda: self._nh.indices(self._values))]
            if not self._idx:
                return self._sample_batch()
            self._phase = 'reevaluate'
            eps = self._nh.epsilon
            batch = []
            for i in self._idx:
                for _ in range(self._evals):
                    x = self._call_cma(lambda: self._es.ask(1, self._X[i], eps)[0]) if eps else self._X[i]
                    batch.append(np.clip(np.asarray(x, dtype=float), self.lower, self.upper))
            return batch
        # phase 'reevaluate': NoiseHandler.update_measure and treat, as in NoiseHandler.__call__
        nh = self._nh
        nh.fit = list(self._values)
        nh.fitre = list(self._values)
        for row, i in zip(per, self._idx):
            nh.fitre[i] = float(-np.median(row))
        nh.idx = np.asarray(self._idx)
        nh.evaluations_just_done = self._evals * len(self._idx)
        self._call_cma(nh.update_measure)
        self._es.sigma *= nh.treat()            # sigma increase when noise is detected
        self.history[-1]['noise_s'] = float(nh.noiseS)
        return self._sample_batch()

    def _stop_reasons(self) -> dict[str, Any]:
        reasons = self._call_cma(lambda: self._es.stop())
        return {str(k): jsonable(v) for k, v in dict(reasons).items()}

    def _extra_state(self) -> dict[str, Any]:
        return {'seeds': list(self._seeds), 'batches': self._batches}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        if 'pycma' in state:
            raise OptimizerError('this checkpoint holds a pickled CMA-ES state (code, not data) '
                                 'and is not loaded; start a new run')
        seeds, batches = state.get('seeds'), state.get('batches')
        if (not isinstance(seeds, list) or len(seeds) != 2
                or not all(isinstance(v, int) and 0 <= v < 2**32 for v in seeds)):
            raise OptimizerError(f'CMA-ES state: seeds must be two integers in [0, 2**32), '
                                 f'got {seeds!r}')
        if not isinstance(batches, list) or not all(
                isinstance(b, list) and b and all(isinstance(f, (int, float)) and math.isfinite(f)
                                                  for f in b) for b in batches):
            raise OptimizerError('CMA-ES state: batches must be lists of finite fitnesses')
        if len(batches) != self.generation:
            raise OptimizerError(f'CMA-ES state: {len(batches)} finished batches recorded for '
                                 f'generation {self.generation}')
        history, self.history = self.history, []
        try:
            self._build(*seeds)
            xs = self._first_batch()
            for b in batches:
                if len(b) != len(xs):
                    raise OptimizerError(f'CMA-ES state: a batch of {len(xs)} solutions has '
                                         f'{len(b)} fitnesses')
                self.history.append({})          # the entry _advance would have made
                xs = self._next_batch(xs, np.array(b, dtype=float))
        finally:
            self.history = history
        want = [c.x for c in self._batch]
        if len(xs) != len(want) or not all(np.array_equal(a, b) for a, b in zip(xs, want)):
            raise OptimizerError('CMA-ES state: replaying its batches does not arrive at the '
                                 "checkpoint's current batch (damaged or edited checkpoint)")
