"""Tests of the evolution manager's bookkeeping (core.evolution.manager): dispatch, reports, re-queue,
attempt cap, budget, files, checkpoint and resume, seeding."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aibo_gait_ros.core.errors import ManagerError
from aibo_gait_ros.core.evolution.manager import (FLOOR_FITNESS, EvolutionManager,
                                                  ManagerSettings, Report, make_gait_id,
                                                  parse_gait_id)
from aibo_gait_ros.core.evolution.registry import build_optimizer
from aibo_gait_ros.core.evolution.run_files import RunFiles, seed_genes
from aibo_gait_ros.core.evolution.registry import optimizer_from_state
from aibo_gait_ros.core.schema import load_gait, load_schema

SCHEMA = load_schema()
X0 = load_gait(__import__('aibo_gait_ros.core.paths', fromlist=['config_dir']).config_dir()
               / 'gaits' / 'ers7_initial.yaml').as_array(SCHEMA)


def fitness_of(genes: np.ndarray) -> float:
    """A known positive function of the genes: exp(-|z - z0|^2 / 26), z in units of the radius."""
    z = (np.asarray(genes) - X0) / SCHEMA.radius
    return float(math.exp(-np.sum((z - 0.5) ** 2) / 26.0))


def new_manager(robots=('',), pop=4, **kw) -> EvolutionManager:
    opt = build_optimizer('paper', X0, SCHEMA, seed=3, population_size=pop)
    return EvolutionManager(opt, ManagerSettings(run_id='r1', robots=tuple(robots), **kw),
                            SCHEMA.names)


def ok(attempt, f=None) -> Report:
    return Report(attempt.gait_id, fitness_of(attempt.genes) if f is None else f, True)


def test_gait_id_format_round_trip():
    """docs/design.md: <run>/g<generation>/i<individual>/a<attempt>, parsed back; a file stem is no dispatch id."""
    gid = make_gait_id('run-7', 'g12/i3', 2)
    assert gid == 'run-7/g12/i3/a2'
    assert parse_gait_id(gid) == ('run-7', 'g12/i3', 2)
    assert parse_gait_id('ers7_initial') is None


def test_dispatch_one_candidate_per_free_robot_until_batch_is_out():
    """Three robots get three distinct members of generation 0; the fourth member goes to the first robot that is told; nothing while all four are out."""
    m = new_manager(robots=('a', 'b', 'c'), pop=4)
    first = m.dispatch(now=0.0)
    assert [a.robot for a in first] == ['a', 'b', 'c']
    assert [a.gait_id for a in first] == ['r1/g0/i0/a0', 'r1/g0/i1/a0', 'r1/g0/i2/a0']
    assert m.dispatch(now=0.1) == []                      # every robot busy
    out = m.on_report('b', ok(first[1]), wall=0.0)
    assert out.kind == 'told' and m.evaluations == 1
    second = m.dispatch(now=0.2)
    assert [(a.robot, a.gait_id) for a in second] == [('b', 'r1/g0/i3/a0')]
    m.on_report('a', ok(first[0]), wall=0.0)
    assert m.dispatch(now=0.3) == []                      # batch all out: wait for the generation


def test_invalid_report_requeues_as_new_attempt():
    """valid=false releases the candidate: the next dispatch walks the same genes under attempt 1."""
    m = new_manager(pop=3)
    a0 = m.dispatch(0.0)[0]
    out = m.on_report('', Report(a0.gait_id, 0.5, False, 'fallen'), wall=0.0)
    assert out.kind == 'requeued' and m.evaluations == 0 and out.row['outcome'] == 'invalid'
    a1 = m.dispatch(1.0)[0]
    assert a1.gait_id == 'r1/g0/i0/a1'
    np.testing.assert_array_equal(a1.genes, a0.genes)


def test_ignored_reports_change_nothing():
    """Unknown id, a closed id (duplicate), NaN/inf fitness, a negative fitness the paper refuses, an id in flight on another robot: ignored, state unchanged."""
    m = new_manager(robots=('a', 'b'), pop=4)
    a, b = m.dispatch(0.0)
    m.on_report('a', ok(a), wall=0.0)
    a2 = m.dispatch(0.0)[0]
    before = json.dumps(m.checkpoint(), sort_keys=True)
    cases = [('a', Report('r1/g9/i9/a0', 0.5, True), 'unknown id'),
             ('a', Report(a.gait_id, 0.5, True), 'told already'),
             ('a', Report(a2.gait_id, math.nan, True), 'not finite'),
             ('a', Report(a2.gait_id, math.inf, True), 'not finite'),
             ('a', Report(a2.gait_id, -0.1, True), 'refused'),
             ('a', Report(b.gait_id, 0.5, True), 'another robot')]
    for robot, rep, why in cases:
        out = m.on_report(robot, rep, wall=0.0)
        assert out.kind == 'ignored' and why in out.reason and out.row is None
    assert json.dumps(m.checkpoint(), sort_keys=True) == before


def test_timeout_on_the_given_clock_requeues():
    """An attempt fails once more than `timeout` seconds passed since its dispatch, not at or before."""
    m = new_manager(pop=3, timeout=10.0)
    a0 = m.dispatch(100.0)[0]
    assert m.check_timeouts(110.0, wall=0.0) == []
    (out,) = m.check_timeouts(110.5, wall=0.0)
    assert out.kind == 'requeued' and out.row['outcome'] == 'timeout'
    assert m.dispatch(111.0)[0].gait_id == 'r1/g0/i0/a1'
    # the late report of the timed-out attempt is a closed id now
    assert m.on_report('', ok(a0), wall=0.0).kind == 'ignored'


def test_restart_clock_delays_the_timeout():
    """An attempt whose clock was restarted at t=105 (no engine subscribed until then) times out after 115, not after 110."""
    m = new_manager(pop=3, timeout=10.0)
    m.dispatch(100.0)
    m.restart_clock('', 105.0)
    assert m.check_timeouts(114.0, wall=0.0) == []
    assert len(m.check_timeouts(115.5, wall=0.0)) == 1


def test_attempt_cap_tells_the_floor_fitness():
    """After max_attempts=3 failures (invalid, timeout, invalid) the individual is told 5e-324, never dropped."""
    m = new_manager(pop=3, max_attempts=3, timeout=1.0)
    a = m.dispatch(0.0)[0]
    m.on_report('', Report(a.gait_id, 0.0, False), wall=0.0)
    a = m.dispatch(0.0)[0]
    m.check_timeouts(5.0, wall=0.0)
    a = m.dispatch(5.0)[0]
    out = m.on_report('', Report(a.gait_id, 0.0, False), wall=0.0)
    assert out.kind == 'floor' and a.gait_id == 'r1/g0/i0/a2'
    assert FLOOR_FITNESS == 5e-324 and m.optimizer.batch_fitnesses()['g0/i0'] == FLOOR_FITNESS
    assert m.evaluations == 1 and m.floors == 1
    assert m.dispatch(6.0)[0].key == 'g0/i1'


def test_budget_stops_dispatch_and_marks_done():
    """max_evaluations=5 with two robots: exactly 5 evaluations are dispatched and told, then done."""
    m = new_manager(robots=('a', 'b'), pop=3, max_evaluations=5)
    dispatched = []
    for _ in range(20):
        for att in m.dispatch(0.0):
            dispatched.append(att)
        if not m.in_flight:
            break
        for robot, att in list(m.in_flight.items()):
            m.on_report(robot, ok(att), wall=0.0)
    assert len(dispatched) == 5 and m.evaluations == 5 and m.done
    assert m.dispatch(0.0) == [] and m.status().done


def drive(m: EvolutionManager, files: RunFiles | None, reports: int, *, order=None,
          invalid_every: int = 0) -> list[str]:
    """Serve every robot until `reports` reports were handled; reports arrive in `order` (a
    permutation function of the in-flight list); every `invalid_every`-th report is invalid."""
    ids = []
    n = 0
    while n < reports:
        for att in m.dispatch(float(n)):
            ids.append(att.gait_id)
            if files:
                files.write_checkpoint(m)
        flying = list(m.in_flight.values())
        if order:
            flying = order(flying)
        for att in flying:
            if n >= reports:
                break
            n += 1
            bad = invalid_every and n % invalid_every == 0
            out = m.on_report(att.robot, Report(att.gait_id, fitness_of(att.genes), not bad),
                              wall=float(n))
            if files and out.row is not None:
                files.append_history(out.row)
                files.write_checkpoint(m)
    return ids


def test_ids_never_repeat_and_out_of_order_arrival_gives_the_same_run():
    """Three robots, reports in reverse order with every 4th invalid: gait ids are unique, and the optimizer ends in the same state as with in-order reports."""
    runs = []
    for order in (None, lambda xs: xs[::-1]):
        m = new_manager(robots=('r1', 'r2', 'r3'), pop=5)
        ids = drive(m, None, 60, order=order, invalid_every=4)
        assert len(ids) == len(set(ids))
        runs.append(m)
    assert runs[0].evaluations == runs[1].evaluations == 45
    state = [r.optimizer.state_dict() for r in runs]
    for s in state:
        s['batch_told'] = s.pop('told')
    assert state[0]['rng'] == state[1]['rng'] and state[0]['batch'] == state[1]['batch']
    assert runs[0].result().key == runs[1].result().key


def test_checkpoint_resume_continues_identically(tmp_path):
    """Killed after 13 reports (one attempt in flight, one history row past the checkpoint), a resumed manager ends with the optimizer state of an uninterrupted run."""
    ref = new_manager(pop=4)
    drive(ref, None, 30)

    files = RunFiles(tmp_path / 'run', SCHEMA.names)
    files.start()
    m = new_manager(pop=4)
    drive(m, files, 13)
    m.dispatch(99.0)
    files.write_checkpoint(m)                       # the dispatch's checkpoint
    in_flight = list(m.in_flight.values())[0]
    files.append_history({'time': 'torn'})          # a row whose checkpoint never got written
    rows_at_kill = m.history_rows

    files2 = RunFiles(tmp_path / 'run', SCHEMA.names)
    data = files2.load_checkpoint()
    m2, abandoned = EvolutionManager.from_checkpoint(data, optimizer_from_state(data['optimizer']))
    files2.cut_history(data)
    assert abandoned == [in_flight.gait_id]
    assert len(files2.read_history()) == rows_at_kill == 13
    again = m2.dispatch(0.0)[0]
    assert again.key == in_flight.key and again.attempt == in_flight.attempt + 1
    assert m2.on_report('', ok(in_flight), wall=0.0).kind == 'ignored'   # abandoned id
    files2.append_history(m2.on_report('', ok(again), wall=0.0).row)
    drive(m2, files2, 30 - 14)
    assert m2.optimizer.state_dict() == ref.optimizer.state_dict()
    assert len(files2.read_history()) == 30


def test_best_gait_file_loads_and_seeds_a_new_run(tmp_path):
    """best_gait.yaml loads with core.schema.load_gait and seeds a new run from the file or its directory, as does history.csv alone."""
    files = RunFiles(tmp_path / 'old', SCHEMA.names)
    files.start()
    m = new_manager(pop=4)
    drive(m, files, 8)
    path = files.write_best(m.result(), run_id='r1', robot='ers7')
    gait = load_gait(path, SCHEMA)
    assert gait.gait_id == 'best_gait' and gait.metadata['source_gait_id'] == f'r1/{m.result().key}'
    np.testing.assert_allclose(gait.as_array(SCHEMA), m.result().x)
    for src in (path, tmp_path / 'old'):
        genes, _ = seed_genes(src, SCHEMA)
        np.testing.assert_allclose(genes, m.result().x)
    path.unlink()
    genes, where = seed_genes(tmp_path / 'old', SCHEMA)
    np.testing.assert_allclose(genes, m.result().x)
    assert 'history.csv' in where
    with pytest.raises(ManagerError):
        seed_genes(tmp_path / 'nothing', SCHEMA)


def test_settings_validation():
    """Empty run id, duplicate robots, non-positive timeout or attempts are refused."""
    for kw in ({'run_id': ''}, {'run_id': 'a', 'robots': ('x', 'x')},
               {'run_id': 'a', 'timeout': 0.0}, {'run_id': 'a', 'max_attempts': 0},
               {'run_id': 'a', 'robots': ()}):
        with pytest.raises(ManagerError):
            ManagerSettings(**kw)
    with pytest.raises(ManagerError):
        build_optimizer('nope', X0, SCHEMA, seed=0)


def test_reevaluation_requests_get_new_attempt_numbers_and_survive_requeue():
    """With the re-evaluation wrapper, a re-evaluated individual is dispatched under its key with the next attempt number; an invalid re-evaluation is re-queued and the wrapper's count still grows."""
    opt = build_optimizer('paper', X0, SCHEMA, seed=1, population_size=3,
                          reevaluation={'top_k': 1, 'max_share': 0.5})
    m = EvolutionManager(opt, ManagerSettings(run_id='r', robots=('a', 'b')), SCHEMA.names)
    seen: list[str] = []
    invalidated = False
    while m.evaluations < 9:
        for att in m.dispatch(0.0):
            seen.append(att.gait_id)
        for robot, att in list(m.in_flight.items()):
            bad = att.candidate.repeat > 0 and not invalidated
            invalidated = invalidated or bad
            m.on_report(robot, Report(att.gait_id, fitness_of(att.genes), not bad), wall=0.0)
    reeval = [g for g in seen if parse_gait_id(g)[2] > 0]
    assert invalidated and len(seen) == len(set(seen))
    # the first re-evaluation (a1) failed and was re-sent as a2
    key = parse_gait_id(reeval[0])[1]
    assert [g for g in seen if parse_gait_id(g)[1] == key][1:3] == [f'r/{key}/a1', f'r/{key}/a2']
    assert opt.reevaluations >= 1
