"""A learning run's directory: ``history.csv``, ``checkpoint.json``, ``best_gait.yaml``."""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import (
    GaitParameterError,
    ManagerError,
)
from aibo_gait_ros.core.evolution.asktell import OptimizerResult
from aibo_gait_ros.core.evolution.manager import EvolutionManager
from aibo_gait_ros.core.schema import (
    GaitSchema,
    gait_from_array,
    load_gait,
    load_schema,
    save_gait,
)

CHECKPOINT = 'checkpoint.json'
HISTORY = 'history.csv'
#: the top-level keys of checkpoint.json
CHECKPOINT_KEYS = ('manager', 'optimizer', 'history_bytes')
BEST_GAIT = 'best_gait.yaml'


def history_columns(gene_names: Sequence[str]) -> list[str]:
    """``history.csv``'s header: time (system clock, Unix seconds), the attempt, its outcome
    ('told', 'floor', 'invalid', 'timeout'), the report's numbers (speeds m/s, rad/s) and every
    gene by schema name. ``fitness`` is the value told (empty for a re-queued attempt)."""
    return (['time', 'gait_id', 'robot', 'key', 'generation', 'index', 'repeat', 'attempt',
             'outcome', 'fitness', 'reported_fitness', 'error', 'vibration', 'status',
             'steps_assessed', 'assessed_seconds',
             'measured_x', 'measured_y', 'measured_theta',
             'requested_x', 'requested_y', 'requested_theta',
             'evaluations', 'best_fitness'] + list(gene_names))


def read_history(path: Path) -> list[dict[str, str]]:
    """``history.csv``'s rows as dicts of strings ([] before it exists): the one reader of the
    file, for the manager, ``aibo-gait learn``, the report and the benchmarks."""
    if not Path(path).is_file():
        return []
    with open(path, newline='', encoding='utf-8') as f:
        return list(csv.DictReader(f))


def told(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """The evaluations that were told to the optimizer (re-queued attempts excluded)."""
    return [r for r in rows if r.get('outcome') in ('told', 'floor')]


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: temporary file, fsync, os.replace, fsync dir."""
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


@dataclass
class RunFiles:
    """A run's directory: ``checkpoint.json``, ``history.csv``, ``best_gait.yaml``."""

    directory: Path
    gene_names: Sequence[str]
    history_bytes: int = field(default=0)

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)

    @property
    def checkpoint_path(self) -> Path:
        return self.directory / CHECKPOINT

    @property
    def history_path(self) -> Path:
        return self.directory / HISTORY

    @property
    def best_path(self) -> Path:
        return self.directory / BEST_GAIT

    def has_checkpoint(self) -> bool:
        return self.checkpoint_path.is_file()

    def start(self) -> None:
        """A new run: create the directory and a history with its header only."""
        self.directory.mkdir(parents=True, exist_ok=True)
        buf = io.StringIO()
        csv.writer(buf, lineterminator='\n').writerow(history_columns(self.gene_names))
        write_atomic(self.history_path, buf.getvalue())
        self.history_bytes = self.history_path.stat().st_size

    def append_history(self, row: Mapping[str, Any]) -> None:
        """Append one row and fsync (the checkpoint written next records the new length)."""
        buf = io.StringIO()
        csv.DictWriter(buf, fieldnames=history_columns(self.gene_names),
                       lineterminator='\n').writerow(row)
        with open(self.history_path, 'a', encoding='utf-8') as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())
            self.history_bytes = f.tell()

    def write_checkpoint(self, manager: EvolutionManager) -> None:
        data = manager.checkpoint()
        data['history_bytes'] = self.history_bytes
        write_atomic(self.checkpoint_path, json.dumps(data, allow_nan=False))

    def load_checkpoint(self) -> dict[str, Any]:
        """The checkpoint, checked for its shape and against ``history.csv``; nothing is
        changed (:meth:`cut_history` does that once the run has been restored from it)."""
        try:
            data = json.loads(self.checkpoint_path.read_text(encoding='utf-8'))
        except (OSError, ValueError) as exc:
            raise ManagerError(f'{self.checkpoint_path}: cannot read the checkpoint ({exc})') from None
        if not isinstance(data, dict) or not all(k in data for k in CHECKPOINT_KEYS):
            have = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise ManagerError(f'{self.checkpoint_path}: not a checkpoint of this package (needs '
                               f'{", ".join(CHECKPOINT_KEYS)}; has {have})')
        size = data['history_bytes']
        header = len((','.join(history_columns(self.gene_names)) + '\n').encode('utf-8'))
        if not isinstance(size, int) or isinstance(size, bool) or size < header:
            raise ManagerError(f'{self.checkpoint_path}: history_bytes must be an integer of at '
                               f'least the header\'s {header} bytes, got {size!r}')
        if not self.history_path.is_file() or self.history_path.stat().st_size < size:
            raise ManagerError(f'{self.history_path} is missing or shorter than the checkpoint '
                               f'records ({size} bytes)')
        return data

    def cut_history(self, data: Mapping[str, Any]) -> None:
        """Cut ``history.csv`` to the length the checkpoint ``data`` records (the rows written
        after it belong to evaluations the resumed run does again)."""
        size = int(data['history_bytes'])
        with open(self.history_path, 'r+b') as f:
            f.truncate(size)
            f.flush()
            os.fsync(f.fileno())
        self.history_bytes = size

    def write_best(self, result: OptimizerResult, *, run_id: str, robot: str | None = None,
                   schema: GaitSchema | None = None) -> Path | None:
        """``best_gait.yaml`` from the optimizer's result (None before the first evaluation).

        The file's gait id is ``best_gait`` (a gait loaded from a file reports the file's stem);
        the metadata names the individual, its run and its fitness.
        """
        if not result.key:
            return None
        schema = schema or load_schema()
        genes = np.clip(np.asarray(result.x, dtype=float), schema.lower, schema.upper)
        meta = {'source_gait_id': f'{run_id}/{result.key}', 'run_id': run_id,
                'fitness': float(result.fitness), 'fitness_evaluations': int(result.count),
                'evaluations': int(result.evaluations), 'generation': int(result.generation)}
        gait = gait_from_array(genes, 'best_gait', schema, robot=robot or None, metadata=meta)
        return save_gait(gait, self.best_path, schema=schema,
                         comment=f'Best individual of run {run_id} (evolution_manager); '
                                 f'fitness {float(result.fitness):.6g} over {result.count} '
                                 f'evaluation(s).')

    def read_history(self) -> list[dict[str, str]]:
        """The rows of ``history.csv`` as dicts of strings."""
        return read_history(self.history_path)


def seed_genes(seed_from: str | Path, schema: GaitSchema | None = None) -> tuple[np.ndarray, str]:
    """The genes that seed a new run, and where they came from.

    ``seed_from`` is a gait YAML (an earlier run's ``best_gait.yaml``, or any gait file) or an
    earlier run's directory (its ``best_gait.yaml``; without one, the best row of its
    ``history.csv`` among told evaluations): the paper's "battery empty" procedure.
    """
    schema = schema or load_schema()
    p = Path(seed_from)
    if p.is_dir():
        if (p / BEST_GAIT).is_file():
            p = p / BEST_GAIT
        elif (p / HISTORY).is_file():
            rows = [r for r in read_history(p / HISTORY)
                    if r['outcome'] == 'told' and r['fitness']]
            if not rows:
                raise ManagerError(f'{p}: no told evaluation in {HISTORY} to seed from')
            best = max(rows, key=lambda r: float(r['fitness']))
            genes = np.array([float(best[n]) for n in schema.names])
            return schema.clip(genes), f'{p / HISTORY}:{best["gait_id"]}'
        else:
            raise ManagerError(f'{p}: neither {BEST_GAIT} nor {HISTORY} to seed from')
    try:
        gait = load_gait(p, schema)
    except GaitParameterError as exc:
        raise ManagerError(f'cannot seed from {p}: {exc}') from None
    return gait.as_array(schema), str(p)
