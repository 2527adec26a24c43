"""The learn loop: the node graph as processes, live progress, the final re-walk, the report.

Every node runs as its own process (what ``ros2 run`` starts), with a parameter file per node
under ``<out_dir>/params/``. The loop watches ``history.csv`` until the budget is told, shows
one progress line per evaluation, then re-walks the start and the best gait on fresh seeds
(without ROS) and writes ``summary.json`` and ``report.md`` with plots. A node that dies is
restarted and the run goes on; Ctrl-C, SIGTERM and SIGHUP stop every node cleanly with the
checkpoint kept.

On several machines each runs a part of the graph (``LearnOptions.part``): the manager part
is this loop with the evolution manager alone, so the results live on its machine; a robots
part (:func:`serve_robots`) starts its robots' nodes once the manager is heard and stops them
when the manager's status reports the budget reached.
"""
from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Collection

from aibo_gait_ros.core.evolution.run_files import read_history, told, write_atomic
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.requests import make_scenario
from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.core.trial.walk import evaluate_gait
from aibo_gait_ros.learn.graph import build_graph, graph_part, robot_namespaces
from aibo_gait_ros.learn.monitor import LearnMonitor
from aibo_gait_ros.learn.options import OPTIONS_FILE, LearnOptions
from aibo_gait_ros.learn.report import write_report
from aibo_gait_ros.learn.supervisor import Supervisor, SupervisorError

#: held (flock) by aibo-gait learn in its results folder: one run per folder at a time
LOCK_FILE = 'learn.lock'
#: s without a publisher of evolution/status after which a robots part takes the manager for
#: gone (its supervisor restarts a manager that died within a few seconds)
MANAGER_GONE = 10.0
#: s a manager part keeps the manager up after the budget, until its final status is out and
#: the robots' walking engines have left (they stop on that status)
ROBOTS_LEAVE = 15.0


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


def dds_line(picked: Collection[str] = ()) -> str:
    """The DDS settings the run's processes get; ``picked``: the variables the CLI chose
    because the user had not (cli.ensure_local_dds), with FASTRTPS_DEFAULT_PROFILES_FILE
    when the loopback profile binds every DDS socket to 127.0.0.1 (cli.apply_loopback_profile;
    discovery LOCALHOST is then carried out by the profile)."""
    domain = os.environ.get('ROS_DOMAIN_ID')
    loopback = 'FASTRTPS_DEFAULT_PROFILES_FILE' in picked
    scope = 'LOCALHOST' if loopback else os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    return (f'  DDS: ROS_DOMAIN_ID={domain}'
            + (' (picked for this run)' if 'ROS_DOMAIN_ID' in picked else '')
            + f', discovery {scope}'
            + (' (the default: this machine only)'
               if 'ROS_AUTOMATIC_DISCOVERY_RANGE' in picked else '')
            + (f', sockets on 127.0.0.1 only ({os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]})'
               if loopback else ''))


def learn(opts: LearnOptions, *, picked: Collection[str] = ()) -> int:
    """Run this machine's part of the learn graph for ``opts`` (its ``out_dir`` made and
    holding ``learn.json``): the whole graph or the manager part to the budget, then the final
    re-walk and the report; a robots part until the manager reports the budget reached. The
    exit code of ``aibo-gait learn``; ``picked`` as for :func:`dds_line`. The folder is
    locked (LOCK_FILE) while it runs: a second learn in it is refused."""
    if opts.initial_gait:                # checked before any node starts, not by six crashes
        try:
            load_gait(opts.initial_gait)
        except AiboGaitError as exc:
            print(f'aibo-gait learn: --initial-gait: {exc}', file=sys.stderr)
            return 2
    out = Path(opts.out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = lock_folder(out)
        if lock is None:
            print(f'aibo-gait learn: {out} is in use by another aibo-gait learn '
                  f'(pid {(out / LOCK_FILE).read_text().strip() or "?"}); one run per folder',
                  file=sys.stderr)
            return 2
        write_atomic(out / OPTIONS_FILE, json.dumps(dataclasses.asdict(opts), indent=2) + '\n')
    except OSError as exc:
        print(f'aibo-gait learn: cannot write the results folder {out}: {exc.strerror or exc}',
              file=sys.stderr)
        return 2
    try:
        return _learn(opts, out, picked)
    finally:
        lock.close()


def lock_folder(out: Path):
    """An exclusive lock on ``out``'s LOCK_FILE (holding this process's pid) for as long as
    the returned file stays open, or None if another process holds it. The kernel drops the
    lock when its holder dies, even by kill -9."""
    f = open(out / LOCK_FILE, 'a+')
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        return None
    f.seek(0)
    f.truncate()
    f.write(f'{os.getpid()}\n')
    f.flush()
    return f


def _learn(opts: LearnOptions, out: Path, picked: Collection[str]) -> int:
    specs = graph_part(build_graph(opts, monitor=True), opts)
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
    part = '' if opts.part == 'all' else f'part {opts.part}: '
    print(f'aibo-gait learn: {part}{len(specs)} nodes, {opts.robots} simulated {opts.robot}, '
          f'scenario {opts.scenario}, optimizer {opts.optimizer}, '
          f'{opts.max_evaluations} evaluations -> {out}', flush=True)
    print(dds_line(picked), flush=True)
    if opts.part != 'all' and ('FASTRTPS_DEFAULT_PROFILES_FILE' in picked or os.environ.get(
            'ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'):
        print('  discovery LOCALHOST: only parts on this machine meet; on several '
              'machines set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET', flush=True)
    if not opts.runs_manager:
        return serve_robots(opts, sup, stop_requested)
    if opts.part == 'manager':
        print(f'  the robots run elsewhere: aibo-gait learn --part robots (or robot1..robotK) '
              f'with the same options and ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")}',
              flush=True)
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
        if opts.part == 'manager' and not stop_requested:
            robots_leave(monitor, opts)
        interrupted = bool(stop_requested)
    except KeyboardInterrupt:
        interrupted = True
    except AiboGaitError as exc:      # a node's configuration error, a damaged history.csv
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


def robots_leave(monitor: LearnMonitor, opts: LearnOptions) -> None:
    """Wait (up to ROBOTS_LEAVE s) until the manager's status shows the budget reached and no
    walking engine subscribes to gait_parameters any more.

    The history row of the last evaluation is written before the manager publishes the status
    that tells the robots parts to stop, and the manager republishes it every second while it
    runs: stopped at once, it could take the final status with it (seen as a robots part
    waiting for a manager that had left).
    """
    topics = [f'/{ns}/gait_parameters' if ns else '/gait_parameters'
              for ns in robot_namespaces(opts.robots)]
    deadline = time.monotonic() + ROBOTS_LEAVE
    while time.monotonic() < deadline:
        status = monitor.status
        if (status is not None and status.evaluations >= opts.max_evaluations
                and not any(monitor.node.count_subscribers(t) for t in topics)):
            return
        time.sleep(0.2)


def serve_robots(opts: LearnOptions, sup: Supervisor, stop_requested: list[int]) -> int:
    """A robots part: wait for the evolution manager's status, start the robot nodes, print
    the manager's progress, stop them when it reports the budget reached (exit 0), when no
    manager has published its status for MANAGER_GONE s (1), or on a signal (130).

    The nodes start only once the manager is heard because the fitness assessor's start-up
    gate waits for the manager's subscription, and a gate shut for ``gate_timeout`` s ends
    the node (a restart the supervisor counts): started first, the robots would use up their
    restarts while the other machine is being set up. Ground truth of these robots goes to
    this machine's ``ground_truth.csv``; the manager's machine records it as well.
    """
    out = Path(opts.out_dir)
    monitor = LearnMonitor(list(dict.fromkeys(m.spec.namespace for m in sup.nodes)), out,
                           domain_id=int(os.environ['ROS_DOMAIN_ID']))
    monitor.start()
    print('  waiting for the evolution manager (evolution/status) ...', flush=True)
    code = 130
    try:
        while not stop_requested and monitor.status is None:
            time.sleep(0.2)
        if stop_requested:
            raise KeyboardInterrupt
        if monitor.status.evaluations < opts.max_evaluations:
            print(f'  evolution manager heard: starting {len(sup.nodes)} nodes', flush=True)
            sup.start()
        heard, shown = time.monotonic(), -1
        while not stop_requested:
            sup.poll()
            status = monitor.status
            now = time.monotonic()
            if monitor.node.count_publishers('/evolution/status'):
                heard = now
            if status.evaluations != shown:
                shown = status.evaluations
                best = status.best_fitness
                print(f'gen {status.generation}  eval {status.evaluations}/'
                      f'{opts.max_evaluations}  best f={"-" if math.isnan(best) else f"{best:.3g}"}'
                      f'  (evolution manager)', flush=True)
            if status.evaluations >= opts.max_evaluations:
                print(f'aibo-gait learn: the evolution manager reports the budget of '
                      f'{opts.max_evaluations} evaluations reached; stopping the robot nodes',
                      flush=True)
                code = 0
                break
            if now - heard > MANAGER_GONE:
                print(f'aibo-gait learn: the evolution manager left after {status.evaluations} '
                      f'of {opts.max_evaluations} evaluations; stopping the robot nodes',
                      file=sys.stderr, flush=True)
                code = 1
                break
            time.sleep(0.5)
    except KeyboardInterrupt:
        print('aibo-gait learn: interrupted; stopping the robot nodes', flush=True)
        code = 130
    except SupervisorError as exc:
        print(f'aibo-gait learn: {exc}', file=sys.stderr)
        code = 1
    finally:
        sup.stop()
        monitor.close()
    return code
