"""The optimizer registry, and a synchronous run loop.

The contract (asynchronous ask/tell, candidate keys, state round-trip) is documented in
:mod:`aibo_gait_ros.core.evolution.asktell`; the paper's algorithm is
:mod:`aibo_gait_ros.core.evolution.paper`, its peers are the other modules of this package.
Fitness is MAXIMISED everywhere. Every optimizer takes the problem as arrays ``x0, lower, upper,
radius`` (the schema's seed set, bounds and mutation radii) and works in units of ``radius``
where a step size is needed, so genes in mm, s and ratios are treated alike.

``OPTIMIZERS[name]`` is the class; ``make_optimizer(name, x0, lower, upper, radius,
rng=None, seed=None, reevaluation=None, **settings)`` builds one with its settings dataclass;
``optimizer_from_state(state)`` restores any of them; ``run(optimizer, evaluate, budget)`` is the
synchronous loop for tests and benchmarks.

``build_optimizer`` builds one over the gait schema's bounds and radii for the evolution manager.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from aibo_gait_ros.core.errors import (
    ManagerError,
    OptimizerError,
)
from aibo_gait_ros.core.evolution.asktell import (
    BatchOptimizer,
    Optimizer,
    OptimizerResult,
    settings_from_kwargs,
)
from aibo_gait_ros.core.evolution.cmaes import CMAES
from aibo_gait_ros.core.evolution.kohl_stone import KohlStone
from aibo_gait_ros.core.evolution.one_plus_one import OnePlusOne
from aibo_gait_ros.core.evolution.paper import PaperEvolution
from aibo_gait_ros.core.evolution.random_search import RandomSearch
from aibo_gait_ros.core.evolution.reevaluation import ReEvaluating, ReEvaluationSettings
from aibo_gait_ros.core.schema import (
    GaitSchema,
)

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
        return ReEvaluating.from_state(state, optimizer_from_state(state['inner']))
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


#: The settings name of "population size" per optimizer (the (1+1)-ES has none).
_POPULATION_SETTING = {'paper': 'population_size', 'cmaes': 'popsize',
                       'kohl_stone': 'policies_per_iteration', 'random': 'batch_size'}


def build_optimizer(name: str, x0: np.ndarray, schema: GaitSchema, *, seed: int,
                    population_size: int | None = None,
                    options: Mapping[str, Any] | None = None,
                    reevaluation: Mapping[str, Any] | None = None) -> Optimizer:
    """``make_optimizer`` over the schema's bounds and radii; ``population_size`` goes to the
    optimizer's own name for it (ignored by ``one_plus_one``); ``options`` are further settings
    of the optimizer's dataclass."""
    if name not in OPTIMIZERS:
        raise ManagerError(f'unknown optimizer {name!r}; known: {sorted(OPTIMIZERS)}')
    settings = dict(options or {})
    if population_size is not None and name in _POPULATION_SETTING:
        settings.setdefault(_POPULATION_SETTING[name], int(population_size))
    try:
        return make_optimizer(name, schema.clip(x0), schema.lower, schema.upper, schema.radius,
                              seed=int(seed), reevaluation=reevaluation, **settings)
    except (OptimizerError, TypeError) as exc:
        raise ManagerError(f'cannot build optimizer {name!r}: {exc}') from None
