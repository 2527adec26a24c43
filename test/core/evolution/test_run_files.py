"""A run's files (core.evolution.run_files, core.errors.write_atomic): every file that matters
is written atomically and durably, and a damaged one is refused with one line on resume."""
from __future__ import annotations

import json
import os

import pytest

from aibo_gait_ros.core.errors import ManagerError, write_atomic
from aibo_gait_ros.core.evolution.manager import Report
from aibo_gait_ros.core.evolution.run_files import check_resumable, read_history, seed_genes
from aibo_gait_ros.core.evolution.run_start import RunRequest, open_run
from aibo_gait_ros.core.schema import load_schema


def _run(tmp_path, evaluations=2):
    run = open_run(RunRequest(out_dir=str(tmp_path / 'run'), run_id='r', population_size=4),
                   load_schema())
    for k in range(evaluations):
        a = run.manager.dispatch(0.0)[0]
        run.files.append_history(run.manager.on_report(
            '', Report(a.gait_id, 2.0 + k, True), wall=0.0).row)
        run.files.write_checkpoint(run.manager)
    return run


class Syncs:
    """Which paths os.fsync was called on, in order, around the real calls (a spy: every
    call still reaches the kernel)."""

    def __init__(self, monkeypatch):
        self.paths: list[str] = []
        real = os.fsync

        def fsync(fd):
            self.paths.append(os.readlink(f'/proc/self/fd/{fd}'))
            return real(fd)
        monkeypatch.setattr(os, 'fsync', fsync)


def _written(tmp_path, what):
    from aibo_gait_ros.core.odometry.calibration import OdometryCalibration, save_calibration
    from aibo_gait_ros.core.paths import default_gait
    from aibo_gait_ros.core.schema import load_gait, save_gait
    if what == 'best_gait.yaml':
        run = _run(tmp_path)
        return run.files.write_best(run.manager.optimizer.result(), run_id='r')
    if what == 'checkpoint.json':
        run = _run(tmp_path)
        run.files.write_checkpoint(run.manager)
        return run.files.checkpoint_path
    if what == 'gait file':
        return save_gait(load_gait(default_gait('ers7')), tmp_path / 'g.yaml')
    if what == 'calibration':
        return save_calibration(OdometryCalibration(robot='ers7', gait='g'), tmp_path / 'c.yaml')
    p = tmp_path / what
    write_atomic(p, '{}\n')
    return p


@pytest.mark.parametrize('what', ['best_gait.yaml', 'checkpoint.json', 'gait file',
                                  'calibration', 'summary.json', 'learn.json'])
def test_each_file_is_fsynced_under_a_temporary_name_then_renamed_and_its_folder_synced(
        tmp_path, monkeypatch, what):
    """best_gait.yaml (it was written without fsync), checkpoints, gait files, calibrations
    and the learn folder's JSON files (learn.run writes them with write_atomic): the text goes
    to ``<name>.tmp`` in the same folder and is fsynced there, then renamed over the file,
    then the folder is fsynced; no temporary file is left."""
    syncs = Syncs(monkeypatch)
    path = _written(tmp_path, what)
    tmp = str(path) + '.tmp'
    assert tmp in syncs.paths and str(path.parent) in syncs.paths
    assert syncs.paths.index(tmp) < len(syncs.paths) - 1 - syncs.paths[::-1].index(
        str(path.parent))
    assert path.is_file() and not os.path.exists(tmp)


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary_one(tmp_path):
    """Text that cannot be encoded (a lone surrogate) fails mid-write: the old file keeps its
    bytes and the temporary file is gone."""
    p = tmp_path / 'summary.json'
    p.write_text('{"old": true}\n')
    with pytest.raises(UnicodeEncodeError):
        write_atomic(p, '{"new": "\ud800"}')
    assert p.read_text() == '{"old": true}\n' and not (tmp_path / 'summary.json.tmp').exists()


def test_read_history_leaves_out_a_row_being_written_and_refuses_damage(tmp_path):
    """A last line without its newline (a row being appended) is left out; a complete row
    with a field too many, or a number column holding text, is a one-line ManagerError."""
    run = _run(tmp_path)
    path = run.files.history_path
    text = path.read_text()
    path.write_text(text + text.splitlines()[-1][:50])
    assert len(read_history(path)) == 2
    path.write_text(text.replace(',told,', ',told,x,', 1))
    with pytest.raises(ManagerError, match=r'line 2 has \d+ fields, the header \d+'):
        read_history(path)
    lines = text.splitlines()
    head = lines[0].split(',')
    row = lines[1].split(',')
    row[head.index('fitness')] = 'fast'
    path.write_text('\n'.join([lines[0], ','.join(row)] + lines[2:]) + '\n')
    with pytest.raises(ManagerError, match="line 2: fitness is 'fast', not a number"):
        read_history(path)


@pytest.mark.parametrize('damage, reason', [
    (lambda d: d['optimizer']['batch'][0].update(x=[1.0, 'x']), 'damaged checkpoint'),
    (lambda d: d.update(version=99), 'checkpoint version 99'),
    (lambda d: d['optimizer'].clear(), 'unknown optimizer None'),
])
def test_check_resumable_restores_in_memory_and_names_the_checkpoint(tmp_path, damage, reason):
    """check_resumable, which aibo-gait learn --resume runs before any node: the manager and
    optimizer restored from a damaged checkpoint fail with one line naming checkpoint.json,
    and nothing in the folder changes (the manager node did this only after start-up)."""
    run = _run(tmp_path)
    folder = run.files.directory
    assert check_resumable(folder)['history_bytes'] == run.files.history_bytes
    data = json.loads(run.files.checkpoint_path.read_text())
    damage(data)
    run.files.checkpoint_path.write_text(json.dumps(data))
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(ManagerError) as err:
        check_resumable(folder)
    msg = str(err.value)
    assert msg.startswith(f'{run.files.checkpoint_path}: ') and reason in msg
    assert '\n' not in msg and {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_seed_from_a_damaged_history_is_one_line(tmp_path):
    """seed_from an earlier run's folder whose history lacks a gene column (it was a KeyError
    traceback): one line naming history.csv."""
    run = _run(tmp_path)
    (run.files.directory / 'best_gait.yaml').unlink(missing_ok=True)
    lines = run.files.history_path.read_text().splitlines()
    cut = [','.join(li.split(',')[:-1]) for li in lines]
    run.files.history_path.write_text('\n'.join(cut) + '\n')
    with pytest.raises(ManagerError, match=r"history.csv: no column for gene '\w+'"):
        seed_genes(run.files.directory)
