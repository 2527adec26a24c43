"""The paper's evolutionary algorithm (Röfer, RoboCup 2004, section 3), as docs/design.md restates it.

- A population of 15, created from one hand-tuned parameter set by mutation (eq. 9).
- Fitness-proportional selection: an individual's share of the population's total fitness is the
  probability of drawing it; each child has two parents a, b drawn independently.
- Crossover alternates by generation: interpolation (eq. 10), then extrapolation (eq. 11), ...
  One α ~ U(0, 1) per child, shared by all genes (the equations carry no gene index on α, β).
- If more than 50 % of the new population are copies of one individual (a child whose two
  parents are the same individual is a copy of it), every second new individual (indices 1, 3,
  5, ... of the whole new population) is mutated (eq. 9).
- Genes are clipped into their schema bounds after crossover and mutation.

Fitness is maximised and must be >= 0 (eq. 15 gives exp(...) > 0). Should every member's
fitness be 0 (underflow), selection falls back to uniform, and crossover weights to equal.

The optimizer, :class:`PaperEvolution`, follows the ask/tell contract of
:mod:`aibo_gait_ros.core.evolution.asktell` (asynchronous: any subset, any order; a generation advances
when all 15 members are told). Peers and the registry are in :mod:`aibo_gait_ros.core.evolution.registry`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.asktell import BatchOptimizer

__all__ = [
    'mutate', 'interpolate', 'extrapolate', 'interpolation_weight', 'select_parents',
    'Offspring', 'breed', 'PaperSettings', 'PaperEvolution', 'INTERPOLATE', 'EXTRAPOLATE',
]

INTERPOLATE = 'interpolate'
EXTRAPOLATE = 'extrapolate'


def _check_fitness(fa: float, fb: float) -> None:
    if not (np.isfinite(fa) and np.isfinite(fb)) or fa < 0 or fb < 0:
        raise OptimizerError(f'fitness must be finite and >= 0, got {fa}, {fb}')


def mutate(genes: np.ndarray, radii: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Eq. (9): ``g_i_new = g_i_old + U(-r_i, r_i)``, one independent draw per gene."""
    genes = np.asarray(genes, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), genes.shape)
    # eq. (9): add a uniform random value within the gene's mutation radius
    return genes + rng.uniform(-radii, radii)


def interpolation_weight(alpha: float, fa: float, fb: float) -> float:
    """The β of eq. (10): ``α·f_a / (α·f_a + (1−α)·f_b)`` (α itself if both terms are 0)."""
    _check_fitness(fa, fb)
    denominator = alpha * fa + (1.0 - alpha) * fb
    if denominator <= 0.0:
        return float(alpha)      # no fitness information: weigh the parents equally
    return float(alpha * fa / denominator)


def interpolate(ga: np.ndarray, gb: np.ndarray, fa: float, fb: float,
                rng: np.random.Generator) -> np.ndarray:
    """Eq. (10): a child on the segment between parents a and b, biased toward the fitter one.

    With equal fitnesses β = α, so the child is uniform on the segment; when f_a dominates,
    β → 1 and the child lies near a.
    """
    ga = np.asarray(ga, dtype=float)
    gb = np.asarray(gb, dtype=float)
    alpha = rng.random()                          # α = random(0...1), one draw per child
    beta = interpolation_weight(alpha, fa, fb)    # eq. (10): β = α f_a / (α f_a + (1−α) f_b)
    return beta * ga + (1.0 - beta) * gb          # eq. (10): g_i = β g^a_i + (1−β) g^b_i


def extrapolate(ga: np.ndarray, gb: np.ndarray, fa: float, fb: float,
                rng: np.random.Generator) -> np.ndarray:
    """Eq. (11): a child outside the segment a–b, beyond the parent that the fitness favours.

    Sign note (docs/design.md). The text extracted from the paper's PDF prints the differences as
    ``g^b + (1−β)(g^a − g^b)`` and ``g^a + (β−1)(g^b − g^a)``, which would put the child *between*
    the parents, i.e. make this a second interpolation. The paper's words fix the reading used
    here: "the extrapolating step shall find a solution that is outside" and "the amount and
    direction of the extrapolation is again biased by the fitness". So the differences point away
    from the other parent: for β < 1 the child lies beyond b by (1−β)·|a−b|, for β ≥ 1 beyond a by
    (β−1)·|a−b|. With equal fitnesses β = 2α ~ U(0, 2): the child is equally likely beyond either
    parent, at a distance uniform in [0, |a−b|]; when f_a dominates, β → 2 and the child lies near
    ``2·a − b``, one parent distance beyond the fitter parent.
    """
    ga = np.asarray(ga, dtype=float)
    gb = np.asarray(gb, dtype=float)
    alpha = rng.random()                                # α = random(0...1), one draw per child
    beta = 2.0 * interpolation_weight(alpha, fa, fb)    # eq. (11): β = 2α f_a / (α f_a + (1−α) f_b)
    if beta < 1.0:
        return gb + (1.0 - beta) * (gb - ga)            # eq. (11), β < 1: beyond b (sign: see above)
    return ga + (beta - 1.0) * (ga - gb)                # eq. (11), β ≥ 1: beyond a (sign: see above)


def select_parents(fitnesses: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
    """Two parents drawn independently, each with probability f_i / Σf (uniform if Σf = 0)."""
    f = np.asarray(fitnesses, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise OptimizerError('fitnesses must be a non-empty 1-D array of finite values >= 0')
    total = f.sum()
    # section 3: "the ratio of an individual fitness to the overall fitness of the whole
    # population is interpreted as the probability that [it] is the best one"
    p = f / total if total > 0 else np.full(f.size, 1.0 / f.size)
    a, b = rng.choice(f.size, size=2, replace=True, p=p)
    return int(a), int(b)


@dataclass(frozen=True)
class Offspring:
    """A new population and how it was made.

    ``genes`` (n, d); ``parents`` (n, 2) indices into the old population; ``copies`` the number
    of children that are copies of ``most_copied`` (-1 if there are none); ``mutated`` (n,) which
    children the copy rule mutated; ``mode`` the crossover used.
    """

    genes: np.ndarray
    parents: np.ndarray
    most_copied: int
    copies: int
    mutated: np.ndarray
    mode: str


def breed(population: np.ndarray, fitnesses: np.ndarray, mode: str, radius: np.ndarray,
          lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator, *,
          size: int | None = None, copy_threshold: float = 0.5) -> Offspring:
    """One generation step of section 3: select, cross (eq. 10 or 11), the copy rule, bounds."""
    population = np.asarray(population, dtype=float)
    fitnesses = np.asarray(fitnesses, dtype=float)
    if mode not in (INTERPOLATE, EXTRAPOLATE):
        raise OptimizerError(f'crossover mode must be {INTERPOLATE!r} or {EXTRAPOLATE!r}, got {mode!r}')
    n = population.shape[0] if size is None else int(size)
    cross = interpolate if mode == INTERPOLATE else extrapolate
    children = np.empty((n, population.shape[1]))
    parents = np.empty((n, 2), dtype=int)
    for j in range(n):
        a, b = select_parents(fitnesses, rng)       # two parents, fitness-proportional
        parents[j] = a, b
        if a == b:
            children[j] = population[a]             # same parent twice: a copy (what (10)/(11) give)
        else:
            children[j] = cross(population[a], population[b], fitnesses[a], fitnesses[b], rng)
    # copy rule: "if a new population consists to more than 50 % of a single individual from the
    # previous population, every second individual is mutated"
    copy_of = np.where(parents[:, 0] == parents[:, 1], parents[:, 0], -1)
    counts = np.bincount(copy_of[copy_of >= 0], minlength=population.shape[0])
    most_copied = int(np.argmax(counts)) if counts.size and counts.max() > 0 else -1
    copies = int(counts.max()) if most_copied >= 0 else 0
    mutated = np.zeros(n, dtype=bool)
    if copies > copy_threshold * n:
        mutated[1::2] = True
        for j in np.flatnonzero(mutated):
            children[j] = mutate(children[j], radius, rng)   # eq. (9)
    # genes are kept inside their schema bounds
    children = np.clip(children, lower, upper)
    return Offspring(children, parents, most_copied, copies, mutated, mode)


@dataclass(frozen=True)
class PaperSettings:
    """Static settings of the paper's algorithm (defaults: the paper's values).

    ``population_size`` 15 (section 3); ``first_crossover`` the crossover that creates generation
    1 (the paper does not say which comes first); ``copy_threshold`` the share of copies of one
    individual above which every second child is mutated ("more than 50 %"); ``include_seed``
    puts the unmutated seed in the initial population (the paper mutates every member);
    ``max_generations`` makes ``stop()`` report once reached (None: never).

    ``restart_every`` (generations, None: never) is the paper's battery change: "whenever the
    battery of the robot is empty, the best individual found so far is used to form the basis
    for the next evolution run". After every ``restart_every`` generations the next population
    is made as the first one was, by mutation (eq. 9), from the best individual found so far
    instead of the seed (with ``include_seed``, that best individual itself is member 0).
    Crossover only makes affine combinations of its parents, so without mutation a run stays in
    the affine hull of its first population; a restart opens a fresh one around the best.
    """

    population_size: int = 15
    first_crossover: str = INTERPOLATE
    copy_threshold: float = 0.5
    include_seed: bool = False
    max_generations: int | None = None
    restart_every: int | None = None


class PaperEvolution(BatchOptimizer):
    """Röfer's evolutionary algorithm with alternating interpolation / extrapolation."""

    Settings: ClassVar[type] = PaperSettings
    name: ClassVar[str] = 'paper'
    requires_nonnegative_fitness: ClassVar[bool] = True
    settings: PaperSettings

    def _validate_settings(self) -> None:
        s = self.settings
        if s.population_size < 2:
            raise OptimizerError(f'population_size must be >= 2, got {s.population_size}')
        if s.first_crossover not in (INTERPOLATE, EXTRAPOLATE):
            raise OptimizerError(f'first_crossover must be {INTERPOLATE!r} or {EXTRAPOLATE!r}')
        if not 0.0 <= s.copy_threshold < 1.0:
            raise OptimizerError(f'copy_threshold must be in [0, 1), got {s.copy_threshold}')
        if s.restart_every is not None and int(s.restart_every) < 1:
            raise OptimizerError(f'restart_every must be >= 1 generation or None, '
                                 f'got {s.restart_every}')

    def restarts_at(self, generation: int) -> bool:
        """Whether ``generation`` (>= 1) is the first of a new evolution run (a restart)."""
        k = self.settings.restart_every
        return k is not None and generation > 0 and generation % int(k) == 0

    def crossover_for(self, generation: int) -> str:
        """The crossover that creates ``generation`` (>= 1): the two kinds alternate, starting
        anew with ``first_crossover`` after each restart."""
        other = EXTRAPOLATE if self.settings.first_crossover == INTERPOLATE else INTERPOLATE
        k = self.settings.restart_every
        in_run = generation % int(k) if k is not None else generation
        return self.settings.first_crossover if in_run % 2 == 1 else other

    def _mutants_of(self, origin: np.ndarray) -> list[np.ndarray]:
        # section 3: "the initial population is generated from a single individual by mutation"
        members = []
        for j in range(self.settings.population_size):
            if j == 0 and self.settings.include_seed:
                members.append(np.array(origin, dtype=float))
            else:
                members.append(np.clip(mutate(origin, self.radius, self.rng), self.lower, self.upper))
        return members

    def _first_batch(self) -> list[np.ndarray]:
        return self._mutants_of(self.x0)

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        if self.restarts_at(self.generation + 1):
            # the battery change: a new run from the best individual found so far
            best = self.result()
            self.history[-1].update({'next_crossover': 'restart', 'copies': 0,
                                     'copy_rule': False, 'restart_from': best.key})
            return self._mutants_of(best.x)
        mode = self.crossover_for(self.generation + 1)
        offspring = breed(np.array(xs), fitnesses, mode, self.radius, self.lower, self.upper,
                          self.rng, size=self.settings.population_size,
                          copy_threshold=self.settings.copy_threshold)
        self.history[-1].update({'next_crossover': mode, 'copies': offspring.copies,
                                 'copy_rule': bool(offspring.mutated.any())})
        return list(offspring.genes)

    def population(self) -> tuple[np.ndarray, dict[str, float]]:
        """The current generation's genes (n, d) and the fitnesses told so far, by key."""
        return np.array([c.x for c in self.current_batch()]), self.batch_fitnesses()
