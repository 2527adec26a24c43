"""Benchmark of robustness: the fuzzing suite's long profile, ``aibo-gait bench fuzz``.

Runs every fuzzing surface with ``n`` malformed inputs each (the suite's fast profile is
1,000): every topic a node subscribes to and the assessor's ``~/pause`` service
(``bench._fuzz_topics``: the real nodes in a domain of their own), and every configuration
file, checkpoint and command line (``bench._fuzz_files``, where the package has it). Each
surface reports the inputs it tried, how many were refused with a one-line reason, how many
were taken as valid, and the failures: a node that died or logged a traceback, an unclear
message, a node that served the valid traffic wrongly afterwards, memory that grew by more
than ``_fuzz_topics.RSS_GROWTH_MIB``. The goal is no failure. Options: ``-o n=20000``,
``-o seed=0``, ``-o surfaces=cmd_vel,clock`` (a subset), ``-o exclude=far-future`` (leave
out the inputs whose description holds a word).
"""
from __future__ import annotations

import importlib
import importlib.util
import random
import tempfile
import time
from pathlib import Path
from typing import Any

from aibo_gait_ros.bench._fuzz_topics import SURFACES as TOPIC_SURFACES
from aibo_gait_ros.bench._fuzz_topics import RSS_GROWTH_MIB, fuzz_topics
from aibo_gait_ros.bench._fuzzing import FuzzCount, Surface


def file_surfaces() -> dict[str, Surface]:
    """The surfaces of the files and the command line (``bench._fuzz_files``), if the
    package has them."""
    if importlib.util.find_spec('aibo_gait_ros.bench._fuzz_files') is None:
        return {}
    return dict(importlib.import_module('aibo_gait_ros.bench._fuzz_files').SURFACES)


def _names(value: Any) -> list[str]:
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value]
    return [v for v in str(value or '').split(',') if v]


def run(n: int = 20000, seed: int = 0, surfaces: Any = '', exclude: Any = '') -> dict[str, Any]:
    """Every surface (or those named in ``surfaces``) with ``n`` inputs, seeded by ``seed``:
    the topics in one graph of node processes, then each file surface on its own random
    generator (``seed`` and its name), so that one surface's inputs do not depend on
    another's."""
    files = file_surfaces()
    wanted = _names(surfaces) or [*TOPIC_SURFACES, *files]
    unknown = [s for s in wanted if s not in TOPIC_SURFACES and s not in files]
    if unknown:
        raise SystemExit(f'aibo-gait bench fuzz: no surface {", ".join(unknown)} (known: '
                         f'{", ".join([*TOPIC_SURFACES, *files])})')
    counts: list[FuzzCount] = []
    seconds: dict[str, float] = {}
    measured: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix='aibo_bench_fuzz_') as tmp:
        topics = [s for s in wanted if s in TOPIC_SURFACES]
        if topics:
            t0 = time.monotonic()
            counts += _guarded(topics, lambda: fuzz_topics(
                random.Random(seed), int(n), Path(tmp) / 'topics', topics,
                exclude=_names(exclude), measured=measured))
            seconds['topics'] = time.monotonic() - t0
        for name in (s for s in wanted if s in files):
            t0 = time.monotonic()
            counts += _guarded([name], lambda: [files[name](
                random.Random(f'{seed}/{name}'), int(n), Path(tmp) / name.replace('/', '_'))])
            seconds[name] = time.monotonic() - t0
    return {
        'benchmark': 'fuzz',
        'n': int(n),
        'seed': int(seed),
        'exclude': _names(exclude),
        'goal': 'no failure on any surface',
        'rss_growth_bound_mib': RSS_GROWTH_MIB,
        'surfaces': [c.as_dict() for c in counts],
        'failed': sum(c.failed for c in counts),
        'seconds': seconds,
        'topic_groups_seconds': measured.get('seconds', {}),
        'rss_kib_after_warmup_and_inputs': measured.get('rss_kib', {}),
    }


def _guarded(names: list[str], run_surfaces) -> list[FuzzCount]:
    """The counts of ``run_surfaces()``; a surface that raises (a fault of the fuzzer, not
    of the package) is one failure of each of ``names``, and the other surfaces still run."""
    try:
        return run_surfaces()
    except Exception as exc:  # noqa: BLE001 - reported as the surfaces' failure
        counts = [FuzzCount(name) for name in names]
        for c in counts:
            c.fail(f'the surface itself raised {type(exc).__name__}: {exc}')
        return counts


def summary(result: dict[str, Any]) -> str:
    rows = result['surfaces']
    width = max([len('surface'), *(len(r['surface']) for r in rows)])
    lines = [f"fuzz: {result['n']} inputs per surface, seed {result['seed']}"
             + (f", without {', '.join(result['exclude'])}" if result['exclude'] else '')
             + f" (goal: {result['goal']})",
             f"  {'surface':<{width}}  {'tried':>7}  {'rejected':>8}  {'accepted':>8}  "
             f"{'failed':>6}"]
    for r in rows:
        lines.append(f"  {r['surface']:<{width}}  {r['tried']:>7}  {r['rejected']:>8}  "
                     f"{r['accepted']:>8}  {r['failed']:>6}")
    for r in rows:
        for f in r['failures'][:3]:
            lines.append(f"  {r['surface']}: {f[:300]}")
    lines.append(f"  {result['failed']} failed in "
                 + ', '.join(f'{k} {v:.0f} s' for k, v in result['seconds'].items()))
    return '\n'.join(lines)
