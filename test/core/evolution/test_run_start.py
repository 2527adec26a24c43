"""How a learning run starts or resumes (core.evolution.run_start), on real run folders."""
from __future__ import annotations

import pytest

from aibo_gait_ros.core.errors import ManagerError
from aibo_gait_ros.core.evolution.manager import Report
from aibo_gait_ros.core.evolution.run_start import RunRequest, open_run
from aibo_gait_ros.core.paths import default_gait
from aibo_gait_ros.core.schema import load_gait, load_schema


def _request(tmp_path, **kw) -> RunRequest:
    return RunRequest(out_dir=str(tmp_path / 'run'), run_id='r', population_size=4, **kw)


def test_a_new_run_starts_from_the_robots_start_gait_and_writes_its_files(tmp_path):
    """No checkpoint: a new run of the requested optimizer around the robot's start gait; the
    history (header only) and the first checkpoint are on disk."""
    schema = load_schema()
    run = open_run(_request(tmp_path), schema)
    assert not run.resumed and run.run_id == 'r'
    assert run.files.has_checkpoint() and run.files.read_history() == []
    assert [level for level, _ in run.log] == ['info']
    assert str(default_gait('ers7')) in run.log[0][1]
    x0 = load_gait(default_gait('ers7'), schema).as_array(schema)
    first = run.manager.dispatch(0.0)[0]
    assert first.gait_id == 'r/g0/i0/a0' and len(first.genes) == len(x0)


def test_an_existing_run_is_refused_without_resume_and_continued_with_it(tmp_path):
    """A checkpoint and no resume: refused, naming the way out; with resume the run continues
    with its own run id, its evaluations told and the attempt in flight abandoned."""
    schema = load_schema()
    run = open_run(_request(tmp_path), schema)
    a = run.manager.dispatch(0.0)[0]
    out = run.manager.on_report('', Report(a.gait_id, 3.0, True), wall=0.0)
    run.files.append_history(out.row)
    b = run.manager.dispatch(0.0)[0]
    run.files.write_checkpoint(run.manager)
    with pytest.raises(ManagerError, match='pass resume:=true'):
        open_run(_request(tmp_path), schema)
    again = open_run(RunRequest(out_dir=str(tmp_path / 'run'), resume=True), schema)
    assert again.resumed and again.run_id == 'r' and again.manager.evaluations == 1
    assert b.gait_id in again.log[0][1]                 # abandoned in flight
    with pytest.raises(ManagerError, match="holds run 'r', not 'other'"):
        open_run(RunRequest(out_dir=str(tmp_path / 'run'), resume=True, run_id='other'), schema)


def test_resume_without_a_checkpoint_starts_a_new_run_with_a_warning(tmp_path):
    """resume of an empty folder: a new run, and a warning says so."""
    run = open_run(_request(tmp_path, resume=True), load_schema())
    assert not run.resumed and run.log[0][0] == 'warning'


def test_seed_from_an_earlier_runs_best_gait(tmp_path):
    """seed_from names an earlier gait file: the new run is built around it (the paper's
    battery-empty procedure), and the log says where the genes came from."""
    gait = default_gait('ers210')
    run = open_run(_request(tmp_path, seed_from=str(gait), robot='ers210'), load_schema())
    assert str(gait) in run.log[-1][1]


def test_bad_requests_are_manager_errors(tmp_path):
    """An unknown optimizer or an unreadable start gait: a ManagerError (one line)."""
    with pytest.raises(ManagerError, match='unknown optimizer'):
        open_run(_request(tmp_path, optimizer='nope'), load_schema())
    with pytest.raises(ManagerError, match='cannot seed'):
        open_run(_request(tmp_path, seed_from=str(tmp_path / 'missing.yaml')), load_schema())


def _run_with_one_row(tmp_path):
    schema = load_schema()
    run = open_run(_request(tmp_path), schema)
    a = run.manager.dispatch(0.0)[0]
    run.files.append_history(run.manager.on_report('', Report(a.gait_id, 3.0, True), wall=0.0).row)
    run.files.write_checkpoint(run.manager)
    return schema, run.files


@pytest.mark.parametrize('text, reason', [
    ('{}', 'not a checkpoint of this package'),
    ('[1, 2]', 'not a checkpoint of this package'),
    ('{"manager": {}, "optimizer": {}, "history_bytes": 0}', 'history_bytes must be'),
    ('{"manager": {}, "optimizer": {}, "history_bytes": "12"}', 'history_bytes must be'),
    ('not json', 'not valid JSON'),
    ('DAMAGE', 'damaged checkpoint'),
])
def test_a_damaged_checkpoint_is_refused_and_the_history_kept(tmp_path, text, reason):
    """A checkpoint that is not one (``{}``, a list, a bad history length, not JSON) or one
    whose parts are damaged (the manager's settings gone) is refused with a one-line reason
    before anything is changed: history.csv keeps its bytes."""
    import json
    schema, files = _run_with_one_row(tmp_path)
    before = files.history_path.read_bytes()
    if text == 'DAMAGE':
        data = json.loads(files.checkpoint_path.read_text())
        del data['manager']['settings']
        text = json.dumps(data)
    files.checkpoint_path.write_text(text)
    with pytest.raises(ManagerError, match=reason) as err:
        open_run(RunRequest(out_dir=str(tmp_path / 'run'), resume=True), schema)
    assert '\n' not in str(err.value)
    assert files.history_path.read_bytes() == before and len(files.read_history()) == 1
