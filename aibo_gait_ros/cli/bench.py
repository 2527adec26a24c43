"""aibo-gait bench NAME [--json]: run a benchmark, print its figures, write them under docs/.

Benchmarks measure and print ratios against a baseline measured in the same run; each is a
module ``aibo_gait_ros.bench.<name>`` (dashes become underscores) with a function
``run(**options) -> dict`` and optionally ``add_arguments(parser)`` and ``summary(result)``.
Results are written to ``docs/bench/<name>.json`` of the source checkout (or ``--out``).
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys
import time
from pathlib import Path

import aibo_gait_ros.bench as bench_pkg


def available() -> list[str]:
    return sorted(m.name.replace('_', '-') for m in pkgutil.iter_modules(bench_pkg.__path__)
                  if not m.name.startswith('_'))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('name', help=f'benchmark: {", ".join(available())}')
    p.add_argument('--json', action='store_true', help='print one JSON object on stdout')
    p.add_argument('--out-dir', type=Path, default=None,
                   help='directory for <name>.json (default: docs/bench of the checkout)')
    p.add_argument('--no-write', action='store_true', help='print only, write nothing')
    p.add_argument('-o', '--option', dest='options', action='append', default=[],
                   metavar='KEY=VALUE',
                   help='an option passed to the benchmark, e.g. -o seconds=10 (repeatable)')


def _parse_options(items: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in items:
        if '=' not in item:
            raise SystemExit(f'aibo-gait bench: option {item!r} is not KEY=VALUE')
        k, v = item.split('=', 1)
        try:
            out[k.replace('-', '_')] = json.loads(v)
        except json.JSONDecodeError:
            out[k.replace('-', '_')] = v
    return out


def _out_dir(args: argparse.Namespace) -> Path:
    if args.out_dir is not None:
        return args.out_dir
    src = os.environ.get('AIBO_GAIT_SOURCE')
    root = Path(src) if src else Path.cwd()
    if (root / 'package.xml').is_file():
        return root / 'docs' / 'bench'
    return Path.cwd()


def run(args: argparse.Namespace) -> int:
    if args.name not in available():
        print(f'aibo-gait bench: unknown benchmark {args.name!r} (known: {", ".join(available())})',
              file=sys.stderr)
        return 2
    mod = importlib.import_module(f'aibo_gait_ros.bench.{args.name.replace("-", "_")}')
    result = mod.run(**_parse_options(args.options))
    result.setdefault('benchmark', args.name)
    # every figure carries when and how it was made (docs/benchmarks.md quotes both)
    result['date'] = time.strftime('%Y-%m-%d')
    result['command'] = ' '.join(['aibo-gait', 'bench', args.name,
                                  *(f'-o {o}' for o in args.options)])
    if not args.no_write:
        out = _out_dir(args)
        out.mkdir(parents=True, exist_ok=True)
        (out / f'{args.name}.json').write_text(json.dumps(result, indent=2, sort_keys=True) + '\n')
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        summary = getattr(mod, 'summary', None)
        print(summary(result) if summary else json.dumps(result, indent=2, sort_keys=True))
    return 0
