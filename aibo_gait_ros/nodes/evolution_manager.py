"""The evolution manager: proposes individuals to the robots, collects their fitness, learns."""
from __future__ import annotations

import dataclasses
import json
import sys
import time

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from aibo_gait_ros.conversions import (float_to_stamp, genes_to_gait_msg, msg_to_report,
                                       stamp_to_float, status_to_msg)
from aibo_gait_ros.core.errors import ManagerError
from aibo_gait_ros.core.evolution.registry import OPTIMIZERS
from aibo_gait_ros.core.evolution.run_start import RunRequest, open_run
from aibo_gait_ros.core.robot.config import ROBOT_NAMES
from aibo_gait_ros.core.schema import load_schema
from aibo_gait_ros.msg import EvolutionStatus, FitnessReport, GaitParameters
from aibo_gait_ros.nodes.common import EXECUTOR, latched_qos, reliable_qos, run_node
from aibo_gait_ros.nodes.parameters import Param, declare, documented

PARAMETERS = (
    EXECUTOR,
    Param('run_id', '',
          "first part of every gait id; '': run-<local date-time> (on resume: the checkpoint's)"),
    Param('optimizer', 'paper',
          "paper (Röfer 2004), cmaes, one_plus_one, kohl_stone or random (core.evolution)",
          choices=tuple(OPTIMIZERS)),
    Param('seed', 0, "seeds the optimizer's random generator", 0, 2**31 - 1),
    Param('population_size', 15,
          'population (paper), lambda (cmaes), policies per iteration (kohl_stone), batch size '
          '(random); unused by one_plus_one', 1, 10000),
    Param('optimizer_options', '{}',
          "JSON object of further settings of the optimizer's settings dataclass, e.g. "
          '{"include_seed": true}'),
    Param('reevaluation', '',
          "JSON object of the re-evaluation wrapper's settings, e.g. {\"top_k\": 3}; '': none"),
    Param('robot', 'ers7', 'robot model: its start gait, and the robot named in best_gait.yaml',
          choices=ROBOT_NAMES),
    Param('initial_gait', '',
          "gait YAML the population is created from; '': the robot's start gait in config/gaits/"),
    Param('seed_from', '',
          "an earlier run's best_gait.yaml or results directory: its best individual replaces "
          "initial_gait (the paper's battery-empty procedure); '': none"),
    Param('robots', [''], "robot namespaces; '': the node's own namespace"),
    Param('out_dir', '', "results directory; '': aibo_gait_results/<run_id>"),
    Param('resume', False,
          "continue from out_dir's checkpoint.json (a new run, with a warning, if there is none); "
          'without it an existing checkpoint is refused'),
    Param('max_evaluations', 0,
          'evaluation budget: once reached the final files are written and "done" is logged; '
          '0: no limit (changeable while running)', 0, 10**9),
    Param('timeout', 120.0,
          's on the steady clock without a usable report after which an attempt fails and its '
          'individual is re-queued (changeable while running)', 0.001, 86400.0),
    Param('max_attempts', 5,
          'failed attempts (invalid reports, timeouts) of one individual before it is told the '
          'floor fitness 5e-324 (changeable while running)', 1, 1000),
    Param('status_period', 1.0, 's (steady clock) between evolution/status messages',
          0.001, 3600.0),
    Param('handoff_delay', 1.0,
          "s of the robot's sim time after a fitness report at which the next individual takes "
          'over (GaitParameters.header.stamp = report stamp + this; a zero stamp before the '
          "robot's first report): deterministic gait switches", 0.0, 60.0),
)


def _topic(ns: str, name: str) -> str:
    return f'{ns.rstrip("/")}/{name}' if ns else name


@documented(PARAMETERS)
class EvolutionManagerNode(Node):
    """Runs the optimizer against one or several robots (core.evolution.manager does the bookkeeping).

    Parameters:
        {PARAMETERS}

    Publishes:
        <ns>/gait_parameters (aibo_gait_ros/GaitParameters): per robot, the individual to walk,
            id ``<run>/g<generation>/i<individual>/a<attempt>``; reliable, transient local,
            depth 1. An attempt's timeout runs only while the topic has a subscriber.
        evolution/status (aibo_gait_ros/EvolutionStatus): generation, evaluations, best so far,
            the current generation's fitness (NaN where not told); transient local, depth 1.

    Subscribes:
        <ns>/fitness (aibo_gait_ros/FitnessReport): per robot; reliable, depth 50. Reports with
            unknown or closed ids, NaN fitness or duplicates are logged and ignored.

    Files (out_dir): history.csv, checkpoint.json, best_gait.yaml (core.evolution.manager).
    """

    def __init__(self, **kw) -> None:
        super().__init__('evolution_manager', **kw)
        v = declare(self, PARAMETERS)
        options = self._json_param('optimizer_options', v['optimizer_options'])
        reevaluation = (self._json_param('reevaluation', v['reevaluation'])
                        if v['reevaluation'] else None)
        self.robot_model = v['robot']
        robots = tuple(str(r) for r in v['robots'])
        timeout = float(v['timeout'])
        self._handoff_delay = float(v['handoff_delay'])
        self._robot_time: dict[str, float] = {}
        self.schema = load_schema()
        budget = int(v['max_evaluations'])
        run = open_run(RunRequest(
            out_dir=v['out_dir'], run_id=v['run_id'], resume=bool(v['resume']), robots=robots,
            optimizer=v['optimizer'], seed=int(v['seed']),
            population_size=int(v['population_size']), options=options,
            reevaluation=reevaluation, robot=self.robot_model, initial_gait=v['initial_gait'],
            seed_from=v['seed_from'], timeout=timeout, max_attempts=int(v['max_attempts']),
            max_evaluations=budget if budget > 0 else None), self.schema)
        for level, message in run.log:
            getattr(self.get_logger(), level)(message)
        self.core, self.files, self.run_id = run.manager, run.files, run.run_id
        self._done_logged = False
        self._connected: dict[str, bool] = {}
        # every parameter but the budget, timeout and attempts is fixed for a run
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
        self.create_timer(float(v['status_period']), self._publish_status, clock=steady)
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
        # Only a report the core takes (the robot's running attempt) moves it: a stray or
        # forged report of an unknown id must not set the take-over of every later gait.
        t = stamp_to_float(msg.header.stamp)
        # A Ctrl-C may interrupt this callback between telling the optimizer and writing the
        # history row: then close() must not checkpoint that half-done state (the checkpoint
        # after the previous event is consistent with the history).
        self._busy = True
        out = self.core.on_report(robot, msg_to_report(msg), wall=time.time())
        if out.kind != 'ignored':
            self._robot_time[robot] = max(t, self._robot_time.get(robot, 0.0))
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
        # a forged report's id may be any length: the log line stays one short line
        gid = out.gait_id if len(out.gait_id) <= 80 else out.gait_id[:77] + '...'
        where = f'[{out.robot or "."}] {gid}'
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
