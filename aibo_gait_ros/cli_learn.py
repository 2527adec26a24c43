"""aibo-gait learn: start the whole node graph, learn a faster gait, write a results folder.

Every node runs as its own process (what ``ros2 run`` starts), with a parameter file per node
under ``<out>/params/``. On the embedded default — simulated ERS-7, walking forward as fast as
possible, the paper's algorithm, accelerated clock — it learns for ``--evaluations``
evaluations, shows live progress, then re-evaluates the start and the best gait on fresh seeds
(without ROS) and writes ``report.md`` with plots. A node that dies is restarted and the run
continues; Ctrl-C shuts everything down with the checkpoint kept: ``--resume DIR`` continues.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

from aibo_gait_ros.core.requests import SCENARIOS
from aibo_gait_ros.core.odometry import ODOMETRY_SOURCES
from aibo_gait_ros.graph import (EXECUTORS, FITNESS_ODOMETRY, LearnOptions, build_graph,
                                 robot_namespaces)
from aibo_gait_ros.report import read_history, told
from aibo_gait_ros.supervisor import Supervisor, SupervisorError

OPTIONS_FILE = 'learn.json'


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--robot', default='ers7', choices=['ers7', 'ers210'])
    p.add_argument('--scenario', default='forward', choices=sorted(SCENARIOS))
    p.add_argument('--optimizer', default='paper',
                   choices=['paper', 'cmaes', 'one_plus_one', 'kohl_stone', 'random'])
    p.add_argument('--evaluations', type=int, default=LearnOptions.evaluations,
                   help='evaluation budget (default %(default)s)')
    p.add_argument('--robots', type=int, default=1, help='simulated robots trained at once')
    p.add_argument('--realtime', action='store_true',
                   help='frames at wall-clock pace (as with a real robot)')
    p.add_argument('--out', type=Path, default=None,
                   help='results folder (default results/learn-<date-time>)')
    p.add_argument('--resume', type=Path, default=None, metavar='DIR',
                   help='continue the run in DIR from its checkpoint')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--initial-gait', default='', help='gait YAML to start from')
    p.add_argument('--population', type=int, default=15)
    p.add_argument('--restart-every', type=int, default=LearnOptions.restart_every, metavar='N',
                   help="optimizer paper: start a new evolution run from the best gait so far "
                        "every N generations, the paper's battery change (0 = never; "
                        "default %(default)s)")
    p.add_argument('--executor', default=LearnOptions.executor,
                   choices=list(EXECUTORS),
                   help="the robot nodes' rclpy executor: events (rclpy's EventsExecutor) needs "
                        "about half the CPU per sim second of single_threaded (bench graph: 0.78 "
                        "against 1.48 CPU s; default %(default)s)")
    p.add_argument('--fitness-odometry', default='', choices=list(ODOMETRY_SOURCES),
                   help="the odometry the fitness is computed from: swing is the paper's "
                        "swing-compensated hind feet; swing_forearm averages their x and y with "
                        "the front legs' cowling measurement, which ranks gaits better on the "
                        "simulated ERS-7 but is not the paper's method (default: "
                        + ', '.join(f'{r} {o}' for r, o in FITNESS_ODOMETRY.items()) + ')')
    p.add_argument('--no-ground-truth', action='store_true',
                   help='do not publish ground_truth/odom (learning never uses it)')
    field = p.add_mutually_exclusive_group()
    field.add_argument('--field', dest='field', action='store_true', default=False,
                       help="the paper's field protocol: the robot walks the 4.2 m field and is "
                            "picked up (back switch pressed) and turned at each end; every "
                            "interrupted assessment restarts, so a run takes about 1.7x as long")
    field.add_argument('--no-field', dest='field', action='store_false',
                       help='an endless carpet (the default)')
    p.add_argument('--no-final', action='store_true',
                   help='skip the final re-evaluation and report')
    p.add_argument('--final-repeats', type=int, default=3)


def _options(args: argparse.Namespace) -> tuple[LearnOptions, Path]:
    if args.resume is not None:
        out = args.resume.resolve()
        saved = out / OPTIONS_FILE
        if not saved.is_file():
            raise SystemExit(f'aibo-gait learn: {saved} not found: not a learn results folder')
        data = json.loads(saved.read_text())
        data.update(resume=True, out_dir=str(out))
        data.setdefault('fitness_odometry', 'swing')    # every run before session 7's option
        if args.evaluations != LearnOptions.evaluations:
            data['evaluations'] = args.evaluations
        return _checked(LearnOptions, data), out
    out = (args.out or Path('results') / time.strftime('learn-%Y%m%d-%H%M%S')).resolve()
    if (out / 'checkpoint.json').exists():
        raise SystemExit(f'aibo-gait learn: {out} holds a run already; use --resume {out}')
    opts = _checked(LearnOptions, dict(robot=args.robot, scenario=args.scenario, optimizer=args.optimizer,
                        evaluations=args.evaluations, robots=args.robots,
                        realtime=args.realtime, out_dir=str(out), seed=args.seed,
                        ground_truth=not args.no_ground_truth,
                        initial_gait=str(Path(args.initial_gait).resolve()) if args.initial_gait else '',
                        population=args.population, field_protocol=args.field,
                        restart_every=args.restart_every, executor=args.executor,
                        fitness_odometry=args.fitness_odometry))
    return opts, out


def _checked(cls, kw: dict):
    """``cls(**kw)``; a value it refuses ends ``aibo-gait learn`` with its one-line reason."""
    try:
        return cls(**kw)
    except ValueError as exc:
        raise SystemExit(f'aibo-gait learn: {exc}') from None


def evaluations_done(rows: list[dict[str, str]]) -> int:
    """The manager's own count of evaluations (the last row's), else the told rows."""
    try:
        return max(int(rows[-1]['evaluations']), len(told(rows)))
    except (IndexError, KeyError, ValueError):
        return len(told(rows))


def _fmt_time(s: float) -> str:
    s = max(0, int(s))
    return f'{s // 60}:{s % 60:02d}'


class Progress:
    """One status line, rewritten in place on a terminal, printed every few s otherwise."""

    def __init__(self, total: int, stream=sys.stdout) -> None:
        self.total, self.stream = total, stream
        self.tty = stream.isatty()
        self.t0 = time.monotonic()
        self.last_print = 0.0
        self.last_n = -1

    def update(self, rows: list[dict[str, str]], truth, note: str = '') -> None:
        done = told(rows)
        n = len(done)
        now = time.monotonic()
        if not self.tty and n == self.last_n and now - self.last_print < 10.0:
            return
        if self.tty and now - self.last_print < 0.5 and n == self.last_n:
            return
        self.last_print, self.last_n = now, n
        elapsed = now - self.t0
        line = f'eval {n}/{self.total}'
        if done:
            cur = done[-1]
            best = max(done, key=lambda r: float(r['fitness'] or 0.0))
            tr = truth(cur['gait_id'])
            tb = truth(best['gait_id'])
            line = (f'gen {cur["generation"]}  eval {n}/{self.total}  '
                    f'now f={float(cur["fitness"] or 0):.3g} '
                    f'odo {float(cur["measured_x"]):.3f} m/s'
                    + (f' truth {tr.speed[0]:.3f}' if tr else '')
                    + f'  best f={float(best["fitness"] or 0):.3g}'
                    + (f' truth {tb.speed[0]:.3f} m/s' if tb else ''))
            rate = elapsed / max(n, 1)
            line += f'  {_fmt_time(elapsed)} elapsed, ~{_fmt_time(rate * (self.total - n))} left'
        else:
            line += f'  {_fmt_time(elapsed)} elapsed (starting the graph)'
        if note:
            line += f'  [{note}]'
        if self.tty:
            self.stream.write('\r' + line[:160].ljust(160))
        else:
            self.stream.write(line + '\n')
        self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write('\n')


def final_evaluation(opts: LearnOptions, out: Path, repeats: int) -> dict:
    """Start and best gait re-evaluated on fresh seeds without ROS (ground-truth speeds)."""
    from aibo_gait_ros.core.paths import default_gait
    from aibo_gait_ros.core.evaluate import evaluate_gait
    from aibo_gait_ros.core.requests import make_scenario
    from aibo_gait_ros.core.schema import load_gait
    request = tuple(make_scenario(opts.scenario, robot=opts.robot).request(0.0).tolist())
    start = load_gait(opts.initial_gait or default_gait(opts.robot))
    best_path = out / 'best_gait.yaml'
    result: dict = {'request': request, 'repeats': repeats, 'seeds': []}
    if not best_path.is_file():
        return result
    best = load_gait(best_path)
    seeds = [10_001 + 17 * k + opts.seed for k in range(repeats)]
    result['seeds'] = seeds
    for name, gait in (('start', start), ('best', best)):
        runs = [evaluate_gait(opts.robot, gait, seconds=10.0, request=request, seed=s)
                for s in seeds]
        xs = [r['speed_ground_truth']['x'] for r in runs]
        result[name] = {'gait_id': gait.gait_id, 'speed_x': xs,
                        'mean_speed_x': sum(xs) / len(xs), 'fell': [r['fell'] for r in runs],
                        'vibration': [r['vibration'] for r in runs],
                        'fitness': [r.get('fitness') for r in runs]}
    result['speedup'] = (result['best']['mean_speed_x'] / result['start']['mean_speed_x']
                         if result['start']['mean_speed_x'] > 0 else math.nan)
    return result


def run(args: argparse.Namespace) -> int:
    opts, out = _options(args)
    out.mkdir(parents=True, exist_ok=True)
    (out / OPTIONS_FILE).write_text(json.dumps(dataclasses.asdict(opts), indent=2) + '\n')
    specs = build_graph(opts)
    events: list[str] = []

    def event(msg: str) -> None:
        events.append(msg)
        with open(out / 'supervisor.log', 'a') as f:
            f.write(f'{time.strftime("%H:%M:%S")} {msg}\n')

    sup = Supervisor(specs, out, on_event=event)

    stop_requested: list[int] = []

    def on_stop(signum, _frame):           # Ctrl-C, SIGTERM, SIGHUP: shut down cleanly
        # remembered as well as raised: a KeyboardInterrupt raised where Python ignores
        # exceptions (a __del__ run by the garbage collector) would otherwise be lost, and
        # the run would go on (seen once in the suite: a SIGINT that did not stop the run)
        stop_requested.append(signum)
        raise KeyboardInterrupt
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_stop)
    print(f'aibo-gait learn: {len(specs)} nodes, {opts.robots} simulated {opts.robot}, '
          f'scenario {opts.scenario}, optimizer {opts.optimizer}, '
          f'{opts.evaluations} evaluations -> {out}', flush=True)
    print(f'  DDS: ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} '
          f'discovery {os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}', flush=True)
    from aibo_gait_ros.monitor import LearnMonitor
    monitor = LearnMonitor(robot_namespaces(opts.robots), out,
                           domain_id=int(os.environ['ROS_DOMAIN_ID']))
    monitor.start()
    progress = Progress(opts.evaluations)
    history = out / 'history.csv'
    wall0 = time.monotonic()
    interrupted = False
    try:
        sup.start()
        while not stop_requested:
            sup.poll()
            rows = read_history(history)
            progress.update(rows, monitor.truth_for, events[-1] if events else '')
            if evaluations_done(rows) >= opts.evaluations:
                break
            time.sleep(0.5)
        interrupted = bool(stop_requested)
    except KeyboardInterrupt:
        interrupted = True
    except SupervisorError as exc:
        progress.finish()
        sup.stop()
        monitor.close()
        print(f'aibo-gait learn: {exc}', file=sys.stderr)
        return 1
    progress.finish()
    sup.stop()
    monitor.close()
    wall = time.monotonic() - wall0
    rows = told(read_history(history))
    if interrupted:
        print(f'aibo-gait learn: interrupted after {len(rows)} evaluations; checkpoint kept. '
              f'Continue with: aibo-gait learn --resume {out}')
        return 130
    summary = {'evaluations': len(rows), 'wall_seconds': wall, 'restarts': events}
    if not args.no_final:
        print('aibo-gait learn: re-evaluating the start and the best gait on fresh seeds ...',
              flush=True)
        summary['final'] = final_evaluation(opts, out, args.final_repeats)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if not args.no_final:
        from aibo_gait_ros.report import write_report
        write_report(out)
        fin = summary['final']
        if 'best' in fin:
            print(f'aibo-gait learn: start {fin["start"]["mean_speed_x"]:.3f} m/s -> best '
                  f'{fin["best"]["mean_speed_x"]:.3f} m/s (x{fin["speedup"]:.2f}), '
                  f'{len(rows)} evaluations in {_fmt_time(wall)}; report: {out / "report.md"}')
    return 0
