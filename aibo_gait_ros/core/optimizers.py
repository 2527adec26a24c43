"""Peers of the paper's algorithm behind one ask/tell contract, a re-evaluation wrapper for noisy
fitness, the registry, and a synchronous run loop.

The contract itself (asynchronous ask/tell, candidate keys, state round-trip) is documented in
:mod:`aibo_gait_ros.core.asktell`; the paper's algorithm is :mod:`aibo_gait_ros.core.evolution`.
Fitness is MAXIMISED everywhere. Every optimizer takes the problem as arrays ``x0, lower, upper,
radius`` (the schema's seed set, bounds and mutation radii) and works in units of ``radius``
where a step size is needed, so genes in mm, s and ratios are treated alike.

Peers, each with its source:

- ``cmaes`` — CMA-ES (Hansen & Ostermeier 2001, "Completely derandomized self-adaptation in
  evolution strategies", Evol. Comput. 9(2)) through pycma's ``cma.CMAEvolutionStrategy``
  ask/tell, with ``bounds`` (pycma's BoundTransform) and ``CMA_stds = radius``. pycma minimises,
  so it is told ``-fitness``. Optional uncertainty handling with ``cma.NoiseHandler`` (Hansen,
  Niederberger, Guzzella & Koumoutsakos 2009, "A method for handling uncertainty in evolutionary
  optimization ...", IEEE TEC 13(1)): its re-evaluations become a second batch per iteration,
  so they too run asynchronously on the robots. pycma draws from ``numpy.random``'s global
  generator; this wrapper gives it a private sampler (its ``randn`` option) and swaps in its own
  legacy state around every pycma call, so runs are reproducible from the injected Generator,
  serializable, and leave the global state untouched.
- ``one_plus_one`` — the (1+1)-ES hill climber with the 1/5th success rule (Rechenberg 1973),
  in the exponential form ``σ ← σ·exp((s − p_t)/(d·(1 − p_t)))`` with ``p_t = 1/5`` and
  ``d = 1 + n/2`` (Kern, Müller, Hansen, Büche, Ocenasek & Koumoutsakos 2004, "Learning
  probability distributions in continuous evolutionary algorithms — a comparative review",
  Natural Computing 3; Igel, Suttorp & Hansen 2006, GECCO, without the smoothing of the success
  rate). By default the parent is re-evaluated beside every child and the child compared with
  the median of the parent's evaluations, so that one lucky evaluation cannot freeze the climber.
- ``kohl_stone`` — the policy-gradient method of N. Kohl and P. Stone, "Policy Gradient
  Reinforcement Learning for Fast Quadrupedal Locomotion", ICRA 2004 (section IV): t random
  policies around π, each parameter perturbed by one of {−ε, 0, +ε}; per parameter the average
  score of the policies with +ε, 0, −ε; adjustment A_n = 0 if the 0 group is best, else
  Avg(+ε) − Avg(−ε); A normalised and scaled by η; π ← π + A. Kohl & Stone used t = 15 and
  η = 2 in their raw parameter units; here A is computed and normalised in ε-scaled coordinates
  (ε = epsilon·radius per gene), so the step is η in units of ε, which is meaningful when the
  genes have different units.
- ``random`` — random search (e.g. Bergstra & Bengio 2012, JMLR 13, as the baseline any
  optimizer must beat): uniform in the bounds, or uniform within ``local_scale·radius`` of the
  seed.

Beyond the paper: :class:`ReEvaluating` wraps any optimizer and re-asks the current top-k
individuals (by mean fitness) for re-evaluation after each generation of the inner optimizer;
its reported best is the individual with the highest mean among those evaluated at least
``min_evaluations`` times, never one lucky evaluation.

Registry: ``OPTIMIZERS[name]`` is the class; ``make_optimizer(name, x0, lower, upper, radius,
rng=None, seed=None, reevaluation=None, **settings)`` builds one with its settings dataclass;
``optimizer_from_state(state)`` restores any of them; ``run(optimizer, evaluate, budget)`` is the
synchronous loop for tests and benchmarks.
"""
from __future__ import annotations

import base64
import dataclasses
import math
import pickle
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.asktell import (
    BatchOptimizer, Candidate, CandidateLike, Optimizer, OptimizerResult, _jsonable,
    _settings_from_dict, settings_from_kwargs,
)
from aibo_gait_ros.core.errors import CandidateError, OptimizerError
from aibo_gait_ros.core.evolution import PaperEvolution, PaperSettings

__all__ = [
    'CMAESSettings', 'CMAES', 'OnePlusOneSettings', 'OnePlusOne', 'KohlStoneSettings',
    'KohlStone', 'RandomSearchSettings', 'RandomSearch', 'ReEvaluationSettings', 'ReEvaluating',
    'OPTIMIZERS', 'make_optimizer', 'optimizer_from_state', 'run',
    'PaperEvolution', 'PaperSettings',
]

_UNIFORM_STD = 1.0 / math.sqrt(3.0)
_TINY = 5e-324                         # smallest positive float: the log of an underflowed fitness   # std of U(-1, 1): the paper's mutation, in units of radius


def _import_cma() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')    # pycma warns when matplotlib is missing
        import cma
    return cma


# --------------------------------------------------------------------------------------- CMA-ES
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

    sigma0: float = _UNIFORM_STD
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
        cma = _import_cma()
        s = self.settings
        self._np_state = np.random.RandomState(int(self.rng.integers(2**32))).get_state()
        # pycma's samples come from its 'randn' option: a private RandomState, pickled with the
        # strategy (so a restored strategy continues it); its few other draws from numpy's global
        # generator (NoiseHandler, ...) run on self._np_state, swapped in by _call_cma
        sampler = np.random.RandomState(int(self.rng.integers(2**32)))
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
        return {str(k): _jsonable(v) for k, v in dict(reasons).items()}

    def _extra_state(self) -> dict[str, Any]:
        # pycma's state is a large object graph: kept as a base64 pickle (JSON-compatible, not
        # human-readable; load only checkpoints you wrote yourself)
        blob = pickle.dumps({'es': self._es, 'nh': self._nh, 'phase': self._phase, 'X': self._X,
                             'values': self._values, 'idx': self._idx, 'evals': self._evals})
        return {'pycma': base64.b64encode(blob).decode('ascii'),
                'np_random': _jsonable(self._np_state)}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        _import_cma()
        data = pickle.loads(base64.b64decode(state['pycma']))
        self._es, self._nh = data['es'], data['nh']
        self._phase, self._X, self._values = data['phase'], data['X'], data['values']
        self._idx, self._evals = data['idx'], data['evals']
        name, keys, pos, has_gauss, cached = state['np_random']
        self._np_state = (str(name), np.array(keys, dtype=np.uint32), int(pos), int(has_gauss),
                          float(cached))


# ------------------------------------------------------------------------------------- (1+1)-ES
@dataclass(frozen=True)
class OnePlusOneSettings:
    """Static settings of the (1+1)-ES.

    ``sigma0`` initial step size in units of ``radius`` (1/√3, as for CMA-ES); ``target_success``
    p_t = 1/5; ``damping`` d (None: 1 + n/2); ``min_sigma`` floor of σ; ``reevaluate_parent``
    evaluates the parent again beside every child and compares the child with the parent's mean;
    ``max_generations`` as elsewhere. With ``reevaluate_parent`` the parent is walked again
    beside every child and the child is compared with the median of the parent's evaluations
    (its last 20), so that one lucky evaluation of the parent cannot freeze the climber
    (resampling, see H.-G. Beyer, "Evolutionary algorithms in noisy environments", CMAME 186,
    2000). The median, not the mean: a single child value is compared with it, and for a skewed
    noise (eq. 15's exp() of a noisy error) a single value falls below the mean more often than
    not, which froze the climber in tests; comparing with the fresh value alone made it
    random-walk away when the noise is as large as a step's effect. It costs two evaluations per step and gives two robots work at once.
    """

    sigma0: float = _UNIFORM_STD
    target_success: float = 0.2
    damping: float | None = None
    min_sigma: float = 1e-8
    reevaluate_parent: bool = True
    max_generations: int | None = None


class OnePlusOne(BatchOptimizer):
    """(1+1)-ES with the 1/5th success rule: one child per batch (plus the parent, optionally)."""

    Settings: ClassVar[type] = OnePlusOneSettings
    name: ClassVar[str] = 'one_plus_one'
    settings: OnePlusOneSettings

    def _validate_settings(self) -> None:
        s = self.settings
        if not (s.sigma0 > 0 and 0 < s.target_success < 1 and s.min_sigma >= 0):
            raise OptimizerError(f'invalid (1+1)-ES settings: {s}')
        if s.damping is not None and not s.damping > 0:
            raise OptimizerError(f'damping must be > 0, got {s.damping}')

    def _init_state(self) -> None:
        self._parent = self.x0.copy()
        self._parent_evals: list[float] = []    # the parent's evaluations (the last 20)
        self._sigma = float(self.settings.sigma0)

    def _damping(self) -> float:
        return self.settings.damping if self.settings.damping is not None else 1.0 + self.x0.size / 2.0

    def _child(self) -> np.ndarray:
        step = self._sigma * self.radius * self.rng.standard_normal(self.x0.size)
        return np.clip(self._parent + step, self.lower, self.upper)

    def _first_batch(self) -> list[np.ndarray]:
        return [self._parent.copy()]          # the parent's fitness is needed first

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        s = self.settings
        if not self._parent_evals:             # the seed's first evaluation
            self._parent_evals = [float(fitnesses[0])]
        else:
            child_f = float(fitnesses[0])
            if s.reevaluate_parent:            # the parent's re-evaluation sits in slot 1
                self._parent_evals = (self._parent_evals + [float(fitnesses[1])])[-20:]
            parent_f = float(np.median(self._parent_evals))
            success = child_f >= parent_f
            if success:
                self._parent = np.array(xs[0])
                self._parent_evals = [child_f]
            # 1/5th success rule: σ ← σ·exp((s − p_t) / (d·(1 − p_t)))
            p = s.target_success
            self._sigma *= math.exp((float(success) - p) / (self._damping() * (1.0 - p)))
            self._sigma = max(self._sigma, s.min_sigma)
            self.history[-1].update({'sigma': self._sigma, 'success': bool(success)})
        batch = [self._child()]
        if s.reevaluate_parent:
            batch.append(self._parent.copy())
        return batch

    def _extra_state(self) -> dict[str, Any]:
        return {'parent': self._parent, 'parent_evals': self._parent_evals, 'sigma': self._sigma}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self._parent = np.array(state['parent'], dtype=float)
        self._parent_evals = [float(f) for f in state['parent_evals']]
        self._sigma = float(state['sigma'])


# --------------------------------------------------------------------------------- Kohl & Stone
@dataclass(frozen=True)
class KohlStoneSettings:
    """Static settings of Kohl & Stone's policy gradient (ICRA 2004).

    ``policies_per_iteration`` t (their 15); ``epsilon`` the perturbation ε per gene in units of
    ``radius``; ``eta`` the step η (their 2), here in units of ε; ``max_generations`` as elsewhere.
    """

    policies_per_iteration: int = 15
    epsilon: float = 1.0
    eta: float = 2.0
    max_generations: int | None = None


class KohlStone(BatchOptimizer):
    """Kohl & Stone's finite-difference policy gradient with {−ε, 0, +ε} perturbations."""

    Settings: ClassVar[type] = KohlStoneSettings
    name: ClassVar[str] = 'kohl_stone'
    settings: KohlStoneSettings

    def _validate_settings(self) -> None:
        s = self.settings
        if s.policies_per_iteration < 2 or not s.epsilon > 0 or not s.eta > 0:
            raise OptimizerError(f'invalid Kohl & Stone settings: {s}')

    def _init_state(self) -> None:
        self._pi = self.x0.copy()
        self._signs = np.zeros((0, self.x0.size), dtype=int)

    def _eps(self) -> np.ndarray:
        return self.settings.epsilon * self.radius

    def _perturbations(self) -> list[np.ndarray]:
        # "generate t random policies R_1..R_t near π, R_i = {θ_1 + Δ_1, ..., θ_N + Δ_N}, each Δ_j
        # chosen randomly from {+ε_j, 0, −ε_j}"
        t = self.settings.policies_per_iteration
        self._signs = self.rng.integers(-1, 2, size=(t, self.x0.size))
        return [np.clip(self._pi + sign * self._eps(), self.lower, self.upper) for sign in self._signs]

    def _first_batch(self) -> list[np.ndarray]:
        return self._perturbations()

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        adjustment = np.zeros(self.x0.size)
        for n in range(self.x0.size):
            plus = fitnesses[self._signs[:, n] == 1]
            zero = fitnesses[self._signs[:, n] == 0]
            minus = fitnesses[self._signs[:, n] == -1]
            if plus.size == 0 or minus.size == 0:
                continue                      # no estimate for this parameter in this iteration
            avg_plus, avg_minus = plus.mean(), minus.mean()
            # "if Avg_{0,n} > Avg_{+ε,n} and Avg_{0,n} > Avg_{−ε,n}: A_n = 0, else A_n = Avg+ − Avg−"
            if zero.size and zero.mean() > avg_plus and zero.mean() > avg_minus:
                continue
            adjustment[n] = avg_plus - avg_minus
        norm = float(np.linalg.norm(adjustment))
        if norm > 0:
            # "A ← A / |A| · η; π ← π + A", in ε-scaled coordinates
            self._pi = np.clip(self._pi + self._eps() * adjustment / norm * self.settings.eta,
                               self.lower, self.upper)
        self.history[-1]['step_norm'] = self.settings.eta if norm > 0 else 0.0
        return self._perturbations()

    def policy(self) -> np.ndarray:
        """The current policy π (never evaluated as such)."""
        return self._pi.copy()

    def _extra_state(self) -> dict[str, Any]:
        return {'pi': self._pi, 'signs': self._signs}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self._pi = np.array(state['pi'], dtype=float)
        self._signs = np.array(state['signs'], dtype=int).reshape(-1, self.x0.size)


# -------------------------------------------------------------------------------- random search
@dataclass(frozen=True)
class RandomSearchSettings:
    """Static settings of random search.

    ``batch_size`` candidates per batch (for several robots at once); ``scope`` 'bounds' (uniform
    in the bounds) or 'local' (uniform within ``local_scale·radius`` of the seed, clipped);
    ``include_seed`` evaluates the seed first; ``max_generations`` as elsewhere.
    """

    batch_size: int = 15
    scope: str = 'local'
    local_scale: float = 1.0
    include_seed: bool = True
    max_generations: int | None = None


class RandomSearch(BatchOptimizer):
    """Independent uniform samples: the baseline."""

    Settings: ClassVar[type] = RandomSearchSettings
    name: ClassVar[str] = 'random'
    settings: RandomSearchSettings

    def _validate_settings(self) -> None:
        s = self.settings
        if s.batch_size < 1 or s.scope not in ('bounds', 'local') or not s.local_scale > 0:
            raise OptimizerError(f'invalid random search settings: {s}')

    def _sample(self) -> np.ndarray:
        if self.settings.scope == 'bounds':
            return self.rng.uniform(self.lower, self.upper)
        r = self.settings.local_scale * self.radius
        return np.clip(self.x0 + self.rng.uniform(-r, r), self.lower, self.upper)

    def _first_batch(self) -> list[np.ndarray]:
        n = self.settings.batch_size
        batch = [self.x0.copy()] if self.settings.include_seed else []
        return batch + [self._sample() for _ in range(n - len(batch))] if n > len(batch) else batch

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        return [self._sample() for _ in range(self.settings.batch_size)]


# ----------------------------------------------------------------------------- re-evaluation
@dataclass(frozen=True)
class ReEvaluationSettings:
    """Static settings of the re-evaluation wrapper.

    After each generation of the inner optimizer, the ``top_k`` individuals with the highest mean
    fitness that have fewer than ``max_evaluations`` evaluations are asked again (once each). The
    reported best is the highest mean among individuals with at least ``min_evaluations``
    evaluations (before any has that many: the highest mean among those with the most).
    Re-evaluations are scheduled only while they are below ``max_share`` of all evaluations, so
    an inner optimizer with small batches ((1+1)-ES) is not starved. ``average`` is
    'geometric' (default: the exponential of the mean log-fitness; needs fitness >= 0, a 0 from
    underflow counts as the smallest positive float) or 'arithmetic' (the plain mean, for
    fitness of any sign). For eq. (15), f = exp(φ − βw − γv), the geometric mean is the fitness
    of the mean error and vibration, while the arithmetic mean of a convex exp() is pulled up by
    single lucky evaluations (measured in docs/NOTES-evolution.md).
    """

    top_k: int = 3
    min_evaluations: int = 3
    max_evaluations: int = 10
    max_share: float = 0.25
    average: str = 'geometric'


@dataclass
class _Stats:
    """Per-individual record: genes, origin, sum of fitness and of log-fitness, count."""

    x: list[float]
    generation: int
    index: int
    total: float
    count: int
    log_total: float = 0.0

    def add(self, f: float) -> None:
        self.total += f
        self.log_total += math.log(max(f, _TINY))
        self.count += 1

    def mean(self, average: str) -> float:
        if average == 'geometric':
            return math.exp(self.log_total / self.count)
        return self.total / self.count


class ReEvaluating:
    """Wraps an optimizer: re-evaluates its best individuals, reports the best mean.

    The same asynchronous contract as :class:`~aibo_gait_ros.core.asktell.BatchOptimizer`.
    ``ask_candidates()`` hands out pending re-evaluations first, then the inner optimizer's
    members. A re-evaluation request carries the individual's key with ``repeat`` = the number of
    evaluations it already has; the inner optimizer only ever sees first evaluations.
    """

    name: ClassVar[str] = 'reevaluating'
    Settings: ClassVar[type] = ReEvaluationSettings

    def __init__(self, inner: BatchOptimizer, settings: ReEvaluationSettings | None = None) -> None:
        self.inner = inner
        self.settings = ReEvaluationSettings() if settings is None else settings
        s = self.settings
        if not (s.top_k >= 1 and 1 <= s.min_evaluations <= s.max_evaluations
                and 0 < s.max_share < 1 and s.average in ('arithmetic', 'geometric')):
            raise OptimizerError(f'invalid re-evaluation settings: {s}')
        self.reevaluations = 0
        self._stats: dict[str, _Stats] = {}
        self._pending: dict[str, Candidate] = {}
        self._handed: set[str] = set()

    # the inner optimizer's identity
    @property
    def generation(self) -> int:
        return self.inner.generation

    @property
    def evaluations(self) -> int:
        return self.inner.evaluations + self.reevaluations

    def ask_candidates(self, limit: int | None = None) -> list[Candidate]:
        """Pending re-evaluations first, then the inner optimizer's free members."""
        out = [c for k, c in self._pending.items() if k not in self._handed]
        if limit is not None:
            out = out[:max(0, int(limit))]
        self._handed.update(c.key for c in out)
        rest = None if limit is None else max(0, int(limit) - len(out))
        if rest is None or rest > 0:
            out += self.inner.ask_candidates(rest)
        return out

    def ask(self, limit: int | None = None) -> list[np.ndarray]:
        """Like :meth:`ask_candidates`, as plain read-only arrays."""
        return [c.x for c in self.ask_candidates(limit)]

    def _lookup_reevaluation(self, cand: CandidateLike, taken: set[str]) -> Candidate | None:
        if isinstance(cand, (Candidate, str)):
            key = cand.key if isinstance(cand, Candidate) else cand
            c = self._pending.get(key)
            if c is not None and key in taken:
                raise CandidateError(f'candidate {key} appears twice in one tell')
            return c
        x = np.asarray(cand, dtype=float).reshape(-1)
        for k, c in self._pending.items():
            if k not in taken and c.x.shape == x.shape and np.array_equal(c.x, x):
                return c
        return None

    def tell(self, candidates: Sequence[CandidateLike], fitnesses: Sequence[float]) -> None:
        """Record fitnesses of inner members and of re-evaluations, in any mix and order."""
        values = [float(f) for f in np.asarray(fitnesses, dtype=float).reshape(-1)]
        if isinstance(candidates, (Candidate, str)) or len(values) != len(candidates):
            raise CandidateError('tell() takes a sequence of candidates and as many fitnesses')
        inner_taken: set[int] = set()
        re_taken: set[str] = set()
        inner_members: list[tuple[Candidate, float]] = []
        re_members: list[tuple[Candidate, float]] = []
        for cand, f in zip(candidates, values):     # resolve everything before changing anything
            if not np.isfinite(f):
                raise OptimizerError(f'fitness must be finite, got {f}')
            is_reeval = isinstance(cand, Candidate) and cand.repeat > 0
            member: Candidate | None = None
            if not is_reeval:
                try:
                    member = self.inner._lookup_excluding(cand, inner_taken)
                except CandidateError:
                    member = None
            if member is not None:
                inner_taken.add(member.index)
                inner_members.append((member, f))
                continue
            member = self._lookup_reevaluation(cand, re_taken)
            if member is None:
                raise CandidateError(f'{getattr(cand, "key", "candidate")} is neither an untold '
                                     f'member of generation {self.generation} nor a pending '
                                     f're-evaluation')
            re_taken.add(member.key)
            re_members.append((member, f))
        if self.inner.requires_nonnegative_fitness and any(f < 0 for f in values):
            raise OptimizerError(f'{self.inner.name} needs fitness >= 0')
        if self.settings.average == 'geometric' and any(f < 0 for f in values):
            raise OptimizerError("the geometric average needs fitness >= 0; use average='arithmetic'")
        for c, f in re_members:
            st = self._stats[c.key]
            st.add(f)
            self.reevaluations += 1
            del self._pending[c.key]
            self._handed.discard(c.key)
        if inner_members:
            for c, f in inner_members:
                self._stats[c.key] = _Stats([float(v) for v in c.x], c.generation, c.index, 0.0, 0)
                self._stats[c.key].add(f)
            before = self.inner.generation
            self.inner.tell([c for c, _ in inner_members], [f for _, f in inner_members])
            if self.inner.generation != before:
                self._schedule()

    def _schedule(self) -> None:
        """Re-ask the top-k individuals by mean that may still be re-evaluated."""
        s = self.settings
        eligible = [(st.mean(s.average), k) for k, st in self._stats.items()
                    if st.count < s.max_evaluations and k not in self._pending]
        eligible.sort(key=lambda item: -item[0])
        for _, key in eligible[:s.top_k]:
            # keep re-evaluations (done and pending) below max_share of all evaluations
            if self.reevaluations + len(self._pending) + 1 > s.max_share * (self.evaluations + 1):
                break
            st = self._stats[key]
            x = np.array(st.x)
            x.flags.writeable = False
            self._pending[key] = Candidate(key, x, st.generation, st.index, st.count)

    def release(self, candidates: Sequence[CandidateLike] | None = None) -> None:
        """Return handed-out re-evaluations and inner members to their pools."""
        if candidates is None:
            self._handed.clear()
            self.inner.release()
            return
        for cand in candidates:
            c = self._lookup_reevaluation(cand, set())
            if c is not None and (not isinstance(cand, np.ndarray) or c.key in self._handed):
                self._handed.discard(c.key)
            else:
                self.inner.release([cand])

    def outstanding(self) -> list[Candidate]:
        """Handed-out requests not told yet (re-evaluations and inner members)."""
        return [self._pending[k] for k in sorted(self._handed)] + self.inner.outstanding()

    def stop(self) -> dict[str, Any]:
        """The inner optimizer's termination reasons."""
        return self.inner.stop()

    def current_batch(self) -> list[Candidate]:
        """The inner optimizer's current batch (re-evaluations not included)."""
        return self.inner.current_batch()

    def batch_fitnesses(self) -> dict[str, float]:
        """Fitness told so far for the inner optimizer's current batch, by key."""
        return self.inner.batch_fitnesses()

    def pending_reevaluations(self) -> list[Candidate]:
        """Re-evaluation requests not told yet (handed out or not)."""
        return list(self._pending.values())

    def result(self) -> OptimizerResult:
        """The highest mean among individuals with >= min_evaluations evaluations."""
        if not self._stats:
            return OptimizerResult(self.inner.x0.copy(), -np.inf, 0, '', self.evaluations,
                                   self.generation)
        most = max(st.count for st in self._stats.values())
        needed = min(self.settings.min_evaluations, most)
        average = self.settings.average
        key, st = max(((k, st) for k, st in self._stats.items() if st.count >= needed),
                      key=lambda item: item[1].mean(average))
        return OptimizerResult(np.array(st.x), st.mean(average), st.count, key, self.evaluations,
                               self.generation)

    def state_dict(self) -> dict[str, Any]:
        """JSON-compatible state, the inner optimizer's included."""
        return _jsonable({
            'optimizer': self.name,
            'settings': dataclasses.asdict(self.settings),
            'inner': self.inner.state_dict(),
            'reevaluations': self.reevaluations,
            'stats': {k: dataclasses.asdict(st) for k, st in self._stats.items()},
            'pending': [{'key': c.key, 'repeat': c.repeat} for c in self._pending.values()],
            'handed': sorted(self._handed),
        })

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> 'ReEvaluating':
        """A wrapper that continues exactly where ``state_dict()`` was taken."""
        if state.get('optimizer') != cls.name:
            raise OptimizerError(f'state of {state.get("optimizer")!r} given to {cls.__name__}')
        inner = optimizer_from_state(state['inner'])
        if not isinstance(inner, BatchOptimizer):
            raise OptimizerError('a re-evaluation wrapper cannot wrap another wrapper')
        self = cls(inner, _settings_from_dict(ReEvaluationSettings, state['settings']))
        self.reevaluations = int(state['reevaluations'])
        self._stats = {k: _Stats([float(v) for v in st['x']], int(st['generation']),
                                 int(st['index']), float(st['total']), int(st['count']),
                                 float(st['log_total']))
                       for k, st in state['stats'].items()}
        for p in state['pending']:
            st = self._stats[p['key']]
            x = np.array(st.x)
            x.flags.writeable = False
            self._pending[p['key']] = Candidate(p['key'], x, st.generation, st.index, int(p['repeat']))
        self._handed = set(state['handed'])
        return self


# ------------------------------------------------------------------------------------ registry
OPTIMIZERS: dict[str, type[BatchOptimizer]] = {
    'paper': PaperEvolution,
    'cmaes': CMAES,
    'one_plus_one': OnePlusOne,
    'kohl_stone': KohlStone,
    'random': RandomSearch,
}


def make_optimizer(name: str, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   radius: np.ndarray, rng: np.random.Generator | None = None, *,
                   seed: int | None = None,
                   reevaluation: ReEvaluationSettings | Mapping[str, Any] | None = None,
                   **settings: Any) -> BatchOptimizer | ReEvaluating:
    """Build optimizer ``name`` with its settings dataclass filled from ``settings``.

    Randomness: ``rng`` or, without it, ``numpy.random.default_rng(seed)``. ``reevaluation``
    (settings or a dict of them) wraps the optimizer in :class:`ReEvaluating`.
    """
    if name not in OPTIMIZERS:
        raise OptimizerError(f'unknown optimizer {name!r}; known: {sorted(OPTIMIZERS)}')
    if rng is not None and seed is not None:
        raise OptimizerError('give rng or seed, not both')
    generator = rng if rng is not None else np.random.default_rng(seed)
    cls = OPTIMIZERS[name]
    optimizer = cls(x0, lower, upper, radius, generator, settings_from_kwargs(cls.Settings, settings))
    if reevaluation is None:
        return optimizer
    if not isinstance(reevaluation, ReEvaluationSettings):
        reevaluation = settings_from_kwargs(ReEvaluationSettings, reevaluation)
    return ReEvaluating(optimizer, reevaluation)


def optimizer_from_state(state: Mapping[str, Any]) -> BatchOptimizer | ReEvaluating:
    """Restore any registered optimizer (or a re-evaluation wrapper) from ``state_dict()``."""
    name = state.get('optimizer')
    if name == ReEvaluating.name:
        return ReEvaluating.from_state(state)
    if name not in OPTIMIZERS:
        raise OptimizerError(f'unknown optimizer {name!r} in state')
    return OPTIMIZERS[name].from_state(state)


def run(optimizer: Optimizer, evaluate: Callable[[np.ndarray], float], budget: int) -> OptimizerResult:
    """Synchronous loop: ask, evaluate, tell, until ``budget`` evaluations or ``stop()``.

    Written against the contract only; asks at most the remaining budget, so exactly ``budget``
    evaluations are made unless the optimizer stops earlier.
    """
    if budget < 0:
        raise OptimizerError(f'budget must be >= 0, got {budget}')
    done = 0
    while done < budget and not optimizer.stop():
        candidates = optimizer.ask_candidates(budget - done)
        if not candidates:
            raise OptimizerError('optimizer has nothing to ask although every asked candidate '
                                 'was told')
        optimizer.tell(candidates, [float(evaluate(np.array(c.x))) for c in candidates])
        done += len(candidates)
    return optimizer.result()
