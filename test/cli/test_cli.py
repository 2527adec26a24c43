"""The aibo-gait command: help, evaluate --json, bench --json, clear errors."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

AIBO_GAIT = Path(sys.prefix) / 'bin' / 'aibo-gait'
GAITS = Path(sys.prefix) / 'share' / 'aibo_gait_ros' / 'config' / 'gaits'


def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(AIBO_GAIT), *args], capture_output=True, text=True,
                          timeout=timeout, cwd='/')


def test_help_lists_the_subcommands_of_the_design():
    """--help names every subcommand (docs/design.md, "Commands"), and none that is not built."""
    r = run('--help')
    assert r.returncode == 0
    for sub in ('learn', 'evaluate', 'calibrate-odometry', 'report', 'bench', 'test'):
        assert sub in r.stdout, sub
    assert 'not yet' not in r.stdout and 'issue' not in r.stdout


def test_evaluate_prints_one_json_object_with_the_design_fields():
    """evaluate --json: one object with fitness, error, vibration, fell, steps and the three
    speed triples; the request is "as fast as possible" for the ERS-210 (0.45 m/s)."""
    r = run('evaluate', '--robot', 'ers210', '--gait', str(GAITS / 'ers210_table1_initial.yaml'),
            '--seconds', '4', '--seed', '2', '--json')
    assert r.returncode == 0, r.stderr
    lines = [li for li in r.stdout.splitlines() if li.strip()]
    assert len(lines) == 1
    d = json.loads(lines[0])
    for k in ('fitness', 'error', 'vibration', 'fell', 'steps'):
        assert k in d, k
    for k in ('speed_ground_truth', 'speed_odometry', 'requested'):
        assert set(d[k]) == {'x', 'y', 'theta'}, k
    assert d['requested']['x'] == 0.45            # docs/design.md
    assert d['fell'] is False and d['speed_ground_truth']['x'] > 0.1


def test_evaluate_bad_gait_file_is_a_one_line_error(tmp_path):
    """A gait file with a NaN parameter: exit 1 and one line naming the parameter."""
    data = yaml.safe_load((GAITS / 'ers7_initial.yaml').read_text())
    data['parameters']['step_size'] = float('nan')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(data))
    r = run('evaluate', '--gait', str(bad), '--json')
    assert r.returncode == 1
    err = [li for li in r.stderr.splitlines() if li.strip()]
    assert len(err) == 1 and "'step_size' is not finite" in err[0]
    assert r.stdout == ''


def test_bench_sim_prints_json_with_its_baseline_ratio():
    """bench sim --json: steps per second, real-time factor and the ratio to raw mj_step."""
    r = run('bench', 'sim', '--json', '--no-write', '-o', 'seconds=1')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d['steps_per_second'] > 0 and d['real_time_factor'] > 0
    assert 'core_cost_ratio' in d


def test_report_of_a_folder_without_history_is_refused(tmp_path):
    """report DIR on a folder that is not a learn results folder: exit 2 with the reason."""
    r = run('report', str(tmp_path))
    assert r.returncode == 2 and 'not a learn results folder' in r.stderr


def test_learn_refuses_a_negative_restart_every_before_starting_anything(tmp_path):
    """learn --restart-every -1: a one-line reason from LearnOptions, no results folder."""
    out = tmp_path / 'run'
    r = run('learn', '--restart-every', '-1', '--out-dir', str(out))
    assert r.returncode == 1, r.stderr
    err = [li for li in r.stderr.splitlines() if li.strip()]
    assert err == ['aibo-gait learn: restart_every must be >= 0, got -1']
    assert not out.exists()


def test_local_dds_defaults_keep_what_the_user_chose():
    """ensure_local_dds: loopback discovery, a domain id and UDP transport on an empty
    environment; each one the user set is left alone."""
    from aibo_gait_ros.cli import ensure_local_dds
    env = ensure_local_dds({})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'
    assert 0 < int(env['ROS_DOMAIN_ID']) <= 100
    mine = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTDDS_BUILTIN_TRANSPORTS': 'SHM',
            'ROS_DOMAIN_ID': '7'}
    assert {k: ensure_local_dds(dict(mine))[k] for k in mine} == mine


def test_calibrate_odometry_writes_a_rigid_calibration_with_cross_terms_and_a_slip_table(
        tmp_path):
    """calibrate-odometry, one training seed, 4 s walks: the file's odometry is the rigid fit,
    it has the three cross terms and one slip-table entry per calibration motion (8), it loads;
    the printout names the held-out seed. --odom-source exact --no-cross --no-slip-table
    writes gains only."""
    from aibo_gait_ros.core.odometry.calibration import MOTIONS, load_calibration
    out = tmp_path / 'cal.yaml'
    r = run('calibrate-odometry', '--seeds', '101', '--seconds', '4', '--out', str(out),
            timeout=300.0)
    assert r.returncode == 0, r.stderr
    cal = load_calibration(out)
    assert cal.odom_source == 'rigid' and cal.heading_source == 'measured'
    assert len(cal.slip_table) == len(MOTIONS) and any(cal.cross)
    assert 'held-out seed 0' in r.stdout and 'slip-table' in r.stdout
    plain = tmp_path / 'plain.yaml'
    r = run('calibrate-odometry', '--seeds', '101', '--seconds', '4', '--out', str(plain),
            '--odom-source', 'exact', '--no-cross', '--no-slip-table', timeout=300.0)
    assert r.returncode == 0, r.stderr
    cal = load_calibration(plain)
    assert cal.odom_source == 'exact' and cal.cross == (0.0, 0.0, 0.0) and not cal.slip_table


def test_calibrate_odometry_from_measured_walks(tmp_path):
    """--walks: simulated walks written as the node's step logs (one cut mid-line, as by a
    crash) and their end poses in a walks file; the command fits exactly what the core's
    calibrate_from_walks fits on the same walks (no simulator involved), names the cut line,
    and a file with two walks ends with a one-line reason."""
    from aibo_gait_ros.core.odometry.calibration import load_calibration
    from aibo_gait_ros.core.odometry.step_log import step_record
    from aibo_gait_ros.core.odometry.walks import calibrate_from_walks
    from aibo_gait_ros.core.trial.calibration import calibration_walks, trial_walk
    from aibo_gait_ros.core.paths import default_gait
    from aibo_gait_ros.core.schema import load_gait
    trials = calibration_walks('ers7', load_gait(default_gait('ers7')), seeds=(101,),
                               seconds=4.0)
    walks = [trial_walk(t, name=f'{k} (walk{k}.jsonl)') for k, t in enumerate(trials)]
    entries = []
    for k, (t, w) in enumerate(zip(trials, walks)):
        text = ''.join(json.dumps(step_record(s)) + '\n' for s in t.steps)
        if k == 0:
            text += text.splitlines()[-1][:30]         # a last line cut off
        (tmp_path / f'walk{k}.jsonl').write_text(text)
        entries.append({'log': f'walk{k}.jsonl', 'moved': list(w.moved), 'from': 1.0})
    (tmp_path / 'walks.yaml').write_text(yaml.safe_dump(
        {'robot': 'ers7', 'gait': 'ers7_initial', 'walks': entries}))
    out = tmp_path / 'cal.yaml'
    r = run('calibrate-odometry', '--walks', str(tmp_path / 'walks.yaml'), '--out', str(out))
    assert r.returncode == 0, r.stderr
    assert 'walk0.jsonl:' in r.stderr and 'skipped' in r.stderr
    cal = load_calibration(out)
    core = calibrate_from_walks(walks, robot='ers7', gait='ers7_initial', odom_source='rigid',
                                cross=True, table=True)
    assert (cal.robot, cal.gait, cal.odom_source, cal.steps) == (
        'ers7', 'ers7_initial', 'rigid', core.steps)
    for f in ('scale', 'cross', 'twist_variance'):
        assert getattr(cal, f) == getattr(core, f), f
    assert cal.slip_table == core.slip_table and len(cal.slip_table) == len(walks)
    assert f'{len(walks)} walks' in r.stdout and 'wrote' in r.stdout
    (tmp_path / 'two.yaml').write_text(yaml.safe_dump({'walks': entries[:2]}))
    r = run('calibrate-odometry', '--walks', str(tmp_path / 'two.yaml'),
            '--out', str(tmp_path / 'x.yaml'))
    assert r.returncode == 2 and not (tmp_path / 'x.yaml').exists()
    assert r.stderr.strip().splitlines()[-1] == (
        'aibo-gait calibrate-odometry: calibration needs at least 3 walks, got 2')


@pytest.mark.parametrize('args, reason', [
    (['learn', '--out-dir', '/proc/no/such/folder'],
     'aibo-gait learn: cannot write the results folder /proc/no/such/folder: '),
    (['learn', '--initial-gait', '/no/such/gait.yaml'],
     'aibo-gait learn: --initial-gait: /no/such/gait.yaml: cannot read gait file'),
    (['evaluate', '--seconds', 'inf'], 'aibo-gait evaluate: --seconds must be in (0, 3600]'),
])
def test_bad_options_are_one_line_errors_before_anything_starts(args, reason):
    """A results folder that cannot be made, a start gait that cannot be read, an infinite
    walk: each is one line on stderr and a non-zero exit, no traceback, no node started."""
    r = run(*args)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(reason), r.stderr[-2000:]


def _saved_run(out: Path, **options) -> None:
    import dataclasses

    from aibo_gait_ros.learn.options import OPTIONS_FILE, LearnOptions
    out.mkdir(parents=True)
    opts = LearnOptions(out_dir=str(out), **options)
    (out / OPTIONS_FILE).write_text(json.dumps(dataclasses.asdict(opts)))


def test_resume_refuses_options_that_differ_from_the_runs_own(tmp_path):
    """--resume DIR --seed 3 of a run started with seed 0: refused with one line naming the
    option, instead of silently continuing with seed 0."""
    out = tmp_path / 'run'
    _saved_run(out, seed=0, optimizer='paper')
    r = run('learn', '--resume', str(out), '--seed', '3')
    assert r.returncode != 0
    assert r.stderr.strip().splitlines() == [
        f'aibo-gait learn: --resume continues the run in {out} with its own options: --seed 3 '
        f'differs from its 0 (start a new run for other options)']


def test_a_folder_in_use_by_another_learn_is_refused(tmp_path):
    """While one aibo-gait learn holds a results folder's lock (here this test, through the
    same lock_folder), a second learn there is refused with one line and exit 2, before it
    writes anything; once the lock is released the folder is free again."""
    from aibo_gait_ros.learn.run import LOCK_FILE, lock_folder
    out = tmp_path / 'run'
    _saved_run(out)
    before = (out / 'learn.json').read_text()
    held = lock_folder(out)
    try:
        r = run('learn', '--resume', str(out))
        assert r.returncode == 2
        assert r.stderr.strip().splitlines() == [
            f'aibo-gait learn: {out} is in use by another aibo-gait learn (pid {os.getpid()}); '
            f'one run per folder']
        assert (out / 'learn.json').read_text() == before
    finally:
        held.close()
    again = lock_folder(out)
    assert again is not None and (out / LOCK_FILE).read_text().strip() == str(os.getpid())
    again.close()
