"""The learning node graph as data: which nodes, in which namespaces, with which parameters.

One description serves ``aibo-gait learn`` (which starts every node as its own process) and
``launch/learn.launch.py`` (for users with a full ROS 2 install), so the two always agree.
No rclpy import here.

Per robot (namespace ``''`` for one robot, ``robot1 .. robotK`` for several): sensor_bridge,
walking_engine, odometry_estimator, fitness_assessor, motion_requester. In accelerated mode
the bridge publishes the robot's ``clock``; the nodes that read their node clock (the motion
requester's sim-time timer) remap ``/clock`` to it and run with ``use_sim_time``. The engine,
odometry and assessor work on the messages' stamps alone, so they do not follow the clock
(each ``clock`` message would wake them for nothing), and the bridge publishes ``clock``
only as often as the requester's timer needs it. The evolution manager is under no robot's
clock.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from aibo_gait_ros.core.bridge import START_TIME
from aibo_gait_ros.core.odometry import ODOMETRY_SOURCES

ROBOT_NODES = ('sensor_bridge', 'walking_engine', 'odometry_estimator', 'fitness_assessor',
               'motion_requester')
#: the robot nodes that read their node clock in accelerated mode (use_sim_time)
SIM_CLOCK_NODES = ('motion_requester',)
#: the motion requester's cmd_vel rate (Hz, sim time) in the learn graph
REQUEST_RATE = 25.0
#: the default executor of the robot nodes of the learn graph (nodes/_common.py;
#: ``LearnOptions.executor``, ``aibo-gait learn --executor``). ``events`` (rclpy's
#: EventsExecutor) cuts their CPU per frame: the default 200-evaluation run took 11.5 min at
#: 1.88x real time against 19.5 min at 1.10x with ``single_threaded``, with a history.csv
#: identical row for row (session 3), and 12 min 39 s from a fresh clone in session 4. In
#: session 4 it failed the load-generator determinism test once: a fitness report reached
#: the engine 1.5 s of sim time after the frame at which the engine should have held for
#: the next gait. Since session 5 the engine also holds on the assessor's fitness/progress,
#: so a late report cannot let it walk past the hand-off (docs/NOTES-learn.md).
EXECUTOR = 'events'
EXECUTORS = ('single_threaded', 'events')
#: s (steady clock) after which a shut start-up gate ends its node's process, so that the
#: supervisor starts it anew (nodes/_common.StartGate: Fast DDS shared memory may never deliver
#: to a process restarted after a kill -9); the gates open in 1–2 s, 5 s on a loaded machine
GATE_TIMEOUT = 30.0
#: the learn graph's fitness odometry per robot (``aibo-gait learn --fitness-odometry``). The
#: simulated ERS-7 walks on its forearms, and its hind paws' swing odometry misranks gaits
#: (Spearman 0.752 / 0.709 with the true speed over 2 × 100 perturbations); 'swing_forearm'
#: averages each step's x and y with the front legs' cowling measurement and ranks them at
#: 0.842 / 0.849 (bench fitness-validity). The default run then learned 1.25× instead of 1.16×
#: (docs/NOTES-learn.md, session 7). It is not the paper's method, and the forearm's contact
#: on a real robot's carpet is not measured: ``--fitness-odometry swing`` is the paper's.
#: Unmeasured robots keep the paper's.
FITNESS_ODOMETRY = {'ers7': 'swing_forearm', 'ers210': 'swing'}


@dataclass(frozen=True)
class LearnOptions:
    """What ``aibo-gait learn`` was asked for (its command-line options)."""

    robot: str = 'ers7'
    scenario: str = 'forward'
    optimizer: str = 'paper'
    evaluations: int = 200
    robots: int = 1
    realtime: bool = False
    out_dir: str = 'results/learn'
    resume: bool = False
    seed: int = 0
    ground_truth: bool = True
    initial_gait: str = ''
    population: int = 15
    #: the paper's field protocol (pick-up and turn at the 4.2 m field's ends); off by default:
    #: an endless carpet, where no assessment is interrupted (docs/NOTES-learn.md)
    field_protocol: bool = False
    handoff_delay: float = 1.0
    #: the paper's battery change every N generations (optimizer 'paper' only; 0 = never):
    #: a new evolution run mutated from the best so far (core.evolution.PaperSettings)
    restart_every: int = 4
    #: the robot nodes' rclpy executor: 'single_threaded' or 'events' (EXECUTOR above)
    executor: str = EXECUTOR
    #: the odometry the fitness is computed from (the assessor's ``odometry``), one of
    #: core.odometry.ODOMETRY_SOURCES; '' is the robot's FITNESS_ODOMETRY below
    fitness_odometry: str = ''

    def __post_init__(self) -> None:
        # the CLI and launch/learn.launch.py both build their options here
        if self.restart_every < 0:
            raise ValueError(f'restart_every must be >= 0 (0 = never), got {self.restart_every}')
        if self.executor not in EXECUTORS:
            raise ValueError(f'executor must be one of {EXECUTORS}, got {self.executor!r}')
        if self.evaluations < 1:
            raise ValueError(f'evaluations must be >= 1, got {self.evaluations}')
        if not self.fitness_odometry:
            object.__setattr__(self, 'fitness_odometry', FITNESS_ODOMETRY.get(self.robot, 'swing'))
        if self.fitness_odometry not in ODOMETRY_SOURCES:
            raise ValueError(f'fitness_odometry must be one of {ODOMETRY_SOURCES}, '
                             f'got {self.fitness_odometry!r}')


@dataclass(frozen=True)
class NodeSpec:
    """One node process: executable, namespace, parameters, remappings."""

    executable: str
    namespace: str = ''
    parameters: dict[str, Any] = field(default_factory=dict)
    remappings: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        return f'{self.namespace}/{self.executable}' if self.namespace else self.executable

    def params_file_name(self) -> str:
        return self.label.replace('/', '__') + '.yaml'

    def params_yaml(self) -> str:
        """A ROS 2 parameter file for this node (``/**:`` applies to the node it is given to)."""
        return yaml.safe_dump({'/**': {'ros__parameters': self.parameters}}, sort_keys=True)

    def ros_args(self, params_file: Path) -> list[str]:
        """Arguments after ``--ros-args`` to start it as ``ros2 run`` would."""
        args: list[str] = []
        if self.namespace:
            args += ['-r', f'__ns:=/{self.namespace}']
        for src, dst in self.remappings:
            args += ['-r', f'{src}:={dst}']
        args += ['--params-file', str(params_file)]
        return args


def robot_namespaces(count: int) -> list[str]:
    """'' for one robot, robot1..robotK for several."""
    if count < 1:
        raise ValueError(f'robots must be >= 1, got {count}')
    return [''] if count == 1 else [f'robot{i + 1}' for i in range(count)]


def build_graph(opts: LearnOptions) -> list[NodeSpec]:
    """Every node of a learning run, robots first, the evolution manager last."""
    accelerated = not opts.realtime
    mode = 'realtime' if opts.realtime else 'accelerated'
    specs: list[NodeSpec] = []
    executor = {'executor': opts.executor}
    for k, ns in enumerate(robot_namespaces(opts.robots)):
        clock_topic = f'/{ns}/clock' if ns else '/clock'
        sim_clock = {'use_sim_time': True} if accelerated else {}
        remap = ((('/clock', clock_topic),) if accelerated and ns else ())
        specs.append(NodeSpec('sensor_bridge', ns, {
            **executor, 'robot': opts.robot, 'clock_mode': mode, 'seed': opts.seed * 1000 + k,
            'field_protocol': opts.field_protocol, 'publish_ground_truth': opts.ground_truth,
            # far end of the field behind the robot: the longest walk before the first turn
            'start_pose': [-1.6, 0.3 * (k - (opts.robots - 1) / 2), 0.0],
            # longer than the engine's hold for the next gait (4 s): while it waits for the
            # evolution manager, sim time must not move on
            'lockstep_timeout': 5.0,
            # accelerated: as often as the requester's timer needs the clock; the back
            # switch on every change (and once a second), not every frame
            **({'clock_period': 1.0 / REQUEST_RATE, 'back_switch_period': 1.0}
               if accelerated else {}),
        }))
        specs.append(NodeSpec('walking_engine', ns, {
            **executor, 'robot': opts.robot, 'clock_mode': mode, 'gait_file': opts.initial_gait,
            'wait_for_gait': accelerated, 'wait_for_cmd_vel': accelerated,
            'hold_for_next_gait': accelerated, 'handoff_delay': opts.handoff_delay,
            # the start-up gate (nodes/_common.StartGate): sim time starts once the odometry
            # estimator and the assessor, connected, subscribe to step_phase
            **({'wait_for_readers': ['odometry_estimator', 'fitness_assessor']}
               if accelerated else {}),
            # the gait's clock starts when the bridge restarts the robot, not when the bridge
            # received the first answer (a command in flight for 0.17 s had let the engine
            # step 11 free-run frames ahead: the first window 88 ms late, test_learn)
            **({'start_time': START_TIME} if accelerated else {}),
        }))
        # nobody in the learn graph listens to odom: 10 Hz instead of every frame
        specs.append(NodeSpec('odometry_estimator', ns, {
            **executor, 'robot': opts.robot, 'odom_rate': 10.0,
            'wait_for_readers': ['fitness_assessor'], 'gate_timeout': GATE_TIMEOUT,
        }))
        specs.append(NodeSpec('fitness_assessor', ns, {
            **executor,
            # the evolution manager, and in accelerated mode the engine (hold_for_next_gait)
            'wait_for_readers': ['evolution_manager', *(['walking_engine'] if accelerated else [])],
            'gate_timeout': GATE_TIMEOUT, 'odometry': opts.fitness_odometry,
        }))
        specs.append(NodeSpec('motion_requester', ns, {
            **executor, 'robot': opts.robot, 'scenario': opts.scenario, 'seed': opts.seed,
            'rate': REQUEST_RATE, **sim_clock,
        }, remap))
    specs.append(NodeSpec('evolution_manager', '', {
        'robot': opts.robot, 'optimizer': opts.optimizer, 'seed': opts.seed,
        'population_size': opts.population, 'initial_gait': opts.initial_gait,
        **({'optimizer_options': json.dumps({'restart_every': opts.restart_every})}
           if opts.optimizer == 'paper' and opts.restart_every > 0 else {}),
        'robots': robot_namespaces(opts.robots), 'out_dir': str(Path(opts.out_dir).resolve()),
        'resume': opts.resume, 'max_evaluations': opts.evaluations,
        'run_id': f'learn-s{opts.seed}', 'handoff_delay': opts.handoff_delay,
    }))
    return specs
