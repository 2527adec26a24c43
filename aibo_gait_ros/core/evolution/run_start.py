"""How a learning run starts: a new run, or the resumption of the one in its directory.

:func:`open_run` decides from the run's directory and the request:

* ``resume`` and a checkpoint in the directory: the run continues from it (the checkpoint's
  run id, a different requested one is an error); the attempts that were in flight are
  abandoned and their candidates handed out again.
* a checkpoint but no ``resume``: refused — a second run would overwrite the first.
* ``resume`` without a checkpoint: a new run, with a warning.
* a new run: the optimizer is built around the start genes — ``seed_from`` (an earlier run's
  best gait or directory, the paper's "battery empty" procedure), else ``initial_gait``, else
  the robot's start gait — and ``history.csv`` and the first checkpoint are written.

Errors are :class:`~aibo_gait_ros.core.errors.ManagerError` with a one-line reason. No ROS here.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from aibo_gait_ros.core.errors import AiboGaitError, ManagerError
from aibo_gait_ros.core.evolution.manager import EvolutionManager, ManagerSettings
from aibo_gait_ros.core.evolution.registry import build_optimizer, optimizer_from_state
from aibo_gait_ros.core.evolution.run_files import RunFiles, seed_genes
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.schema import GaitSchema, load_gait


@dataclass(frozen=True)
class RunRequest:
    """What the evolution manager was asked to run (its parameters)."""

    out_dir: str = ''                # '' = aibo_gait_results/<run_id>
    run_id: str = ''                 # '' = run-<local date-time> (on resume: the checkpoint's)
    resume: bool = False
    robots: tuple[str, ...] = ('',)
    optimizer: str = 'paper'
    seed: int = 0
    population_size: int = 15
    options: Mapping[str, Any] = field(default_factory=dict)
    reevaluation: Mapping[str, Any] | None = None
    robot: str = 'ers7'
    initial_gait: str = ''
    seed_from: str = ''
    timeout: float = 120.0
    max_attempts: int = 5
    max_evaluations: int | None = None   # None: no limit

    def settings(self, run_id: str) -> ManagerSettings:
        return ManagerSettings(run_id=run_id, robots=self.robots, timeout=self.timeout,
                               max_attempts=self.max_attempts,
                               max_evaluations=self.max_evaluations)


@dataclass
class OpenedRun:
    """A run ready to go: the manager's core, its files, and what to log about it."""

    manager: EvolutionManager
    files: RunFiles
    run_id: str
    resumed: bool
    #: (level, message) for the node's log: 'info' or 'warning'
    log: list[tuple[str, str]] = field(default_factory=list)


def open_run(request: RunRequest, schema: GaitSchema) -> OpenedRun:
    """Resume the run in ``request.out_dir`` or start a new one (see the module docstring)."""
    run_id = request.run_id
    if not run_id and not (request.resume and request.out_dir):
        run_id = time.strftime('run-%Y%m%d-%H%M%S')
    directory = Path(request.out_dir) if request.out_dir else Path('aibo_gait_results') / run_id
    files = RunFiles(directory, schema.names)
    if request.resume and files.has_checkpoint():
        data = files.load_checkpoint()
        try:
            saved_run = str(data['manager']['settings']['run_id'])
            if run_id and run_id != saved_run:
                raise ManagerError(f'{directory} holds run {saved_run!r}, not {run_id!r}')
            core, abandoned = EvolutionManager.from_checkpoint(
                data, optimizer_from_state(data['optimizer']), request.settings(saved_run))
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            if isinstance(exc, AiboGaitError):
                raise
            raise ManagerError(f'{files.checkpoint_path}: damaged checkpoint '
                               f'({type(exc).__name__}: {exc})') from None
        files.cut_history(data)          # only now that the run is restored from it
        return OpenedRun(core, files, saved_run, True, [('info', (
            f'resumed run {saved_run} from {files.checkpoint_path}: generation {core.generation}, '
            f'{core.evaluations} evaluations, {core.history_rows} history rows; abandoned in '
            f'flight: {", ".join(abandoned) or "none"}'))])
    if files.has_checkpoint():
        raise ManagerError(f'{files.checkpoint_path} exists: pass resume:=true to continue that '
                           f'run, or another out_dir')
    log: list[tuple[str, str]] = []
    if request.resume:
        log.append(('warning', f'resume requested but {files.checkpoint_path} does not exist: '
                               f'starting a new run'))
    run_id = run_id or time.strftime('run-%Y%m%d-%H%M%S')
    if request.seed_from:
        x0, source = seed_genes(request.seed_from, schema)
    else:
        path = Path(request.initial_gait) if request.initial_gait else default_gait(request.robot)
        x0, source = load_gait(path, schema).as_array(schema), str(path)
    optimizer = build_optimizer(request.optimizer, x0, schema, seed=request.seed,
                                population_size=request.population_size,
                                options=request.options, reevaluation=request.reevaluation)
    core = EvolutionManager(optimizer, request.settings(run_id), schema.names)
    files.start()
    files.write_checkpoint(core)
    log.append(('info', f'new run {run_id}: optimizer {request.optimizer} (seed {request.seed}, '
                        f'population {request.population_size}) from {source}; robots '
                        f'{[r or "." for r in request.robots]}; results in {directory}'))
    return OpenedRun(core, files, run_id, False, log)
