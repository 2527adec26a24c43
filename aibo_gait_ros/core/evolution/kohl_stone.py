"""Kohl & Stone's policy gradient (ICRA 2004), behind the ask/tell contract.

The policy-gradient method of N. Kohl and P. Stone, "Policy Gradient
Reinforcement Learning for Fast Quadrupedal Locomotion", ICRA 2004 (section IV): t random
policies around π, each parameter perturbed by one of {−ε, 0, +ε}; per parameter the average
score of the policies with +ε, 0, −ε; adjustment A_n = 0 if the 0 group is best, else
Avg(+ε) − Avg(−ε); A normalised and scaled by η; π ← π + A. Kohl & Stone used t = 15 and
η = 2 in their raw parameter units; here A is computed and normalised in ε-scaled coordinates
(ε = epsilon·radius per gene), so the step is η in units of ε, which is meaningful when the
genes have different units.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.asktell import (
    BatchOptimizer,
)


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
