"""Random search: the baseline every optimizer must beat.

Random search (e.g. Bergstra & Bengio 2012, JMLR 13, as the baseline any
optimizer must beat): uniform in the bounds, or uniform within ``local_scale·radius`` of the
seed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.asktell import (
    BatchOptimizer,
)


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
