"""aibo-gait evaluate --robot R --gait FILE [--scenario S] [--seconds 5] [--seed N] --json

Walks one gait on the simulator, without ROS, and prints one JSON object: fitness, error,
vibration, fell, steps, and speed_ground_truth / speed_odometry / requested as
{"x": m/s, "y": m/s, "theta": rad/s} (docs/design.md).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.odometry.steps import ODOMETRY_SOURCES
from aibo_gait_ros.core.requests import SCENARIOS, make_scenario
from aibo_gait_ros.core.robot.config import ROBOT_NAMES
from aibo_gait_ros.core.schema import GaitSet, load_gait


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--robot', default='ers7', choices=list(ROBOT_NAMES))
    p.add_argument('--gait', type=Path, default=None,
                   help='gait YAML file (default: the robot\'s starting gait)')
    p.add_argument('--scenario', default='forward', choices=sorted(SCENARIOS))
    p.add_argument('--request', type=float, nargs=3, metavar=('X', 'Y', 'THETA'),
                   help="the request of scenario 'fixed' (m/s, m/s, rad/s)")
    p.add_argument('--seconds', type=float, default=5.0)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--fitness-odometry', default='', choices=['', *ODOMETRY_SOURCES],
                   help="the odometry the fitness measures the speed with (default: the "
                        "robot's, as in aibo-gait learn)")
    p.add_argument('--json', action='store_true', help='print one JSON object')


#: the largest seed (the simulator's noise generator takes 32-bit seeds everywhere)
MAX_SEED = 2 ** 32 - 1
#: the largest request of scenario 'fixed': m/s (x, y) and rad/s (theta)
MAX_REQUEST = (10.0, 10.0, 20.0)


def check(args: argparse.Namespace) -> tuple[GaitSet, tuple[float, float, float]]:
    """Every check of ``aibo-gait evaluate`` before the simulator starts: the gait file, the
    walk's length, the seed and the request. The gait and the request, or a one-line
    AiboGaitError."""
    if not 0 < args.seconds <= 3600:
        raise AiboGaitError(f'--seconds must be in (0, 3600], got {args.seconds:g}')
    if not 0 <= args.seed <= MAX_SEED:
        raise AiboGaitError(f'--seed must be in [0, {MAX_SEED}], got {args.seed}')
    if args.request is not None and not all(
            abs(v) <= top for v, top in zip(args.request, MAX_REQUEST)):
        raise AiboGaitError(f'--request must be finite and within +-{MAX_REQUEST[0]:g} m/s, '
                            f'+-{MAX_REQUEST[1]:g} m/s, +-{MAX_REQUEST[2]:g} rad/s, got '
                            f'{" ".join(f"{v:g}" for v in args.request)}')
    gait = load_gait(args.gait or default_gait(args.robot))
    scenario = make_scenario(args.scenario, robot=args.robot,
                             request=tuple(args.request) if args.request else None)
    return gait, tuple(float(v) for v in scenario.request(0.0))  # type: ignore[return-value]


def run(args: argparse.Namespace) -> int:
    from aibo_gait_ros.core.trial.walk import evaluate_gait
    gait, request = check(args)
    result = evaluate_gait(args.robot, gait, seconds=args.seconds, request=request,
                           seed=args.seed, fitness_odometry=args.fitness_odometry or None)
    result['gait_id'] = gait.gait_id
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        for k in sorted(result):
            print(f'{k}: {result[k]}')
    return 0
