"""The ask/tell contract every optimizer implements, and its shared bookkeeping.

The contract (pycma's ``purecma`` and Nevergrad's ``base.py`` in spirit), written for a manager
that drives several robots at once, receives fitness reports late and out of order, and re-queues
an individual after a failed attempt:

- ``ask()`` may be called whenever the manager needs work. It returns the members of the current
  batch (generation) that have not been handed out yet, and marks them handed out. It returns an
  empty list while every member of the batch is out being evaluated. ``ask(limit=n)`` hands out at
  most ``n``. ``ask()`` returns plain, read-only ``numpy`` arrays; ``ask_candidates()`` returns the
  same members as :class:`Candidate` objects that carry a stable identity.
- ``tell(candidates, fitnesses)`` accepts any subset of the current batch, in any order, each
  member once. A candidate is named by its :class:`Candidate`, by its ``key`` string, or by a
  plain array equal (bit for bit) to one that was asked. Fitness is MAXIMISED. When every member
  of the batch has been told, the optimizer computes the next batch (the generation advances).
  Telling a candidate that is not an untold member of the current batch (unknown, stale, already
  told) raises :class:`~aibo_gait_ros.core.errors.CandidateError` and changes nothing.
- ``release(candidates=None)`` puts handed-out, untold members back so that the next ``ask()``
  returns them again (a robot failed and another should walk the individual). Without argument
  it releases every outstanding member: call it after restoring a checkpoint, whose handed-out
  members the new manager never received.
- ``stop()`` returns a dict of termination reasons; empty means "go on".
- ``result()`` returns an :class:`OptimizerResult`: the best individual and its mean fitness.
  Plain optimizers see each individual once, so the mean is one evaluation; the re-evaluation
  wrapper (``optimizers.ReEvaluating``) reports the best mean over repeats.
- ``state_dict()`` returns JSON-compatible data (dicts, lists, str, int, float, bool, None) that
  holds the whole dynamic state, the random generator's ``bit_generator.state`` included;
  ``<Class>.from_state(state)`` restores an optimizer that continues bit-identically.

Keys. A member's key is ``g<generation>/i<index>`` (docs/design.md's gait-id middle part; the manager
appends ``/a<attempt>``). Keys never repeat within a run, except that a re-evaluation of an
individual carries that individual's key with ``repeat`` > 0; at most one request per key is
outstanding at any time, so a key names an outstanding request unambiguously.

Subclasses implement ``_first_batch()`` and ``_next_batch(xs, fitnesses)`` (each returns the
arrays of the next batch) and, for their own dynamic state, ``_extra_state()`` /
``_load_extra_state(state)``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Protocol, Sequence, Union, runtime_checkable

import numpy as np

from aibo_gait_ros.core.errors import CandidateError, OptimizerError

__all__ = [
    'Candidate', 'CandidateLike', 'OptimizerResult', 'Optimizer', 'BatchOptimizer',
    'rng_state', 'rng_from_state', 'check_bounds', 'jsonable', 'settings_from_dict',
    'settings_from_kwargs', 'UNIFORM_STD',
]


#: the standard deviation of U(−1, 1): the paper's mutation (eq. 9), in units of a gene's radius;
#: the peers' default step size, so that they start searching as widely as the paper's algorithm
UNIFORM_STD = 1.0 / math.sqrt(3.0)


@dataclass(frozen=True, eq=False)
class Candidate:
    """One evaluation request: genes plus a stable identity.

    ``key`` identifies the request (see the module docstring); ``generation`` is the batch it
    belongs to (for the paper's algorithm, its generation); ``index`` its position in that batch;
    ``repeat`` is 0 for a first evaluation and n for the n-th re-evaluation. ``np.asarray``
    works on a Candidate and gives its genes.
    """

    key: str
    x: np.ndarray
    generation: int
    index: int
    repeat: int = 0

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        """Give the genes to numpy (a copy, so the stored genes stay untouched)."""
        return np.array(self.x, dtype=dtype, copy=True)


CandidateLike = Union[Candidate, str, np.ndarray, Sequence[float]]


@dataclass(frozen=True)
class OptimizerResult:
    """The best individual so far: genes, mean fitness over ``count`` evaluations."""

    x: np.ndarray
    fitness: float
    count: int
    key: str
    evaluations: int
    generation: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible form."""
        return {'x': [float(v) for v in self.x], 'fitness': float(self.fitness),
                'count': int(self.count), 'key': self.key,
                'evaluations': int(self.evaluations), 'generation': int(self.generation)}


@runtime_checkable
class Optimizer(Protocol):
    """What the run loop and the evolution manager rely on."""

    def ask(self, limit: int | None = None) -> list[np.ndarray]: ...

    def ask_candidates(self, limit: int | None = None) -> list[Candidate]: ...

    def tell(self, candidates: Sequence[CandidateLike], fitnesses: Sequence[float]) -> None: ...

    def release(self, candidates: Sequence[CandidateLike] | None = None) -> None: ...

    def stop(self) -> dict[str, Any]: ...

    def result(self) -> OptimizerResult: ...

    def state_dict(self) -> dict[str, Any]: ...


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """JSON-compatible copy of a Generator's ``bit_generator.state``."""
    return jsonable(rng.bit_generator.state)


def rng_from_state(state: Mapping[str, Any]) -> np.random.Generator:
    """A Generator whose bit generator continues from ``state`` (see :func:`rng_state`)."""
    bit_generator = getattr(np.random, str(state['bit_generator']))()
    bit_generator.state = dict(state)
    return np.random.Generator(bit_generator)


def jsonable(value: Any) -> Any:
    """Recursively turn numpy scalars/arrays and tuples into JSON-compatible values."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def check_bounds(x0: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 radius: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate and copy the problem arrays: same 1-D shape, finite, lower < upper, radius > 0,
    x0 inside the bounds."""
    arrays = [np.array(a, dtype=float).reshape(-1) for a in (x0, lower, upper, radius)]
    x0_, lower_, upper_, radius_ = arrays
    n = x0_.size
    if n == 0 or any(a.size != n for a in arrays):
        raise OptimizerError(
            f'x0, lower, upper and radius must be non-empty and of one length, got '
            f'{[a.size for a in arrays]}')
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise OptimizerError('x0, lower, upper and radius must be finite')
    if np.any(lower_ >= upper_):
        raise OptimizerError(f'lower must be below upper in every gene: {np.flatnonzero(lower_ >= upper_)}')
    if np.any(radius_ <= 0):
        raise OptimizerError(f'radius must be positive in every gene: {np.flatnonzero(radius_ <= 0)}')
    if np.any(x0_ < lower_) or np.any(x0_ > upper_):
        raise OptimizerError(f'x0 lies outside the bounds in genes {np.flatnonzero((x0_ < lower_) | (x0_ > upper_))}')
    return x0_, lower_, upper_, radius_


def _frozen(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass
class _Record:
    """Best-so-far bookkeeping shared by all batch optimizers."""

    key: str = ''
    x: list[float] = field(default_factory=list)
    fitness: float = -np.inf
    generation: int = -1


class BatchOptimizer:
    """Base class: the asynchronous ask/tell bookkeeping over batches, written once.

    A subclass sets ``Settings`` (a dataclass type) and ``name``, and implements
    ``_first_batch`` / ``_next_batch``. The constructor signature is the registry's:
    ``(x0, lower, upper, radius, rng, settings)``.
    """

    Settings: ClassVar[type] = type(None)
    name: ClassVar[str] = ''
    #: Fitness must be >= 0 (fitness-proportional selection); peers accept any finite value.
    requires_nonnegative_fitness: ClassVar[bool] = False

    def __init__(self, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, radius: np.ndarray,
                 rng: np.random.Generator, settings: Any = None) -> None:
        self.x0, self.lower, self.upper, self.radius = check_bounds(x0, lower, upper, radius)
        self.settings = self.Settings() if settings is None else settings
        if not isinstance(self.settings, self.Settings):
            raise OptimizerError(f'{type(self).__name__} needs {self.Settings.__name__}, '
                                 f'got {type(settings).__name__}')
        self._validate_settings()
        self.rng = rng
        self.generation = 0          # the current batch's number
        self.evaluations = 0         # fitness values told so far
        self.history: list[dict[str, Any]] = []   # one entry per finished batch
        self._best = _Record()
        self._batch: list[Candidate] = []
        self._handed: set[int] = set()
        self._told: dict[int, float] = {}
        self._init_state()
        self._set_batch(self._first_batch())

    # ----------------------------------------------------------------- subclass hooks
    def _validate_settings(self) -> None:
        """Raise OptimizerError for inconsistent settings (override)."""

    def _init_state(self) -> None:
        """Create the subclass's dynamic state before the first batch (override)."""

    def _first_batch(self) -> list[np.ndarray]:
        raise NotImplementedError

    def _next_batch(self, xs: list[np.ndarray], fitnesses: np.ndarray) -> list[np.ndarray]:
        raise NotImplementedError

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        """Restore what ``_extra_state`` returned (override)."""

    def _stop_reasons(self) -> dict[str, Any]:
        return {}

    # ----------------------------------------------------------------- the contract
    def ask_candidates(self, limit: int | None = None) -> list[Candidate]:
        """The members of the current batch not handed out yet (at most ``limit``)."""
        free = [c for c in self._batch if c.index not in self._handed and c.index not in self._told]
        if limit is not None:
            free = free[:max(0, int(limit))]
        self._handed.update(c.index for c in free)
        return free

    def ask(self, limit: int | None = None) -> list[np.ndarray]:
        """Like :meth:`ask_candidates`, as plain read-only arrays."""
        return [c.x for c in self.ask_candidates(limit)]

    def lookup(self, candidate: CandidateLike) -> Candidate:
        """The untold member of the current batch that ``candidate`` names.

        A Candidate or key names its member; a plain array names the first untold member with
        identical genes, preferring handed-out ones. Raises CandidateError if there is none.
        """
        return self._lookup_excluding(candidate, set())

    def tell(self, candidates: Sequence[CandidateLike], fitnesses: Sequence[float]) -> None:
        """Record fitnesses (maximised) of any untold members; advance when the batch is complete."""
        members, values = self._resolve(candidates, fitnesses)
        for c, f in zip(members, values):
            self._told[c.index] = f
            self._handed.discard(c.index)
            self.evaluations += 1
            if f > self._best.fitness:
                self._best = _Record(c.key, [float(v) for v in c.x], f, c.generation)
        if len(self._told) == len(self._batch):
            self._advance()

    def release(self, candidates: Sequence[CandidateLike] | None = None) -> None:
        """Return handed-out, untold members to the pool (all of them without argument)."""
        if candidates is None:
            self._handed.clear()
            return
        for cand in candidates:
            self._handed.discard(self.lookup(cand).index)

    def outstanding(self) -> list[Candidate]:
        """Members handed out and not told yet."""
        return [c for c in self._batch if c.index in self._handed]

    def stop(self) -> dict[str, Any]:
        """Termination reasons (empty dict: continue)."""
        reasons = dict(self._stop_reasons())
        max_generations = getattr(self.settings, 'max_generations', None)
        if max_generations is not None and self.generation >= max_generations:
            reasons['max_generations'] = max_generations
        return reasons

    def result(self) -> OptimizerResult:
        """The best single evaluation so far (x0 with fitness -inf before any tell)."""
        if not self._best.key:
            return OptimizerResult(self.x0.copy(), -np.inf, 0, '', self.evaluations, self.generation)
        return OptimizerResult(np.array(self._best.x), self._best.fitness, 1, self._best.key,
                               self.evaluations, self.generation)

    # ----------------------------------------------------------------- internals
    def _resolve(self, candidates: Sequence[CandidateLike],
                 fitnesses: Sequence[float]) -> tuple[list[Candidate], list[float]]:
        if isinstance(candidates, (Candidate, str)) or (
                isinstance(candidates, np.ndarray) and candidates.ndim == 1):
            raise CandidateError('tell() takes a sequence of candidates, not a single one')
        values = [float(f) for f in np.asarray(fitnesses, dtype=float).reshape(-1)]
        if len(values) != len(candidates):
            raise CandidateError(f'{len(candidates)} candidates but {len(values)} fitnesses')
        for f in values:
            if not np.isfinite(f):
                raise OptimizerError(f'fitness must be finite, got {f}')
            if self.requires_nonnegative_fitness and f < 0:
                raise OptimizerError(f'{self.name} needs fitness >= 0 (eq. 15 is positive), got {f}')
        members: list[Candidate] = []
        taken: set[int] = set()
        for cand in candidates:
            c = self._lookup_excluding(cand, taken)
            taken.add(c.index)
            members.append(c)
        return members, values

    def _lookup_excluding(self, cand: CandidateLike, taken: set[int]) -> Candidate:
        if isinstance(cand, (Candidate, str)):
            key = cand.key if isinstance(cand, Candidate) else cand
            for c in self._batch:
                if c.key == key:
                    if c.index in self._told:
                        raise CandidateError(f'candidate {key} has already been told')
                    if c.index in taken:
                        raise CandidateError(f'candidate {key} appears twice in one tell')
                    return c
            raise CandidateError(f'candidate {key} is not a member of the current batch '
                                 f'(generation {self.generation})')
        # plain arrays: several members may share genes (copies); take the next untaken one
        x = np.asarray(cand, dtype=float).reshape(-1)
        matches = [c for c in self._batch if c.index not in self._told and c.index not in taken
                   and c.x.shape == x.shape and np.array_equal(c.x, x)]
        if not matches:
            raise CandidateError('no untold member of the current batch has these genes '
                                 '(stale, already told, or modified after ask)')
        handed = [c for c in matches if c.index in self._handed]
        return (handed or matches)[0]

    def _set_batch(self, xs: list[np.ndarray]) -> None:
        if not xs:
            raise OptimizerError(f'{self.name}: empty batch')
        self._batch = [Candidate(f'g{self.generation}/i{i}', _frozen(x), self.generation, i)
                       for i, x in enumerate(xs)]
        self._handed = set()
        self._told = {}

    def _advance(self) -> None:
        xs = [np.array(c.x) for c in self._batch]
        fitnesses = np.array([self._told[c.index] for c in self._batch])
        self.history.append({'generation': self.generation, 'size': len(xs),
                             'max': float(fitnesses.max()), 'mean': float(fitnesses.mean()),
                             'evaluations': self.evaluations})
        next_xs = self._next_batch(xs, fitnesses)
        self.generation += 1
        self._set_batch(next_xs)

    def current_batch(self) -> list[Candidate]:
        """All members of the current batch, told or not."""
        return list(self._batch)

    def batch_fitnesses(self) -> dict[str, float]:
        """Fitness told so far for members of the current batch, by key."""
        return {self._batch[i].key: f for i, f in self._told.items()}

    # ----------------------------------------------------------------- state
    def state_dict(self) -> dict[str, Any]:
        """The whole dynamic state as JSON-compatible data."""
        return jsonable({
            'optimizer': self.name,
            'settings': dataclasses.asdict(self.settings),
            'x0': self.x0, 'lower': self.lower, 'upper': self.upper, 'radius': self.radius,
            'rng': rng_state(self.rng),
            'generation': self.generation,
            'evaluations': self.evaluations,
            'history': self.history,
            'best': dataclasses.asdict(self._best) if self._best.key else None,
            'batch': [{'x': c.x, 'repeat': c.repeat} for c in self._batch],
            'handed': sorted(self._handed),
            'told': {str(i): f for i, f in sorted(self._told.items())},
            'extra': self._extra_state(),
        })

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> 'BatchOptimizer':
        """An optimizer that continues exactly where ``state_dict()`` was taken."""
        if state.get('optimizer') != cls.name:
            raise OptimizerError(f'state of {state.get("optimizer")!r} given to {cls.__name__}')
        self = cls.__new__(cls)
        self.x0, self.lower, self.upper, self.radius = check_bounds(
            state['x0'], state['lower'], state['upper'], state['radius'])
        self.settings = settings_from_dict(cls.Settings, state['settings'])
        self.rng = rng_from_state(state['rng'])
        self.generation = int(state['generation'])
        self.evaluations = int(state['evaluations'])
        self.history = [dict(h) for h in state['history']]
        best = state['best']
        self._best = _Record() if best is None else _Record(
            str(best['key']), [float(v) for v in best['x']], float(best['fitness']),
            int(best['generation']))
        self._batch = [Candidate(f'g{self.generation}/i{i}', _frozen(np.array(m['x'], dtype=float)),
                                 self.generation, i, int(m['repeat']))
                       for i, m in enumerate(state['batch'])]
        self._handed = {int(i) for i in state['handed']}
        self._told = {int(i): float(f) for i, f in state['told'].items()}
        outside = sorted(i for i in self._handed | set(self._told)
                         if not 0 <= i < len(self._batch))
        if outside:
            raise OptimizerError(f'optimizer state: individuals {outside} handed or told, but '
                                 f'the batch has {len(self._batch)}')
        self._load_extra_state(state['extra'])
        return self


def settings_from_dict(settings_type: type, data: Mapping[str, Any]) -> Any:
    """Build a settings dataclass from a dict, turning lists back into tuples where the
    default is a tuple."""
    kwargs = {}
    for f in dataclasses.fields(settings_type):
        if f.name in data:
            value = data[f.name]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
    return settings_type(**kwargs)


def settings_from_kwargs(settings_type: type, kwargs: Mapping[str, Any]) -> Any:
    """Build a settings dataclass from keyword arguments; unknown names raise OptimizerError."""
    names = {f.name for f in dataclasses.fields(settings_type)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise OptimizerError(f'unknown settings for {settings_type.__name__}: {unknown}; '
                             f'known: {sorted(names)}')
    return settings_type(**kwargs)

