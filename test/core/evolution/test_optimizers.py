"""Tests of the ask/tell contract, the peers, the re-evaluation wrapper, the registry and run()."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aibo_gait_ros.core.evolution.asktell import BatchOptimizer, Candidate
from aibo_gait_ros.core.errors import CandidateError, OptimizerError
from aibo_gait_ros.core.evolution.kohl_stone import KohlStone, KohlStoneSettings
from aibo_gait_ros.core.evolution.one_plus_one import OnePlusOne, OnePlusOneSettings
from aibo_gait_ros.core.evolution.random_search import RandomSearch, RandomSearchSettings
from aibo_gait_ros.core.evolution.reevaluation import ReEvaluating, ReEvaluationSettings
from aibo_gait_ros.core.evolution.registry import (OPTIMIZERS, make_optimizer,
                                                   optimizer_from_state, run)

# A 26-gene problem in mixed units: gene i has scale s_i spanning 2.5 decades, bounds +-5 s_i,
# mutation radius 0.5 s_i (a tenth of the range, like a schema); the seed is z = x/s = 1 everywhere.
DIM = 26
SCALE = 10.0 ** np.linspace(-1.0, 1.5, DIM)
LOWER, UPPER, RADIUS = -5.0 * SCALE, 5.0 * SCALE, 0.5 * SCALE
X0 = 1.0 * SCALE


def sphere(x: np.ndarray) -> float:
    """Noise-free objective (minimised): pycma's sphere in the scaled coordinates z = x/s."""
    z = np.asarray(x) / SCALE
    return float(np.sum(z * z))


F0 = sphere(X0)     # 26


def noisy_fitness(seed: int, noise: float = 0.1, k: float = 50.0):
    """Maximised fitness exp(-k f_noisy / f0) (the shape of eq. 15), with pycma's multiplicative noise
    model f * exp(noise * N(0,1)) (cma.ff.noisysphere), drawn from its own Generator."""
    rng = np.random.default_rng(seed)

    def evaluate(x: np.ndarray) -> float:
        return float(math.exp(-k * sphere(x) * math.exp(noise * rng.standard_normal()) / F0))
    return evaluate


SMALL = dict(x0=np.array([1.0, 2.0, 3.0]), lower=np.zeros(3), upper=np.full(3, 10.0),
             radius=np.array([0.5, 1.0, 2.0]))

ALL = sorted(OPTIMIZERS) + ['cmaes+noise', 'paper+reevaluation']


def build(name: str, seed: int = 0, problem: dict | None = None):
    """An optimizer by test name: registry name, or a variant with noise handling / re-evaluation."""
    p = problem or SMALL
    if name == 'cmaes+noise':
        return make_optimizer('cmaes', p['x0'], p['lower'], p['upper'], p['radius'], seed=seed,
                              noise_handling=True, popsize=6)
    if name == 'paper+reevaluation':
        return make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'], seed=seed,
                              reevaluation={'top_k': 2, 'min_evaluations': 2})
    return make_optimizer(name, p['x0'], p['lower'], p['upper'], p['radius'], seed=seed)


def small_fitness(x: np.ndarray) -> float:
    """Deterministic positive fitness, peaked at (5, 5, 5)."""
    return float(math.exp(-np.sum((np.asarray(x) - 5.0) ** 2) / 10.0))


# ----------------------------------------------------------------------------- the contract
@pytest.mark.parametrize('name', ALL)
def test_async_subset_out_of_order_advances_only_when_complete(name):
    """ask() hands out each member once, tell() takes subsets in any order, the generation advances when all are told."""
    opt = build(name)
    first = opt.ask_candidates()
    assert first and all(isinstance(c, Candidate) for c in first)
    assert opt.ask_candidates() == []                    # everything is out: nothing to hand out
    gen = opt.generation
    for c in reversed(first):                            # one by one, the last asked first
        assert opt.generation == gen and opt.ask() == []
        opt.tell([c], [small_fitness(c.x)])
    assert opt.generation == gen + 1
    nxt = opt.ask_candidates()
    assert nxt and {c.key for c in nxt}.isdisjoint({c.key for c in first} if 'reevaluation' not in name else set())


@pytest.mark.parametrize('name', sorted(OPTIMIZERS))
def test_arrival_order_does_not_change_the_next_batch(name):
    """Telling a batch in shuffled order gives the same next batch as telling it in order."""
    a, b = build(name, seed=5), build(name, seed=5)
    ca, cb = a.ask_candidates(), b.ask_candidates()
    a.tell(ca, [small_fitness(c.x) for c in ca])
    order = np.random.default_rng(1).permutation(len(cb))
    b.tell([cb[i] for i in order], [small_fitness(cb[i].x) for i in order])
    assert all(np.array_equal(x, y) for x, y in zip(a.ask(), b.ask()))


def test_keys_limit_release_and_plain_arrays():
    """Keys are g<gen>/i<index>; ask(limit) hands out at most limit; release() re-offers; plain arrays and keys work in tell."""
    opt = build('paper')
    two = opt.ask_candidates(limit=2)
    assert [c.key for c in two] == ['g0/i0', 'g0/i1'] and [c.generation for c in two] == [0, 0]
    assert np.array_equal(np.asarray(two[0]), two[0].x)
    opt.release([two[1]])
    again = opt.ask_candidates(limit=1)
    assert again[0].key == 'g0/i1'
    rest = opt.ask()                                     # plain arrays, the 13 still free
    assert len(rest) == 13 and all(isinstance(x, np.ndarray) and not x.flags.writeable for x in rest)
    opt.tell(rest[1:], [1.0] * 12)                       # by value; g0/i2 stays out
    opt.tell(['g0/i1', two[0]], [1.0, 1.0])              # by key and by Candidate
    assert opt.generation == 0 and len(opt.outstanding()) == 1
    opt.release()
    last = opt.ask_candidates()
    assert [c.key for c in last] == ['g0/i2']
    opt.tell(last, [2.0])
    assert opt.generation == 1 and opt.evaluations == 15


def test_bad_tells_raise_and_change_nothing():
    """Unknown, modified, already-told or stale candidates raise CandidateError and leave the state untouched."""
    opt = build('paper')
    cands = opt.ask_candidates()
    opt.tell(cands[:1], [1.0])
    before = json.dumps(opt.state_dict())
    for bad in (['g9/i0'], [cands[0]], [cands[1].x + 1e-9], [cands[2], cands[2]]):
        with pytest.raises(CandidateError):
            opt.tell(bad, [1.0] * len(bad))
    with pytest.raises(CandidateError):
        opt.tell(cands[1:3], [1.0])                      # lengths differ
    with pytest.raises(OptimizerError):
        opt.tell(cands[1:2], [float('nan')])
    assert json.dumps(opt.state_dict()) == before
    opt.tell(cands[1:], [1.0] * 14)
    with pytest.raises(CandidateError):                  # stale: generation 0 is over
        opt.tell(cands[:1], [1.0])


def test_identical_members_told_by_value():
    """Members with identical genes (copies) can be told by value, each once."""
    opt = build('paper')
    cands = opt.ask_candidates()
    opt.tell(cands, [1e-12] * 14 + [1.0])                # member 14 dominates: its copies follow
    xs = opt.ask()
    dup = [x for x in xs if sum(np.array_equal(x, y) for y in xs) > 1]
    assert len(dup) >= 2
    opt.tell(dup, [1.0] * len(dup))
    assert len(opt.batch_fitnesses()) == len(dup)


# ----------------------------------------------------------------------------- state
@pytest.mark.parametrize('name', ALL)
def test_state_round_trip_continues_bit_identically(name):
    """state_dict() survives json and from_state() continues exactly, mid-batch, with handed-out and told members."""
    opt = build(name, seed=2)
    evaluate = small_fitness
    for _ in range(3):                                   # a few complete generations
        c = opt.ask_candidates()
        opt.tell(c, [evaluate(x.x) for x in c])
    c = opt.ask_candidates()
    opt.tell(c[:1], [evaluate(c[0].x)])                  # one told, the rest handed out
    restored = optimizer_from_state(json.loads(json.dumps(opt.state_dict(), allow_nan=False)))
    assert type(restored) is type(opt)
    assert restored.state_dict() == opt.state_dict()
    for o in (opt, restored):
        o.release()
    trace = []
    for o in (opt, restored):
        xs = []
        for _ in range(4):
            cands = o.ask_candidates()
            xs.append(np.array([x.x for x in cands]))
            o.tell(cands, [evaluate(x.x) for x in cands])
        trace.append(xs)
    for x, y in zip(*trace):
        assert np.array_equal(x, y)
    assert opt.result().to_dict() == restored.result().to_dict()


@pytest.mark.parametrize('name', ALL)
def test_runs_reproducible_from_seed(name):
    """The same seed gives the same run; another seed gives another."""
    def trace(seed):
        opt = build(name, seed=seed)
        run(opt, small_fitness, 60)
        return opt.result().x
    assert np.array_equal(trace(7), trace(7))
    assert not np.array_equal(trace(7), trace(8))


def _cmaes_state(name: str = 'cmaes') -> dict:
    opt = build(name, seed=1)
    for _ in range(4):
        c = opt.ask_candidates()
        opt.tell(c, [small_fitness(x.x) for x in c])
    return json.loads(json.dumps(opt.state_dict(), allow_nan=False))


@pytest.mark.parametrize('name', ['cmaes', 'cmaes+noise'])
def test_cmaes_state_is_data_and_replays(name):
    """CMA-ES's checkpoint state is two seeds and the fitnesses of the finished batches (4
    generations here), nothing else: restoring replays them into pycma and arrives at the
    same current batch."""
    state = _cmaes_state(name)
    assert set(state['extra']) == {'seeds', 'batches'}
    assert len(state['extra']['batches']) == state['generation'] >= 4
    restored = optimizer_from_state(state)
    assert [c.x.tolist() for c in restored.current_batch()] == [m['x'] for m in state['batch']]


def test_cmaes_state_with_a_pickle_is_refused_without_running_it(tmp_path):
    """A checkpoint carrying a pickled pycma state (as older checkpoints did, or a crafted
    one whose unpickling runs a command) is refused with a clear error; the command never
    runs."""
    import base64
    import pickle

    marker = tmp_path / 'ran'

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), 'w'))

    state = _cmaes_state()
    state['extra'] = {'pycma': base64.b64encode(pickle.dumps(Payload())).decode('ascii')}
    with pytest.raises(OptimizerError, match='pickled CMA-ES state'):
        optimizer_from_state(state)
    assert not marker.exists()


@pytest.mark.parametrize('damage', ['fitness', 'seed', 'missing batch', 'nan', 'text'])
def test_cmaes_state_that_does_not_replay_is_refused(damage):
    """Edited fitnesses (their order reversed) or an edited seed replay to another batch; a missing batch, a NaN or a string
    is not a valid state: each is refused with a clear error instead of restoring a different
    strategy."""
    state = _cmaes_state()
    extra = state['extra']
    if damage == 'fitness':
        extra['batches'][1] = extra['batches'][1][::-1]      # CMA-ES sees only the ranks
    elif damage == 'seed':
        extra['seeds'][1] = (extra['seeds'][1] + 1) % 2**32
    elif damage == 'missing batch':
        extra['batches'].pop()
    elif damage == 'nan':
        extra['batches'][0][0] = float('nan')
    else:
        extra['batches'][0] = 'abc'
    with pytest.raises(OptimizerError, match='CMA-ES state'):
        optimizer_from_state(state)


def test_cmaes_leaves_global_numpy_random_alone():
    """pycma draws from numpy's global generator; the wrapper restores that state after each call."""
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    opt = build('cmaes+noise')
    run(opt, small_fitness, 50)
    assert np.array_equal(np.random.get_state()[1], before)


# ----------------------------------------------------------------------------- improvement
@pytest.mark.parametrize('reevaluate', [False, True])
@pytest.mark.parametrize('name', sorted(OPTIMIZERS) + ['cmaes+noise'])
def test_every_optimizer_improves_noisy_26d(name, reevaluate):
    """Within 600 evaluations of a 26-D noisy sphere (10 % multiplicative noise), the reported best is truly better than the seed.

    Threshold 0.95 f0: measured over seeds 0-9 (plain / wrapped), the worst true f(best)/f0 was
    paper 0.64 / 0.69, cmaes 0.03 / 0.08, cmaes+noise 0.09 / 0.13, one_plus_one 0.40 / 0.65,
    kohl_stone 0.14 / 0.16, random (local) 0.94 / 0.84; an optimizer that does not move
    (f/f0 = 1) or wanders off fails.
    """
    base = name.split('+')[0]
    settings = {'noise_handling': True} if name == 'cmaes+noise' else {}
    opt = make_optimizer(base, X0, LOWER, UPPER, RADIUS, seed=3,
                         reevaluation={} if reevaluate else None, **settings)
    result = run(opt, noisy_fitness(seed=103), 600)
    assert opt.evaluations == 600 and result.evaluations == 600
    assert np.all(result.x >= LOWER) and np.all(result.x <= UPPER)
    assert sphere(result.x) < 0.95 * F0
    if reevaluate:
        assert result.count >= 3


# ----------------------------------------------------------------------------- re-evaluation
def test_reevaluation_reports_best_mean_not_lucky_single():
    """A lucky single evaluation is not reported: the wrapper re-asks the top-k and reports the best mean over >= m evaluations (hand-computed)."""
    inner = RandomSearch(SMALL['x0'], SMALL['lower'], SMALL['upper'], SMALL['radius'],
                         np.random.default_rng(0), RandomSearchSettings(batch_size=4))
    opt = ReEvaluating(inner, ReEvaluationSettings(top_k=2, min_evaluations=2, max_evaluations=5,
                                                   max_share=0.5, average='arithmetic'))
    gen0 = opt.ask_candidates()
    assert [c.key for c in gen0] == ['g0/i0', 'g0/i1', 'g0/i2', 'g0/i3']
    opt.tell(gen0, [10.0, 5.0, 1.0, 0.5])                # i0 is lucky
    assert opt.result().key == 'g0/i0' and opt.result().count == 1   # nobody has 2 yet
    asked = opt.ask_candidates()
    reeval = [c for c in asked if c.repeat > 0]
    assert [(c.key, c.repeat) for c in reeval] == [('g0/i0', 1), ('g0/i1', 1)]
    assert len(asked) == 6                               # the two re-evaluations + 4 new members
    opt.tell(reeval, [0.0, 5.0])                          # i0 was luck: mean 5.0 (10+0)/2; i1 mean 5.0
    r = opt.result()
    assert r.count == 2 and r.fitness == pytest.approx(5.0) and r.key in ('g0/i0', 'g0/i1')
    new = [c for c in asked if c.repeat == 0]
    opt.tell(new, [6.0, 0.1, 0.1, 0.1])                   # g1/i0 single 6.0 beats the means but has 1 evaluation
    assert opt.result().fitness == pytest.approx(5.0)
    again = [c for c in opt.ask_candidates() if c.repeat > 0]
    # top-2 by mean now: g1/i0 (6.0, 1 eval) and one of g0/i0, g0/i1 (5.0)
    assert again[0].key == 'g1/i0' and again[0].repeat == 1
    opt.tell(again, [4.0, 5.0])                           # g1/i0 mean 5.0; the other 5.0 again
    assert opt.result().count >= 2 and opt.result().fitness == pytest.approx(5.0)
    assert opt.evaluations == 4 + 2 + 4 + 2


def test_reevaluation_geometric_mean_by_hand():
    """The default average is geometric: evaluations 2 and 8 give sqrt(2*8) = 4."""
    inner = RandomSearch(SMALL['x0'], SMALL['lower'], SMALL['upper'], SMALL['radius'],
                         np.random.default_rng(0), RandomSearchSettings(batch_size=2))
    opt = ReEvaluating(inner, ReEvaluationSettings(top_k=1, min_evaluations=2, max_share=0.5))
    opt.tell(opt.ask_candidates(), [2.0, 1.0])
    again = [c for c in opt.ask_candidates() if c.repeat > 0]
    assert [c.key for c in again] == ['g0/i0']
    opt.tell(again, [8.0])
    assert opt.result().key == 'g0/i0' and opt.result().fitness == pytest.approx(4.0)
    with pytest.raises(OptimizerError):
        opt.tell(opt.ask_candidates()[:1], [-1.0])


def test_reevaluation_waits_for_inner_members_and_requests():
    """The wrapper's ask mixes pending re-evaluations with inner members; an unknown request raises."""
    opt = build('paper+reevaluation')
    c = opt.ask_candidates()
    opt.tell(c, [small_fitness(x.x) for x in c])
    out = opt.ask_candidates(limit=1)
    assert out[0].repeat == 1                              # re-evaluations first
    with pytest.raises(CandidateError):
        opt.tell(['g7/i7'], [1.0])
    opt.release()
    assert opt.ask_candidates(limit=1)[0].key == out[0].key


# ----------------------------------------------------------------------------- peers in detail
def test_one_plus_one_success_rule_by_hand():
    """1/5th rule: a success multiplies sigma by exp(0.8/(d*0.8)) = exp(1/d), a failure by exp(-0.2/(d*0.8)); d = 1 + n/2 = 2.5 for n = 3."""
    opt = OnePlusOne(SMALL['x0'], SMALL['lower'], SMALL['upper'], SMALL['radius'],
                     np.random.default_rng(0), OnePlusOneSettings(reevaluate_parent=False))
    opt.tell(opt.ask_candidates(), [1.0])                 # the seed: parent fitness 1
    sigma0 = 1 / math.sqrt(3)
    opt.tell(opt.ask_candidates(), [2.0])                 # success
    assert opt.history[-1]['sigma'] == pytest.approx(sigma0 * math.exp(1 / 2.5))
    opt.tell(opt.ask_candidates(), [0.5])                 # failure
    assert opt.history[-1]['sigma'] == pytest.approx(sigma0 * math.exp(1 / 2.5 - 0.25 / 2.5))


def test_kohl_stone_step_by_hand():
    """One gene, fitness increasing in x: pi moves by eta*epsilon*radius upward; fitness peaked at pi: the 0 group wins and pi stays."""
    def one_gene(evaluate):
        opt = KohlStone(np.array([5.0]), np.array([0.0]), np.array([10.0]), np.array([0.5]),
                        np.random.default_rng(1), KohlStoneSettings(eta=2.0, epsilon=1.0))
        c = opt.ask_candidates()
        signs = {round(float(x.x[0]) - 5.0, 6) for x in c}
        assert signs == {-0.5, 0.0, 0.5}                   # all three groups present (seed 1)
        opt.tell(c, [evaluate(x.x) for x in c])
        return opt.policy()[0]
    assert one_gene(lambda x: float(x[0])) == pytest.approx(5.0 + 2.0 * 0.5)
    assert one_gene(lambda x: -float((x[0] - 5.0) ** 2)) == 5.0


def test_random_search_scopes():
    """'local' samples within local_scale*radius of the seed, 'bounds' anywhere in the bounds; the seed is evaluated first."""
    local = RandomSearch(X0, LOWER, UPPER, RADIUS, np.random.default_rng(0))
    xs = np.array(local.ask())
    assert np.array_equal(xs[0], X0) and np.all(np.abs(xs - X0) <= RADIUS)
    wide = RandomSearch(X0, LOWER, UPPER, RADIUS, np.random.default_rng(0),
                        RandomSearchSettings(scope='bounds', include_seed=False))
    xs = np.array(wide.ask())
    assert np.all(xs >= LOWER) and np.all(xs <= UPPER) and np.any(np.abs(xs - X0) > RADIUS)


def test_cmaes_noise_handling_adds_reevaluation_batches():
    """With noise handling, every CMA iteration is followed by a batch of re-evaluations near the ranked solutions."""
    opt = build('cmaes+noise')
    sizes = []
    for _ in range(6):
        c = opt.ask_candidates()
        sizes.append(len(c))
        opt.tell(c, [small_fitness(x.x) for x in c])
    assert sizes[0::2] == [6, 6, 6]                       # popsize 6, one evaluation each
    assert all(0 < s < 6 for s in sizes[1::2])            # pycma re-evaluates 2 + 6/20 of them
    assert any('noise_s' in h for h in opt.history)


# ----------------------------------------------------------------------------- registry, run
def test_registry_and_settings_validation():
    """The registry holds the five names; unknown names, unknown settings, bad bounds and seed+rng are refused."""
    assert set(OPTIMIZERS) == {'paper', 'cmaes', 'one_plus_one', 'kohl_stone', 'random'}
    assert all(issubclass(cls, BatchOptimizer) for cls in OPTIMIZERS.values())
    p = SMALL
    with pytest.raises(OptimizerError):
        make_optimizer('nope', p['x0'], p['lower'], p['upper'], p['radius'])
    with pytest.raises(OptimizerError):
        make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'], populaton_size=3)
    with pytest.raises(OptimizerError):
        make_optimizer('paper', p['x0'], p['upper'], p['lower'], p['radius'])
    with pytest.raises(OptimizerError):
        make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'],
                       np.random.default_rng(0), seed=1)
    opt = make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'], seed=0,
                         population_size=6, max_generations=2)
    assert len(opt.ask()) == 6
    assert isinstance(make_optimizer('random', p['x0'], p['lower'], p['upper'], p['radius'],
                                     reevaluation={'top_k': 1}), ReEvaluating)


def test_run_uses_exact_budget_and_stops():
    """run() makes exactly `budget` evaluations, or fewer when stop() fires (max_generations)."""
    calls = []

    def evaluate(x):
        calls.append(x)
        return small_fitness(x)
    p = SMALL
    opt = make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'], seed=0)
    result = run(opt, evaluate, 37)                       # 2 generations and 7 members of the third
    assert len(calls) == 37 and result.evaluations == 37 and opt.generation == 2
    opt = make_optimizer('paper', p['x0'], p['lower'], p['upper'], p['radius'], seed=0,
                         max_generations=2)
    assert run(opt, small_fitness, 1000).evaluations == 30 and opt.stop()


def test_reevaluation_makes_reported_fitness_less_optimistic():
    """The best single evaluation overstates the truth (a lucky draw); the wrapper's mean over repeats overstates it less.

    Optimism = log(reported fitness) - log(true fitness); over seeds 0-9 measured 7.3 on average
    for plain random search, 0.7 with the wrapper's geometric mean (docs/learning.md).
    """
    def optimism(reevaluation):
        opt = make_optimizer('random', X0, LOWER, UPPER, RADIUS, seed=4, reevaluation=reevaluation)
        result = run(opt, noisy_fitness(seed=104), 600)
        return math.log(result.fitness) - (-50.0 * sphere(result.x) / F0), result
    plain, _ = optimism(None)
    wrapped, result = optimism({})
    assert result.count >= 3
    assert plain > 2.0 and wrapped < plain / 2


def test_a_state_telling_individuals_outside_its_batch_is_refused():
    """A checkpoint's optimizer state whose told or handed indices lie outside its batch
    (``told: {"9": 1.0}`` with a batch of 4) is refused with one line, instead of resuming
    with a generation that can never complete."""
    opt = build('paper', seed=2)
    opt.ask_candidates(1)
    state = json.loads(json.dumps(opt.state_dict(), allow_nan=False))
    inner = state['state'] if 'state' in state else state
    inner['told'] = {'99': 1.0}
    with pytest.raises(OptimizerError, match=r'individuals \[99\] handed or told'):
        optimizer_from_state(state)
