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
    AiboGaitError,
    GaitParameterError,
    ManagerError,
    file_error,
    load_json,
    read_bytes,
    shown,
    write_atomic,
)
from aibo_gait_ros.core.evolution.asktell import OptimizerResult
from aibo_gait_ros.core.evolution.manager import EvolutionManager
from aibo_gait_ros.core.evolution.registry import optimizer_from_state
from aibo_gait_ros.core.schema import (
    GaitSchema,
    gait_from_array,
    load_gait,
    load_schema,
    save_gait,
)

CHECKPOINT = 'checkpoint.json'
HISTORY = 'history.csv'
#: write_atomic (core.errors) is the one atomic writer of every file of a run
__all__ = ['CHECKPOINT', 'HISTORY', 'BEST_GAIT', 'CHECKPOINT_KEYS', 'RunFiles', 'history_columns',
           'read_history', 'told', 'seed_genes', 'check_resumable', 'write_atomic']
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


#: history.csv's columns that hold text; every other one holds a number ('' where none)
TEXT_COLUMNS = ('gait_id', 'robot', 'key', 'outcome', 'status')
#: history.csv's columns that hold whole numbers
INT_COLUMNS = ('generation', 'index', 'repeat', 'attempt', 'steps_assessed', 'evaluations')


def _history_error(path: Path, what: str) -> ManagerError:
    return file_error(ManagerError, path, f'not a history of this package: {what}')


def read_history(path: Path, *, size: int | None = None) -> list[dict[str, str]]:
    """``history.csv``'s rows as dicts of strings ([] before it exists): the one reader of the
    file, for the manager, ``aibo-gait learn``, the report and the benchmarks. ``size``: only
    the file's first ``size`` bytes (what a checkpoint records). A last line without its
    newline (a row being written) is left out. A file that is not a history (not UTF-8 text,
    its header not :func:`history_columns`' own, a row with another number of fields, a number
    column holding something else) is a one-line :class:`ManagerError`."""
    path = Path(path)
    if not path.is_file():
        return []
    data = read_bytes(path, ManagerError, 'history')
    if size is not None:
        data = data[:size]
    data = data[:data.rfind(b'\n') + 1]
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise _history_error(path, f'not UTF-8 text (byte {exc.start})') from None
    if '\0' in text:
        raise _history_error(path, f'a NUL character (byte {text.index(chr(0))})')
    reader = csv.reader(io.StringIO(text, newline=''))
    try:
        rows = list(reader)
    except csv.Error as exc:
        raise _history_error(path, f'line {reader.line_num}: {exc}') from None
    if not rows:
        return []
    header, fixed = rows[0], history_columns(())
    if header[:len(fixed)] != fixed or len(set(header)) != len(header):
        raise _history_error(path, f'its header is not {",".join(fixed[:3])},... followed by '
                                   f'the gene names')
    out = []
    for n, row in enumerate(rows[1:], 2):
        if len(row) != len(header):
            raise _history_error(path, f'line {n} has {len(row)} fields, the header '
                                       f'{len(header)}')
        rec = dict(zip(header, row))
        for name, value in rec.items():
            if name in TEXT_COLUMNS or value == '':
                continue
            try:
                int(value) if name in INT_COLUMNS else float(value)
            except ValueError:
                raise _history_error(path, f'line {n}: {name} is {shown(value)}, not '
                                           f'{"an integer" if name in INT_COLUMNS else "a number"}'
                                     ) from None
        out.append(rec)
    return out


def told(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """The evaluations that were told to the optimizer (re-queued attempts excluded)."""
    return [r for r in rows if r.get('outcome') in ('told', 'floor')]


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
        data = load_json(self.checkpoint_path, ManagerError, 'checkpoint')
        if not isinstance(data, dict) or not all(k in data for k in CHECKPOINT_KEYS):
            have = shown(sorted(data), 120) if isinstance(data, dict) else type(data).__name__
            raise file_error(ManagerError, self.checkpoint_path, f'not a checkpoint of this '
                             f'package (needs {", ".join(CHECKPOINT_KEYS)}; has {have})')
        size = data['history_bytes']
        header = len((','.join(history_columns(self.gene_names)) + '\n').encode('utf-8'))
        if not isinstance(size, int) or isinstance(size, bool) or size < header:
            raise file_error(ManagerError, self.checkpoint_path, f'history_bytes must be an '
                             f'integer of at least the header\'s {header} bytes, got {shown(size)}')
        if not self.history_path.is_file() or self.history_path.stat().st_size < size:
            raise ManagerError(f'{self.history_path} is missing or shorter than the checkpoint '
                               f'records ({size} bytes)')
        head = read_bytes(self.history_path, ManagerError, 'history')[:header]
        if head != (','.join(history_columns(self.gene_names)) + '\n').encode('utf-8'):
            raise file_error(ManagerError, self.history_path, 'its header is not the one of '
                             'this run (history_columns of the schema\'s genes)')
        read_history(self.history_path, size=size)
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
            missing = [n for n in schema.names if n not in rows[0]]
            if missing:
                raise file_error(ManagerError, p / HISTORY, f'no column for gene {missing[0]!r}')
            best = max(rows, key=lambda r: float(r['fitness']))
            try:
                genes = np.array([float(best[n]) for n in schema.names])
                gait_from_array(schema.clip(genes), 'seed', schema)
            except (ValueError, GaitParameterError) as exc:
                raise file_error(ManagerError, p / HISTORY, f'row {best["gait_id"]!r}: '
                                 f'{exc}') from None
            return schema.clip(genes), f'{p / HISTORY}:{best["gait_id"]}'
        else:
            raise ManagerError(f'{p}: neither {BEST_GAIT} nor {HISTORY} to seed from')
    try:
        gait = load_gait(p, schema)
    except GaitParameterError as exc:
        raise ManagerError(f'cannot seed from {p}: {exc}') from None
    return gait.as_array(schema), str(p)


def check_resumable(directory: str | Path, schema: GaitSchema | None = None) -> dict[str, Any]:
    """What resuming the run in ``directory`` reads, checked without changing a byte: the
    checkpoint's shape, ``history.csv`` up to the length it records, and the optimizer's and
    the manager's state restored in memory. Returns the checkpoint; anything wrong is a
    one-line :class:`ManagerError` naming the file."""
    schema = schema or load_schema()
    files = RunFiles(Path(directory), schema.names)
    data = files.load_checkpoint()
    try:
        EvolutionManager.from_checkpoint(data, optimizer_from_state(data['optimizer']))
    except AiboGaitError as exc:
        raise file_error(ManagerError, files.checkpoint_path, str(exc)) from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, ArithmeticError,
            RecursionError) as exc:
        raise file_error(ManagerError, files.checkpoint_path, f'damaged checkpoint '
                         f'({type(exc).__name__}: {exc})') from None
    return data
