"""The learn loop: the node graph as processes, live progress, the final re-walk, the report.

Every node runs as its own process (what ``ros2 run`` starts), with a parameter file per node
under ``<out_dir>/params/``. The loop watches ``history.csv`` until the budget is told, shows
one progress line per evaluation, then re-walks the start and the best gait on fresh seeds
(without ROS) and writes ``summary.json`` and ``report.md`` with plots. A node that dies is
restarted and the run goes on; Ctrl-C, SIGTERM and SIGHUP stop every node cleanly with the
checkpoint kept.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

from aibo_gait_ros.core.evolution.run_files import read_history, told, write_atomic
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.requests import make_scenario
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.core.trial.walk import evaluate_gait
from aibo_gait_ros.learn.graph import build_graph, robot_namespaces
from aibo_gait_ros.learn.monitor import LearnMonitor
from aibo_gait_ros.learn.options import OPTIONS_FILE, LearnOptions
from aibo_gait_ros.learn.report import write_report
from aibo_gait_ros.learn.supervisor import Supervisor, SupervisorError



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
        runs = [evaluate_gait(opts.robot, gait, seconds=10.0, request=request, seed=s,
                              fitness_odometry=opts.fitness_odometry)
                for s in seeds]
        xs = [r['speed_ground_truth']['x'] for r in runs]
        result[name] = {'gait_id': gait.gait_id, 'speed_x': xs,
                        'mean_speed_x': sum(xs) / len(xs), 'fell': [r['fell'] for r in runs],
                        'vibration': [r['vibration'] for r in runs],
                        'fitness': [r.get('fitness') for r in runs]}
    result['speedup'] = (result['best']['mean_speed_x'] / result['start']['mean_speed_x']
                         if result['start']['mean_speed_x'] > 0 else math.nan)
    return result


def learn(opts: LearnOptions) -> int:
    """Run the learn graph for ``opts`` (its ``out_dir`` made and holding ``learn.json``) to its
    budget, then the final re-walk and the report; the exit code of ``aibo-gait learn``."""
    out = Path(opts.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / OPTIONS_FILE, json.dumps(dataclasses.asdict(opts), indent=2) + '\n')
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
        # the run would go on
        stop_requested.append(signum)
        raise KeyboardInterrupt
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_stop)
    print(f'aibo-gait learn: {len(specs)} nodes, {opts.robots} simulated {opts.robot}, '
          f'scenario {opts.scenario}, optimizer {opts.optimizer}, '
          f'{opts.max_evaluations} evaluations -> {out}', flush=True)
    print(f'  DDS: ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} '
          f'discovery {os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}', flush=True)
    monitor = LearnMonitor(robot_namespaces(opts.robots), out,
                           domain_id=int(os.environ['ROS_DOMAIN_ID']))
    monitor.start()
    progress = Progress(opts.max_evaluations)
    history = out / 'history.csv'
    wall0 = time.monotonic()
    interrupted = False
    try:
        sup.start()
        while not stop_requested:
            sup.poll()
            rows = read_history(history)
            progress.update(rows, monitor.truth_for, events[-1] if events else '')
            if evaluations_done(rows) >= opts.max_evaluations:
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
    if opts.final:
        print('aibo-gait learn: re-evaluating the start and the best gait on fresh seeds ...',
              flush=True)
        summary['final'] = final_evaluation(opts, out, opts.final_repeats)
    write_atomic(out / 'summary.json', json.dumps(summary, indent=2) + '\n')
    if opts.final:
        write_report(out)
        fin = summary['final']
        if 'best' in fin:
            print(f'aibo-gait learn: start {fin["start"]["mean_speed_x"]:.3f} m/s -> best '
                  f'{fin["best"]["mean_speed_x"]:.3f} m/s (x{fin["speedup"]:.2f}), '
                  f'{len(rows)} evaluations in {_fmt_time(wall)}; report: {out / "report.md"}')
    return 0
