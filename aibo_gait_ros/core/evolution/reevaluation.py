"""A wrapper that re-evaluates the best individuals of any optimizer (noisy fitness).

:class:`ReEvaluating` wraps any optimizer and re-asks the current top-k
individuals (by mean fitness) for re-evaluation after each generation of the inner optimizer;
its reported best is the individual with the highest mean among those evaluated at least
``min_evaluations`` times, never one lucky evaluation.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import CandidateError, OptimizerError
from aibo_gait_ros.core.evolution.asktell import (
    BatchOptimizer,
    Candidate,
    CandidateLike,
    OptimizerResult,
    jsonable,
    settings_from_dict,
)

#: the smallest positive float: the log of an underflowed fitness
_TINY = 5e-324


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
    single lucky evaluations (measured in docs/learning.md).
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

    The same asynchronous contract as :class:`~aibo_gait_ros.core.evolution.asktell.BatchOptimizer`.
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
        return jsonable({
            'optimizer': self.name,
            'settings': dataclasses.asdict(self.settings),
            'inner': self.inner.state_dict(),
            'reevaluations': self.reevaluations,
            'stats': {k: dataclasses.asdict(st) for k, st in self._stats.items()},
            'pending': [{'key': c.key, 'repeat': c.repeat} for c in self._pending.values()],
            'handed': sorted(self._handed),
        })

    @classmethod
    def from_state(cls, state: Mapping[str, Any], inner: Any) -> 'ReEvaluating':
        """A wrapper that continues exactly where ``state_dict()`` was taken, around ``inner``,
        the optimizer restored from ``state['inner']``
        (:func:`~aibo_gait_ros.core.evolution.registry.optimizer_from_state` restores both)."""
        if state.get('optimizer') != cls.name:
            raise OptimizerError(f'state of {state.get("optimizer")!r} given to {cls.__name__}')
        if not isinstance(inner, BatchOptimizer):
            raise OptimizerError('a re-evaluation wrapper cannot wrap another wrapper')
        self = cls(inner, settings_from_dict(ReEvaluationSettings, state['settings']))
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
