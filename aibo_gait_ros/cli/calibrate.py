"""aibo-gait calibrate-odometry [--robot R] [--gait FILE] [--seeds 1 2 3] [--odom-source S]
[--no-cross] [--no-slip-table] [--out FILE] [--walks WALKS.yaml]

Calibrates the odometry estimator's ``odom`` for one gait on the simulator: walks the gait
forward, sideways and turning (core.odometry.calibration.MOTIONS, 8 s each, sensor noise on)
on the training seeds, fits per-axis gains, cross terms, a slip table and the step noise
against the simulator's ground truth (core.odometry.calibration.calibrate), checks them on a
held-out seed (0 unless it is a training seed), and writes the YAML that the
odometry_estimator loads with ``-p calibration_file:=FILE``.

A real robot: ``--walks WALKS.yaml`` fits the same file from walks the robot really made, with
no simulator. Run the odometry_estimator with ``-p step_log:=walk1.jsonl`` while the robot
walks one motion, measure where it ended (tape measure, floor marks, an overhead camera), and
list the walks (core.odometry.calibration.load_walks)::

    robot: ers7
    gait: my_gait
    walks:
      - log: walk1.jsonl          # relative to this file
        moved: [2.05, 0.15, 0.05] # end pose in the start pose's frame: x m, y m, turn rad
      - log: walk2.jsonl
        moved: [0.02, 1.10, 0.40]
        from: 3.0                 # optional: only the steps inside [from, to] (s, log stamps)
        to: 11.0

Each walk is one sample: its mean measured twist against the constant twist that ends at
``moved`` (the robot stands still before and after, or ``from``/``to`` cut the stretch that
was measured). Walk at least forward, both sideways and both turns, as the simulator does.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aibo_gait_ros.core.errors import AiboGaitError, path_text
from aibo_gait_ros.core.odometry.config import DEFAULT_ODOM_SOURCE
from aibo_gait_ros.core.robot.config import ROBOT_NAMES


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--robot', default='ers7', choices=list(ROBOT_NAMES))
    p.add_argument('--gait', type=Path, default=None,
                   help="gait YAML file (default: the robot's starting gait)")
    p.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3],
                   help='training seeds of the walks (default 1 2 3)')
    p.add_argument('--heading-source', default='measured',
                   choices=['measured', 'executed', 'blend'],
                   help="odom's turn rate: the contacts' (measured, default), the executed "
                        "request's, or the executed one corrected by the contacts' low-passed "
                        "disagreement (blend: with the hind feet alone it halves the "
                        "straight-walk error; docs/odometry.md)")
    p.add_argument('--odom-source', default=DEFAULT_ODOM_SOURCE, choices=['exact', 'rigid'],
                   help="the odometry to calibrate (the estimator's odom_source): the rigid fit "
                        "over the hind paws and the forearm contacts (needs the front legs' "
                        "joint_states) or the hind feet's exact variant (default %(default)s)")
    p.add_argument('--no-cross', dest='cross', action='store_false',
                   help='fit only per-axis gains, not the cross terms y from x, x from y, '
                        'theta from y (a gait that crabs or turns while walking sideways)')
    p.add_argument('--no-slip-table', dest='table', action='store_false',
                   help="no slip table (each calibration walk's remaining error, added near "
                        "its executed request). With both, the simulated ERS-7 walks "
                        "straight within 1.2 %% of the path (bench odometry)")
    p.add_argument('--seconds', type=float, default=8.0, help='length of each walk (s)')
    p.add_argument('--out', type=Path, default=None,
                   help='calibration file (default: odometry_<gait>.yaml in the cwd)')
    p.add_argument('--walks', type=Path, default=None, metavar='FILE',
                   help="calibrate from a real robot's measured walks (step logs and where it "
                        "ended, see above) instead of simulated ones")


#: the largest seed (the simulator's noise generator takes 32-bit seeds everywhere)
MAX_SEED = 2 ** 32 - 1
#: the longest calibration walk, s
MAX_SECONDS = 600.0


@dataclass(frozen=True)
class Checked:
    """What ``aibo-gait calibrate-odometry`` works on, read and checked before any walk: the
    gait (simulated walks) or the measured walks (``--walks``: labels, walks, unreadable log
    lines), and the calibration file to write."""

    gait: Any = None
    walks: tuple[dict[str, str], list, list[str]] | None = None
    out: Path | None = None


def check(args: argparse.Namespace) -> Checked:
    """Every check of ``aibo-gait calibrate-odometry`` before a walk starts: the seeds, the
    walks' length, the gait file or the walks file and its step logs, the output folder. A
    one-line AiboGaitError when one does not fit."""
    from aibo_gait_ros.core.odometry.walks import load_walks
    from aibo_gait_ros.core.paths import default_gait
    from aibo_gait_ros.core.schema import load_gait
    out_dir = (args.out.parent if args.out is not None else Path.cwd())
    if args.out is not None and (args.out.is_dir() or not out_dir.is_dir()):
        raise AiboGaitError(f'--out {path_text(args.out)}: not a file in an existing folder')
    if args.walks is not None:
        labels, walks, problems = load_walks(args.walks)
        gait = labels['gait'] or (args.gait.stem if args.gait else 'gait')
        return Checked(walks=(labels, walks, problems),
                       out=args.out or Path(f'odometry_{gait}.yaml'))
    if not 2.0 < args.seconds <= MAX_SECONDS:
        raise AiboGaitError(f'--seconds must be in (2, {MAX_SECONDS:g}] (1 s is skipped), got '
                            f'{args.seconds:g}')
    bad = [s for s in args.seeds if not 0 <= s <= MAX_SEED]
    if bad:
        raise AiboGaitError(f'--seeds must be in [0, {MAX_SEED}], got {bad[0]}')
    if len(set(args.seeds)) != len(args.seeds) or len(args.seeds) > 100:
        raise AiboGaitError('--seeds must be at most 100 different seeds')
    gait = load_gait(args.gait or default_gait(args.robot))
    return Checked(gait=gait, out=args.out or Path(f'odometry_{gait.gait_id}.yaml'))


def _run_walks(args: argparse.Namespace, checked: Checked) -> int:
    import numpy as np

    from aibo_gait_ros.core.odometry.calibration import save_calibration
    from aibo_gait_ros.core.odometry.pose import linear_calibration
    from aibo_gait_ros.core.odometry.walks import calibrate_from_walks, walk_samples
    labels, walks, problems = checked.walks  # type: ignore[misc]
    for line in problems:
        print(f'aibo-gait calibrate-odometry: {line}', file=sys.stderr)
    try:
        robot = labels['robot'] or args.robot
        gait = labels['gait'] or (args.gait.stem if args.gait else 'gait')
        cal = calibrate_from_walks(walks, robot=robot, gait=gait, odom_source=args.odom_source,
                                   heading_source=args.heading_source, cross=args.cross,
                                   table=args.table,
                                   truth=f'{len(walks)} measured walks ({args.walks.name})')
        out = save_calibration(cal, checked.out)  # type: ignore[arg-type]
    except AiboGaitError as exc:
        print(f'aibo-gait calibrate-odometry: {exc}', file=sys.stderr)
        return 2
    cfg = cal.apply()
    print(f'{gait} on {robot}: {len(walks)} walks, {cal.steps} steps; gains '
          f'{" ".join(f"{v:.3f}" for v in cal.scale)}, cross terms '
          f'{" ".join(f"{v:+.3f}" for v in cal.cross)}, {len(cal.slip_table)} slip-table '
          f'entries ({args.odom_source})')
    print('each walk, mean twist (x m/s, y m/s, theta rad/s): measured -> with the gains and '
          'cross terms | truth (the slip table holds the rest)')
    for w in walks:
        mean, _ = walk_samples(w, odom_source=args.odom_source)
        m, t = mean['measured'][0], mean['truth'][0]
        c = linear_calibration(cfg, m)
        fmt = (lambda v: ' '.join(f'{x:+.3f}' for x in np.asarray(v)))
        print(f'  {w.name}: {fmt(m)} -> {fmt(c)} | {fmt(t)}')
    print(f'wrote {out}')
    return 0


def run(args: argparse.Namespace) -> int:
    try:
        checked = check(args)
    except AiboGaitError as exc:
        print(f'aibo-gait calibrate-odometry: {exc}', file=sys.stderr)
        return 2
    if args.walks is not None:
        return _run_walks(args, checked)
    from aibo_gait_ros.bench.odometry import evaluate_trial
    from aibo_gait_ros.core.odometry.calibration import MOTIONS, save_calibration
    from aibo_gait_ros.core.trial.calibration import calibrate, calibration_walks
    gait = checked.gait
    try:
        cal = calibrate(args.robot, gait, seeds=args.seeds, seconds=args.seconds,
                        odom_source=args.odom_source, heading_source=args.heading_source,
                        cross=args.cross, table=args.table)
        out = save_calibration(cal, checked.out)  # type: ignore[arg-type]
        held = next(s for s in range(0, 1000) if s not in args.seeds)
        checks = calibration_walks(args.robot, gait, seeds=[held], seconds=args.seconds)
    except AiboGaitError as exc:
        print(f'aibo-gait calibrate-odometry: {exc}', file=sys.stderr)
        return 2
    std = [math.sqrt(v) for v in cal.twist_variance]
    print(f'{gait.gait_id} on {args.robot}: {cal.steps} steps; gains x {cal.scale[0]:.3f} '
          f'y {cal.scale[1]:.3f} theta {cal.scale[2]:.3f}, executed theta '
          f'{cal.executed_turn_gain:.3f} (heading {cal.heading_source}); cross terms '
          f'{" ".join(f"{v:+.3f}" for v in cal.cross)}, {len(cal.slip_table)} slip-table '
          f'entries ({args.odom_source}); '
          f'step noise {std[0]:.3f} m/s, {std[1]:.3f} m/s, {std[2]:.3f} rad/s')
    print(f'held-out seed {held}, distance error % of path (uncalibrated -> calibrated):')
    for motion, trial in zip(MOTIONS, checks):
        r = evaluate_trial(trial, cals={'calibrated': cal})
        if r.get('steps', 0) == 0:
            continue
        print(f'  request {motion[0]:+.2f}x {motion[1]:+.2f}y {motion[2]:+.1f}rad/s: '
              f'{r[args.odom_source]["distance_error_pct"]:5.1f} -> '
              f'{r["calibrated"]["distance_error_pct"]:5.1f}')
    print(f'wrote {out}')
    return 0
