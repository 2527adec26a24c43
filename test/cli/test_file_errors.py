"""Every file a user gives holds data, never code: a bad one is a one-line error naming the
file, before anything starts, and nothing in a results folder changes."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from aibo_gait_ros.core.errors import GaitParameterError
from aibo_gait_ros.core.schema import load_gait

AIBO_GAIT = Path(sys.prefix) / 'bin' / 'aibo-gait'
GAITS = Path(sys.prefix) / 'share' / 'aibo_gait_ros' / 'config' / 'gaits'


def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(AIBO_GAIT), *args], capture_output=True, text=True,
                          timeout=timeout, cwd='/')


def one_line(r: subprocess.CompletedProcess) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in r.stderr, r.stderr[-3000:]
    return lines[0]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


def gait_text(**changes) -> str:
    data = yaml.safe_load((GAITS / 'ers7_initial.yaml').read_text())
    data['parameters'].update(changes)
    return yaml.safe_dump(data)


def test_a_binary_gait_file_is_one_line_from_evaluate(tmp_path):
    """A gait file that is not text (bytes 0-255): evaluate exits 1 with one line naming the
    file and saying it is not UTF-8 (it was a UnicodeDecodeError traceback)."""
    bad = tmp_path / 'binary.yaml'
    bad.write_bytes(bytes(range(256)) * 8)
    r = run('evaluate', '--gait', str(bad), '--json')
    assert r.returncode == 1 and r.stdout == ''
    assert one_line(r) == (f'aibo-gait evaluate: {bad}: not a gait file: not UTF-8 text '
                           f'(byte 128)')           # 0x80, the first byte UTF-8 cannot start


@pytest.mark.parametrize('text, reason', [
    ('parameters: !!python/object/apply:os.system ["touch {marker}"]\n',
     'could not determine a constructor for the tag'),
    ('parameters: !!python/object/apply:builtins.open ["{marker}", "w"]\n',
     'could not determine a constructor for the tag'),
    ('a0: &a0 [x, x, x, x, x, x, x, x, x]\n' + ''.join(
        f'a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * 9) + ']\n' for k in range(1, 9))
     + 'parameters: *a8\n', 'aliases expand to more than 100000 values'),
    ('parameters: {step_size: 90.0, step_size: 100.0}\n', "key 'step_size' given twice"),
    (gait_text(step_size=10 ** 400), "parameter 'step_size' must be a number"),
    ('parameters: [' * 5000, 'exceeded maximum nesting depth'),
    ('parameters:\n  step_size: 1\n\tstep_duration: 2\n', 'found a tab character'),
])
def test_a_gait_file_is_data_never_code(tmp_path, text, reason):
    """Python-object tags are refused and never run (the marker file they would write does not
    appear), an alias bomb is refused before it expands (9^9 values), a key given twice is
    refused instead of the last one silently winning, a number past float's range or nesting
    past libyaml's limit is refused: each a one-line GaitParameterError naming the file."""
    marker = tmp_path / 'ran'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('{marker}', str(marker)))
    t0 = time.monotonic()
    with pytest.raises(GaitParameterError) as err:
        load_gait(bad)
    msg = str(err.value)
    assert reason in msg and msg.startswith(f'{bad}: ') and '\n' not in msg, msg
    assert not marker.exists()
    assert time.monotonic() - t0 < 5.0          # a bomb is refused, not expanded


def _run_folder(tmp_path: Path) -> Path:
    from aibo_gait_ros.bench._fuzz_files import make_run_folder
    return make_run_folder(tmp_path / 'run')


@pytest.mark.parametrize('change', [
    lambda d: d.update(part=['robot1']),          # was AttributeError in part_robot
    lambda d: d.update(robots=2.5),               # was accepted, then range() failed
    lambda d: d.update(max_evaluations=float('nan')),     # NaN < 1 is False: was accepted
    lambda d: d.update(seed=True),                # a boolean seed was seed 1
    'nested',                                     # was a RecursionError in json.loads
    'binary',                                     # bytes that are not text
])
def test_a_damaged_learn_json_refuses_resume_and_leaves_the_folder(tmp_path, change):
    """learn --resume of a folder whose learn.json is damaged: exit 1, one line naming
    learn.json, before any node starts, and every file of the folder as it was."""
    out = _run_folder(tmp_path)
    path = out / 'learn.json'
    if change == 'nested':
        path.write_text('[' * 100_000 + ']' * 100_000)
    elif change == 'binary':
        path.write_bytes(b'{"robot": "\xff\xfe"}')
    else:
        data = json.loads(path.read_text())
        change(data)
        path.write_text(json.dumps(data))
    before = snapshot(out)
    r = run('learn', '--resume', str(out))
    assert r.returncode == 1
    assert one_line(r).startswith(f'aibo-gait learn: {path}: ')
    assert snapshot(out) == before


@pytest.mark.parametrize('damage, reason', [
    (lambda b: b.replace(b'\n', b'\n\xff', 1), 'not UTF-8 text'),
    (lambda b: b.replace(b',told,', b',told,abc,', 1), 'fields, the header'),
    (lambda b: b.replace(b'\n', b'\n\x00', 1), 'a NUL character'),
])
def test_a_damaged_history_refuses_resume_before_a_node_starts(tmp_path, damage, reason):
    """learn --resume of a run whose history.csv is damaged inside the length its checkpoint
    records: one line naming history.csv from the command itself (the evolution manager
    would have found it only after the whole graph had started), the folder untouched."""
    out = _run_folder(tmp_path)
    history = out / 'history.csv'
    history.write_bytes(damage(history.read_bytes()))
    before = snapshot(out)
    r = run('learn', '--resume', str(out))
    assert r.returncode == 1
    line = one_line(r)
    assert line.startswith(f'aibo-gait learn: {history}: ') and reason in line, line
    assert snapshot(out) == before and not (out / 'params').exists()


def test_calibrate_from_a_binary_step_log_is_one_line(tmp_path):
    """calibrate-odometry --walks whose walk logs are binary: exit 2 and one line naming the
    log (it was a UnicodeDecodeError traceback); no calibration written."""
    for k in range(3):
        (tmp_path / f'w{k}.jsonl').write_bytes(bytes(range(256)) * 4)
    (tmp_path / 'walks.yaml').write_text(yaml.safe_dump({'walks': [
        {'log': f'w{k}.jsonl', 'moved': [1.0, 0.0, 0.0]} for k in range(3)]}))
    r = run('calibrate-odometry', '--walks', str(tmp_path / 'walks.yaml'),
            '--out', str(tmp_path / 'cal.yaml'))
    assert r.returncode == 2 and not (tmp_path / 'cal.yaml').exists()
    assert one_line(r).startswith(f'aibo-gait calibrate-odometry: {tmp_path / "w0.jsonl"}: '
                                  f'not a step log: no line is a step record')


@pytest.mark.parametrize('args, reason', [
    (['evaluate', '--seed', '-1'], 'aibo-gait evaluate: --seed must be in [0, 4294967295]'),
    (['evaluate', '--scenario', 'fixed', '--request', '1e300', '0', '0'],
     'aibo-gait evaluate: --request must be finite and within'),
    (['calibrate-odometry', '--seconds', 'inf'],
     'aibo-gait calibrate-odometry: --seconds must be in (2, 600]'),
    (['calibrate-odometry', '--seeds', '-3'],
     'aibo-gait calibrate-odometry: --seeds must be in [0, 4294967295], got -3'),
    (['learn', '--robots', '100000'], 'aibo-gait learn: robots must be <= 64, got 100000'),
    (['learn', '--seed', str(2 ** 64)], 'aibo-gait learn: seed must be <= 4294967295'),
])
def test_options_out_of_range_are_one_line_before_anything_starts(args, reason):
    """A seed numpy refuses, a request or a walk without end, a graph of 500,000 nodes, a seed
    past the nodes' 64-bit parameters: each one line and a non-zero exit before anything
    starts (they were tracebacks or endless runs)."""
    r = run(*args)
    assert r.returncode != 0 and one_line(r).startswith(reason), r.stderr[-2000:]


def test_report_of_a_folder_with_a_damaged_learn_json_is_one_line(tmp_path):
    """report DIR whose learn.json is not JSON: exit 2 and one line naming it."""
    out = _run_folder(tmp_path)
    (out / 'learn.json').write_text('{"robot": ')
    r = run('report', str(out))
    assert r.returncode == 2
    assert one_line(r).startswith(f'aibo-gait report: {out / "learn.json"}: not valid JSON')
