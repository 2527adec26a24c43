"""The evolution manager: proposes individuals to the robots, collects their fitness, learns."""
from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from builtin_interfaces.msg import Time

from aibo_gait_ros.conversions import (float_to_stamp, genes_to_gait_msg, msg_to_report,
                                       stamp_to_float, status_to_msg)
from aibo_gait_ros.core.manager import (
    EvolutionManager, ManagerError, ManagerSettings, RunFiles, build_optimizer, seed_genes,
)
from aibo_gait_ros.core.optimizers import optimizer_from_state
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import load_gait, load_schema
from aibo_gait_ros.msg import EvolutionStatus, FitnessReport, GaitParameters
from aibo_gait_ros.nodes._common import latched_qos, reliable_qos, run_node

DEFAULT_GAITS = {'ers7': 'ers7_initial.yaml', 'ers210': 'ers210_table1_initial.yaml'}


def _topic(ns: str, name: str) -> str:
    return f'{ns.rstrip("/")}/{name}' if ns else name


class EvolutionManagerNode(Node):
    """Runs the optimizer against one or several robots (core.manager does the bookkeeping).

    Parameters:
        executor (str, 'single_threaded'): ``events`` spins the node on rclpy's
            EventsExecutor (nodes/_common.py).
        run_id (str, ''): first part of every gait id; '' = ``run-<local date-time>`` (on resume:
            the checkpoint's).
        optimizer (str, 'paper'): ``paper`` (Röfer 2004), ``cmaes``, ``one_plus_one``,
            ``kohl_stone``, ``random`` (core.optimizers).
        seed (int, 0): seeds the optimizer's random generator.
        population_size (int, 15): population (paper), λ (cmaes), policies per iteration
            (kohl_stone), batch size (random); unused by one_plus_one.
        optimizer_options (str, '{}'): JSON object of further settings of the optimizer's
            settings dataclass, e.g. ``{"include_seed": true}`` (on the command line quote it
            for YAML: ``-p optimizer_options:='{"include_seed": true}'``).
        reevaluation (str, ''): JSON object of ReEvaluationSettings to wrap the optimizer in the
            re-evaluation wrapper ('' = none), e.g. ``{"top_k": 3}``.
        robot (str, 'ers7'): robot model: default initial gait, written into best_gait.yaml.
        initial_gait (str, ''): gait YAML the population is created from; '' = the robot's
            starting gait in config/gaits/.
        seed_from (str, ''): an earlier run's best_gait.yaml or results directory; its best
            individual replaces initial_gait (the paper's "battery empty" procedure).
        robots (str[], ['']): robot namespaces; '' = the node's own namespace.
        out_dir (str, ''): results directory; '' = ``aibo_gait_results/<run_id>``.
        resume (bool, false): continue from ``out_dir``'s checkpoint.json (a fresh start, with a
            warning, if there is none). Without it an existing checkpoint is refused.
        max_evaluations (int, 0): evaluation budget; when reached the final files are written,
            "done" is logged and status keeps being published; 0 = no limit.
        timeout (float, 120.0): s on the steady clock without a usable report after which an
            attempt fails and its individual is re-queued (generous: pauses and too-slow
            stretches only make an assessment longer).
        max_attempts (int, 5): failed attempts (invalid reports, timeouts) of one individual
            before it is told the floor fitness 5e-324.
        status_period (float, 1.0): s between status messages (steady clock).
        handoff_delay (float, 1.0): s of the robot's sim time after a fitness report at which
            the next individual takes over (GaitParameters.header.stamp = report stamp + this;
            a zero stamp before the robot's first report): deterministic gait switches.
        max_evaluations, timeout and max_attempts may be changed while running (e.g. a larger
        budget); every other parameter is fixed for a run.

    Publishes:
        <ns>/gait_parameters (aibo_gait_ros/GaitParameters): per robot, the individual to walk,
            id ``<run>/g<generation>/i<individual>/a<attempt>``; reliable, transient local,
            depth 1. An attempt's timeout runs only while the topic has a subscriber.
        evolution/status (aibo_gait_ros/EvolutionStatus): generation, evaluations, best so far,
            the current generation's fitness (NaN where not told); transient local, depth 1.

    Subscribes:
        <ns>/fitness (aibo_gait_ros/FitnessReport): per robot; reliable, depth 50. Reports with
            unknown or closed ids, NaN fitness or duplicates are logged and ignored.

    Files (out_dir): history.csv, checkpoint.json, best_gait.yaml (core.manager).
    """

    def __init__(self, **kw) -> None:
        super().__init__('evolution_manager', **kw)
        p = self.declare_parameter
        run_id = str(p('run_id', '').value)
        name = str(p('optimizer', 'paper').value)
        seed = int(p('seed', 0).value)
        population = int(p('population_size', 15).value)
        options = self._json_param('optimizer_options', str(p('optimizer_options', '{}').value))
        reeval_text = str(p('reevaluation', '').value)
        reevaluation = self._json_param('reevaluation', reeval_text) if reeval_text else None
        self.robot_model = str(p('robot', 'ers7').value)
        initial = str(p('initial_gait', '').value)
        seed_from = str(p('seed_from', '').value)
        robots = tuple(str(r) for r in p('robots', ['']).value)
        out_dir = str(p('out_dir', '').value)
        resume = bool(p('resume', False).value)
        budget = int(p('max_evaluations', 0).value)
        timeout = float(p('timeout', 120.0).value)
        max_attempts = int(p('max_attempts', 5).value)
        status_period = float(p('status_period', 1.0).value)
        self._handoff_delay = float(p('handoff_delay', 1.0).value)
        self._robot_time: dict[str, float] = {}
        if not status_period > 0:
            raise ManagerError(f'status_period must be > 0 s, got {status_period}')

        self.schema = load_schema()
        log = self.get_logger()
        if not run_id and not (resume and out_dir):
            run_id = time.strftime('run-%Y%m%d-%H%M%S')
        directory = Path(out_dir) if out_dir else Path('aibo_gait_results') / run_id
        self.files = RunFiles(directory, self.schema.names)
        abandoned: list[str] = []
        if resume and self.files.has_checkpoint():
            data = self.files.load_checkpoint()
            saved_run = data['manager']['settings']['run_id']
            if run_id and run_id != saved_run:
                raise ManagerError(f'{directory} holds run {saved_run!r}, not {run_id!r}')
            run_id = saved_run
            settings = ManagerSettings(run_id=run_id, robots=robots, timeout=timeout,
                                       max_attempts=max_attempts,
                                       max_evaluations=budget if budget > 0 else None)
            self.core, abandoned = EvolutionManager.from_checkpoint(
                data, optimizer_from_state(data['optimizer']), settings)
            log.info(f'resumed run {run_id} from {self.files.checkpoint_path}: generation '
                     f'{self.core.generation}, {self.core.evaluations} evaluations, '
                     f'{self.core.history_rows} history rows; abandoned in flight: '
                     f'{", ".join(abandoned) or "none"}')
        else:
            if self.files.has_checkpoint():
                raise ManagerError(f'{self.files.checkpoint_path} exists: pass resume:=true to '
                                   f'continue that run, or another out_dir')
            if resume:
                log.warning(f'resume requested but {self.files.checkpoint_path} does not exist: '
                            f'starting a new run')
            run_id = run_id or time.strftime('run-%Y%m%d-%H%M%S')
            if seed_from:
                x0, source = seed_genes(seed_from, self.schema)
            else:
                path = Path(initial) if initial else (
                    config_dir() / 'gaits' / DEFAULT_GAITS.get(self.robot_model, 'ers7_initial.yaml'))
                x0, source = load_gait(path, self.schema).as_array(self.schema), str(path)
            optimizer = build_optimizer(name, x0, self.schema, seed=seed,
                                        population_size=population, options=options,
                                        reevaluation=reevaluation)
            settings = ManagerSettings(run_id=run_id, robots=robots, timeout=timeout,
                                       max_attempts=max_attempts,
                                       max_evaluations=budget if budget > 0 else None)
            self.core = EvolutionManager(optimizer, settings, self.schema.names)
            self.files.start()
            self.files.write_checkpoint(self.core)
            log.info(f'new run {run_id}: optimizer {name} (seed {seed}, population {population}) '
                     f'from {source}; robots {[r or "." for r in robots]}; results in {directory}')
        self.run_id = run_id
        self._done_logged = False
        self._connected: dict[str, bool] = {}
        # read by run_node (nodes/_common.py); declared here, before the callback below
        # that keeps every other parameter fixed for a run
        p('executor', 'single_threaded')
        self.add_on_set_parameters_callback(self._on_set)

        self._gait_pubs = {r: self.create_publisher(GaitParameters, _topic(r, 'gait_parameters'),
                                                    latched_qos()) for r in robots}
        self._status_pub = self.create_publisher(EvolutionStatus, 'evolution/status', latched_qos())
        for r in robots:
            self.create_subscription(FitnessReport, _topic(r, 'fitness'),
                                     lambda msg, robot=r: self._on_fitness(robot, msg),
                                     reliable_qos(50))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(1.0, max(0.05, timeout / 20.0)), self._check_timeouts, clock=steady)
        self.create_timer(status_period, self._publish_status, clock=steady)
        self._advance()

    def _on_set(self, params) -> SetParametersResult:
        """max_evaluations, timeout and max_attempts may change while running; the rest is
        fixed for a run (restart with resume:=true to change it)."""
        changes = {}
        for prm in params:
            if prm.name == 'max_evaluations':
                changes['max_evaluations'] = int(prm.value) if int(prm.value) > 0 else None
            elif prm.name in ('timeout', 'max_attempts'):
                changes[prm.name] = type(getattr(self.core.settings, prm.name))(prm.value)
            else:
                return SetParametersResult(successful=False, reason=(
                    f'{prm.name} is fixed for a run; restart with resume:=true to change it'))
        try:
            settings = dataclasses.replace(self.core.settings, **changes)
        except ManagerError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.core.settings = settings
        if changes:
            self._done_logged = False
            self.get_logger().info(f'settings changed: {changes}')
            self._advance()
        return SetParametersResult(successful=True)

    def _json_param(self, name: str, text: str) -> dict:
        try:
            value = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ManagerError(f'parameter {name} is not JSON: {exc}') from None
        if not isinstance(value, dict):
            raise ManagerError(f'parameter {name} must be a JSON object, got {text!r}')
        return value

    # ------------------------------------------------------------------ events
    def _on_fitness(self, robot: str, msg: FitnessReport) -> None:
        # The robot's sim time at the report: the next individual takes over handoff_delay
        # later (the engine switches at the first step start from the message's stamp), so
        # a learning run switches gaits at the same sim time in every run.
        t = stamp_to_float(msg.header.stamp)
        self._robot_time[robot] = max(t, self._robot_time.get(robot, 0.0))
        # A Ctrl-C may interrupt this callback between telling the optimizer and writing the
        # history row: then close() must not checkpoint that half-done state (the checkpoint
        # after the previous event is consistent with the history).
        self._busy = True
        out = self.core.on_report(robot, msg_to_report(msg), wall=time.time())
        self._handle(out)
        if out.finished:
            self._advance()
        self._busy = False

    def _check_timeouts(self) -> None:
        now = time.monotonic()
        for robot, pub in self._gait_pubs.items():
            # no walking engine subscribed yet: the attempt has not started, its timeout neither
            connected = pub.get_subscription_count() > 0
            if not connected:
                self.core.restart_clock(robot, now)
            if connected != self._connected.get(robot):
                self._connected[robot] = connected
                # two calls: rclpy refuses one call site logging at two severities
                if connected:
                    self.get_logger().info(f'[{robot or "."}] gait_parameters: subscribed')
                else:
                    self.get_logger().warning(f'[{robot or "."}] gait_parameters: no subscriber; '
                                              f'timeouts wait for one')
        outs = self.core.check_timeouts(now, wall=time.time())
        for out in outs:
            self._handle(out)
        if outs:
            self._advance()

    def _handle(self, out) -> None:
        log = self.get_logger()
        where = f'[{out.robot or "."}] {out.gait_id}'
        if out.kind == 'ignored':
            log.warning(f'{where}: report ignored: {out.reason}')
            return
        self.files.append_history(out.row)
        if out.kind == 'told':
            best = self.core.result()
            log.info(f'{where}: fitness {float(out.row["fitness"]):.6g} '
                     f'(evaluation {self.core.evaluations}, generation {self.core.generation}, '
                     f'best {best.fitness:.6g})')
        elif out.kind == 'floor':
            log.error(f'{where}: {out.reason}')
        else:
            log.warning(f'{where}: {out.reason}')
        if out.best_changed:
            self.files.write_best(self.core.result(), run_id=self.run_id, robot=self.robot_model,
                                  schema=self.schema)

    def _advance(self) -> None:
        """Dispatch to free robots, checkpoint (before publishing: ids never repeat), publish."""
        attempts = self.core.dispatch(time.monotonic())
        self.files.write_checkpoint(self.core)
        for a in attempts:
            t = self._robot_time.get(a.robot)
            take_over = float_to_stamp(t + self._handoff_delay) if t is not None else Time()
            self._gait_pubs[a.robot].publish(genes_to_gait_msg(
                a.genes, a.gait_id, self.schema, stamp=take_over))
            self.get_logger().info(f'[{a.robot or "."}] dispatched {a.gait_id}')
        self._publish_status()
        if self.core.done and not self._done_logged:
            self._done_logged = True
            self.files.write_best(self.core.result(), run_id=self.run_id, robot=self.robot_model,
                                  schema=self.schema)
            res = self.core.result()
            self.get_logger().info(
                f'done: {self.core.evaluations} evaluations, {self.core.generation} generations, '
                f'best fitness {res.fitness:.6g} ({self.run_id}/{res.key}); '
                f'{self.files.best_path}')

    def _publish_status(self) -> None:
        self._status_pub.publish(status_to_msg(self.core.status(), self.schema,
                                               stamp=self.get_clock().now().to_msg()))

    def close(self) -> None:
        """On shutdown: a last checkpoint, unless a report's handling was cut off half-way
        (the state is consistent after every completed event anyway)."""
        core = getattr(self, 'core', None)
        if core is not None and not getattr(self, '_busy', False):
            self.files.write_checkpoint(core)


def main(args=None) -> int:
    return run_node(EvolutionManagerNode, args)


if __name__ == '__main__':
    sys.exit(main())
