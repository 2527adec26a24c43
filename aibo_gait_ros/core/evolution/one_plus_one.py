"""The (1+1)-ES hill climber with the 1/5th success rule.

The (1+1)-ES hill climber with the 1/5th success rule (Rechenberg 1973),
in the exponential form ``σ ← σ·exp((s − p_t)/(d·(1 − p_t)))`` with ``p_t = 1/5`` and
``d = 1 + n/2`` (Kern, Müller, Hansen, Büche, Ocenasek & Koumoutsakos 2004, "Learning
probability distributions in continuous evolutionary algorithms — a comparative review",
Natural Computing 3; Igel, Suttorp & Hansen 2006, GECCO, without the smoothing of the success
rate). By default the parent is re-evaluated beside every child and the child compared with
the median of the parent's evaluations, so that one lucky evaluation cannot freeze the climber.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.asktell import (
    UNIFORM_STD,
    BatchOptimizer,
)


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

    sigma0: float = UNIFORM_STD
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
