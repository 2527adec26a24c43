"""The ``aibo-gait`` command: the main job, single-gait evaluation, reports, benchmarks.

Every subcommand keeps DDS discovery on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST``), picks a per-run ``ROS_DOMAIN_ID`` and moves Fast DDS's data over UDP on loopback
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``) unless the user set them.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Callable, Sequence

from aibo_gait_ros.core.errors import AiboGaitError

#: subcommand -> (module with add_arguments(parser) and run(args) -> int, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    'learn': ('aibo_gait_ros.cli.learn', 'start the whole node graph and learn a gait (main job)'),
    'evaluate': ('aibo_gait_ros.cli.evaluate',
                 'walk one gait on the simulator without ROS, print JSON'),
    'calibrate-odometry': ('aibo_gait_ros.cli.calibrate',
                           "fit the odometry's calibration for one gait"),
    'report': ('aibo_gait_ros.cli.report', 'regenerate report.md and plots of a results folder'),
    'bench': ('aibo_gait_ros.cli.bench', 'run a benchmark (sim, odometry, fitness-validity, ...)'),
}


#: the DDS variables ensure_local_dds sets when the user has not
LOCAL_DDS = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTDDS_BUILTIN_TRANSPORTS', 'ROS_DOMAIN_ID')


def ensure_local_dds(env: dict[str, str] | None = None) -> dict[str, str]:
    """Set loopback-only discovery, a per-run domain id and UDP transport unless already chosen.

    Mutates and returns ``env`` (default: ``os.environ``). Also points the ament index at
    this interpreter's prefix when nothing else does, so ``ros2 run``-style lookups work.
    """
    env = os.environ if env is None else env
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    # UDP on loopback instead of Fast DDS's shared memory: the learn graph ran at 1.90x / 2.13x
    # real time against 1.45x / 1.82x, alternated, with 14 % less CPU per sim second
    # (docs/benchmarks.md), and a process restarted after kill -9 cannot be left
    # matched but deaf on a stale shared-memory port (eProsima/Fast-DDS #5053).
    env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
    if 'ROS_DOMAIN_ID' not in env:
        env['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)
    if not env.get('AMENT_PREFIX_PATH'):
        env['AMENT_PREFIX_PATH'] = sys.prefix
    return env


def _source_root() -> Path | None:
    env = os.environ.get('AIBO_GAIT_SOURCE')
    candidates = [Path(env)] if env else []
    candidates.append(Path.cwd())
    for c in candidates:
        if (c / 'test').is_dir() and (c / 'package.xml').is_file():
            return c.resolve()
    return None


def run_tests(args: argparse.Namespace) -> int:
    """``aibo-gait test [pytest args]``: the whole suite against the installed package."""
    root = _source_root()
    if root is None:
        print('aibo-gait test: run it from a source checkout (or set AIBO_GAIT_SOURCE)',
              file=sys.stderr)
        return 2
    env = ensure_local_dds(dict(os.environ))
    # -P: the checkout's aibo_gait_ros (without generated interfaces) must not shadow the
    # installed package.
    targets = [] if any(not a.startswith('-') for a in args.pytest_args) else [str(root / 'test')]
    cmd = [sys.executable, '-P', '-m', 'pytest', '-c', str(root / 'setup.cfg'),
           '--rootdir', str(root), *targets, *args.pytest_args]
    return subprocess.call(cmd, cwd=root, env=env)


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable[[argparse.Namespace], int]]]:
    parser = argparse.ArgumentParser(
        prog='aibo-gait',
        description='Learn fast, smooth walking gaits with the robot in the loop '
                    '(Roefer, RoboCup 2004) on a simulated Sony Aibo (ERS-7, ERS-210).')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    runners: dict[str, Callable[[argparse.Namespace], int]] = {}
    p = sub.add_parser('test', help='run the whole test suite of a source checkout',
                       add_help=False)
    p.add_argument('pytest_args', nargs=argparse.REMAINDER)
    runners['test'] = run_tests
    for name, (module, help_text) in SUBCOMMANDS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=help_text, description=mod.__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(p)
        runners[name] = mod.run
    return parser, runners


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['test']:        # everything after `test` goes to pytest untouched
        return run_tests(argparse.Namespace(pytest_args=argv[1:]))
    parser, runners = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    # which of them this run picked, not the user: `learn --part` needs the user's domain id
    args.dds_picked = frozenset(k for k in LOCAL_DDS if k not in os.environ)
    ensure_local_dds()
    try:
        return int(runners[args.command](args) or 0)
    except AiboGaitError as exc:
        print(f'aibo-gait {args.command}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


def print_json(obj: object) -> None:
    """One JSON object on stdout (the ``--json`` contract of docs/design.md)."""
    print(json.dumps(obj, sort_keys=True))


if __name__ == '__main__':
    sys.exit(main())
