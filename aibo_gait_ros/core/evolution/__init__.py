"""Learning the gait: the paper's evolutionary algorithm, its peers, and the evolution manager.

* :mod:`.asktell` — the ask/tell contract every optimizer implements;
* :mod:`.paper` — Röfer 2004, section 3: :func:`mutate` (eq. 9), :func:`interpolate` (eq. 10),
  :func:`extrapolate` (eq. 11), :class:`PaperEvolution`;
* :mod:`.cmaes`, :mod:`.one_plus_one`, :mod:`.kohl_stone`, :mod:`.random_search` — the peers;
  :mod:`.reevaluation` — a wrapper for noisy fitness; :mod:`.registry` — all of them by name;
* :mod:`.manager`, :mod:`.run_files`, :mod:`.run_start` — the ``evolution_manager`` node's
  bookkeeping: dispatch, reports, checkpoints, resume.

The paper's operators and the registry are importable from here.
"""
from aibo_gait_ros.core.evolution.paper import (PaperEvolution, PaperSettings, extrapolate,
                                                interpolate, mutate)
from aibo_gait_ros.core.evolution.registry import OPTIMIZERS, make_optimizer

__all__ = ['OPTIMIZERS', 'PaperEvolution', 'PaperSettings', 'extrapolate', 'interpolate',
           'make_optimizer', 'mutate']
