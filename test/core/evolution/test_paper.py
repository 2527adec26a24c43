"""Statistical and exact tests of the paper's evolutionary algorithm (docs/design.md, eqs. 9-11).

Tolerances: with N independent draws, an observed frequency of an event of probability p has
binomial standard error sqrt(p(1-p)/N); a mean of a U(-r, r) variable has standard error
r/sqrt(3N). Every statistical check allows 5 standard errors: with the fixed seeds the right
implementation passes deterministically, and a wrong distribution (per-gene alpha, the literal
extracted sign of eq. 11, beta = alpha when fitnesses differ, ...) is off by tens of standard
errors, so it fails.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from aibo_gait_ros.core.errors import OptimizerError
from aibo_gait_ros.core.evolution.paper import (EXTRAPOLATE, INTERPOLATE, PaperEvolution,
                                                PaperSettings, breed, extrapolate, interpolate,
                                                interpolation_weight, mutate, select_parents)

N = 20000   # draws per statistical test


def binomial_ok(count: int, n: int, p: float, k: float = 5.0) -> bool:
    """|count/n - p| within k binomial standard errors."""
    return abs(count / n - p) <= k * np.sqrt(p * (1 - p) / n)


def line_position(child: np.ndarray, ga: np.ndarray, gb: np.ndarray) -> float:
    """u with child = gb + u (ga - gb); asserts the child is on the line through a and b."""
    d = ga - gb
    u = (child - gb) / d
    assert np.allclose(u, u[0], atol=1e-9), 'child not on the line a-b: alpha is not one per child'
    return float(u[0])


GA = np.array([1.0, -2.0, 10.0])
GB = np.array([3.0, 2.0, -5.0])


# ----------------------------------------------------------------------------- eq. (9)
def test_mutation_uniform_within_radius():
    """Eq. 9: each gene moves by U(-r_i, r_i): bounded by r_i, mean 0, half the mass within r_i/2."""
    rng = np.random.default_rng(1)
    radii = np.array([0.1, 5.0, 30.0])
    genes = np.array([1.0, -3.0, 100.0])
    deltas = np.array([mutate(genes, radii, rng) - genes for _ in range(N)])
    assert np.all(np.abs(deltas) <= radii)
    # mean of U(-r, r) is 0 with standard error r / sqrt(3N)
    assert np.all(np.abs(deltas.mean(axis=0)) <= 5 * radii / np.sqrt(3 * N))
    # P(|delta| < r/2) = 1/2 for a uniform draw
    for i in range(3):
        assert binomial_ok(int(np.sum(np.abs(deltas[:, i]) < radii[i] / 2)), N, 0.5)
    # genes are drawn independently: P(both positive) = 1/4
    assert binomial_ok(int(np.sum((deltas[:, 0] > 0) & (deltas[:, 1] > 0))), N, 0.25)


def test_mutation_does_not_touch_its_input():
    """mutate returns a new array and leaves the parent unchanged."""
    genes = np.array([1.0, 2.0])
    out = mutate(genes, np.array([1.0, 1.0]), np.random.default_rng(0))
    assert np.array_equal(genes, [1.0, 2.0]) and not np.array_equal(out, genes)


# ----------------------------------------------------------------------------- eq. (10)
def test_interpolation_equal_fitness_uniform_on_segment():
    """Eq. 10 with f_a = f_b: beta = alpha, so children are uniform on the segment a-b."""
    rng = np.random.default_rng(2)
    u = np.array([line_position(interpolate(GA, GB, 2.0, 2.0, rng), GA, GB) for _ in range(N)])
    assert np.all((u >= 0) & (u <= 1))
    for lo in np.arange(0, 1, 0.1):    # ten bins of probability 0.1 each
        assert binomial_ok(int(np.sum((u >= lo) & (u < lo + 0.1))), N, 0.1)


@pytest.mark.parametrize('fa, fb', [(3.0, 1.0), (1.0, 4.0)])
def test_interpolation_distribution_matches_eq10(fa, fb):
    """Eq. 10: P(beta <= b) = b f_b / (f_a (1-b) + b f_b), solved by hand from beta(alpha) for U(0,1) alpha."""
    rng = np.random.default_rng(3)
    beta = np.array([line_position(interpolate(GA, GB, fa, fb, rng), GA, GB) for _ in range(N)])
    for b in np.arange(0.1, 1.0, 0.1):
        p = b * fb / (fa * (1 - b) + b * fb)
        assert binomial_ok(int(np.sum(beta <= b)), N, p)


def test_interpolation_near_fitter_parent_when_it_dominates():
    """Eq. 10 with f_a = 100 f_b: P(beta > 0.9) = 1 - 0.9*1/(100*0.1 + 0.9) = 0.917 (hand-solved)."""
    rng = np.random.default_rng(4)
    beta = np.array([line_position(interpolate(GA, GB, 1.0, 0.01, rng), GA, GB) for _ in range(N)])
    assert binomial_ok(int(np.sum(beta > 0.9)), N, 1 - 0.9 * 0.01 / (1.0 * 0.1 + 0.9 * 0.01))
    # and symmetrically near b when b dominates
    beta_b = np.array([line_position(interpolate(GA, GB, 0.01, 1.0, rng), GA, GB) for _ in range(N)])
    assert binomial_ok(int(np.sum(beta_b < 0.1)), N, 1 - 0.9 * 0.01 / (1.0 * 0.1 + 0.9 * 0.01))


def test_interpolation_weight_by_hand():
    """beta = alpha f_a / (alpha f_a + (1-alpha) f_b): 0.5*3/(0.5*3+0.5*1) = 0.75; zero fitness falls back to alpha."""
    assert interpolation_weight(0.5, 3.0, 1.0) == pytest.approx(0.75)
    assert interpolation_weight(0.25, 0.0, 0.0) == 0.25
    with pytest.raises(OptimizerError):
        interpolation_weight(0.5, -1.0, 1.0)


# ----------------------------------------------------------------------------- eq. (11)
def test_extrapolation_equal_fitness_outside_segment_both_sides():
    """Eq. 11 with f_a = f_b: beta = 2 alpha, children outside the segment, uniform within one parent distance on either side."""
    rng = np.random.default_rng(5)
    u = np.array([line_position(extrapolate(GA, GB, 1.0, 1.0, rng), GA, GB) for _ in range(N)])
    # u < 0: beyond b by (1-beta); u > 1: beyond a by (beta-1); never strictly inside (0, 1)
    assert np.all((u <= 0) | (u >= 1))
    assert np.all((u >= -1) & (u <= 2))
    assert binomial_ok(int(np.sum(u >= 1)), N, 0.5)
    for lo in (-1.0, -0.5, 1.0, 1.5):    # four bins of probability 1/4 each
        assert binomial_ok(int(np.sum((u >= lo) & (u < lo + 0.5))), N, 0.25)


def test_extrapolation_beyond_fitter_parent():
    """Eq. 11 with f_a = 3 f_b: P(beyond a) = P(beta_10 >= 1/2) = 1 - 0.5/(3*0.5+0.5) = 0.75; with f_a = 100 f_b the child is near 2a - b."""
    rng = np.random.default_rng(6)
    u = np.array([line_position(extrapolate(GA, GB, 3.0, 1.0, rng), GA, GB) for _ in range(N)])
    assert np.all((u <= 0) | (u >= 1))
    assert binomial_ok(int(np.sum(u >= 1)), N, 0.75)
    u_dom = np.array([line_position(extrapolate(GA, GB, 1.0, 0.01, rng), GA, GB) for _ in range(N)])
    # beta = 2 beta_10 > 1.8 with the probability 0.917 computed for eq. 10 above: u = beta > 1.8
    assert binomial_ok(int(np.sum(u_dom > 1.8)), N, 1 - 0.9 * 0.01 / (1.0 * 0.1 + 0.9 * 0.01))
    u_b = np.array([line_position(extrapolate(GA, GB, 0.01, 1.0, rng), GA, GB) for _ in range(N)])
    assert binomial_ok(int(np.sum(u_b < -0.8)), N, 1 - 0.9 * 0.01 / (1.0 * 0.1 + 0.9 * 0.01))


def test_extrapolation_example_by_hand():
    """Eq. 11 for a = 0, b = 1 (one gene): beyond b gives 1 + (1-beta), beyond a gives -(beta-1)."""
    rng = np.random.default_rng(7)
    alpha = np.random.default_rng(7).random()      # the single draw extrapolate makes
    beta = 2 * alpha                                 # equal fitness
    child = extrapolate(np.array([0.0]), np.array([1.0]), 1.0, 1.0, rng)
    expected = 1 + (1 - beta) if beta < 1 else 0 - (beta - 1)
    assert child[0] == pytest.approx(expected)


# ----------------------------------------------------------------------------- selection
def test_selection_frequencies_match_fitness_shares():
    """Each parent is drawn with probability f_i / sum f; the two draws are independent (P(a == b) = sum p^2)."""
    rng = np.random.default_rng(8)
    f = np.array([1.0, 2.0, 3.0, 4.0, 0.0])
    p = f / f.sum()
    pairs = np.array([select_parents(f, rng) for _ in range(N)])
    draws = pairs.reshape(-1)
    for i in range(f.size):
        assert binomial_ok(int(np.sum(draws == i)), draws.size, p[i]) if p[i] > 0 else np.sum(draws == i) == 0
    assert binomial_ok(int(np.sum(pairs[:, 0] == pairs[:, 1])), N, float(np.sum(p ** 2)))   # 0.30


def test_selection_uniform_when_all_fitness_zero():
    """All-zero fitness (underflow of eq. 15) falls back to uniform selection."""
    rng = np.random.default_rng(9)
    draws = np.array([select_parents(np.zeros(4), rng) for _ in range(N)]).reshape(-1)
    for i in range(4):
        assert binomial_ok(int(np.sum(draws == i)), draws.size, 0.25)


def test_selection_rejects_negative_fitness():
    """Fitness-proportional selection needs fitness >= 0."""
    with pytest.raises(OptimizerError):
        select_parents(np.array([1.0, -0.5]), np.random.default_rng(0))


# ----------------------------------------------------------------------------- copy rule
def _population(n: int = 15, d: int = 4, seed: int = 10) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, d))


BOUNDS = (np.full(4, -100.0), np.full(4, 100.0))
RADIUS = np.full(4, 0.5)


@pytest.mark.parametrize('mode', [INTERPOLATE, EXTRAPOLATE])
def test_copy_rule_mutates_every_second_child(mode):
    """One dominant individual: (nearly) all 15 children are its copies (> 50 %), so children 1, 3, ..., 13 are mutated, 0, 2, ... stay copies."""
    pop = _population()
    f = np.full(15, 1e-9)
    f[6] = 1.0       # p(6) = 1/(1 + 14e-9): every child is a copy of 6
    off = breed(pop, f, mode, RADIUS, *BOUNDS, np.random.default_rng(11))
    assert off.most_copied == 6 and off.copies == 15
    assert np.array_equal(off.mutated, np.arange(15) % 2 == 1)
    for j in range(15):
        if j % 2 == 0:
            assert np.array_equal(off.genes[j], pop[6])
        else:
            delta = off.genes[j] - pop[6]
            assert np.all(np.abs(delta) <= RADIUS) and np.any(delta != 0)


def test_copy_rule_threshold_is_more_than_half():
    """With 15 children the rule fires at 8 copies of one individual and not at 7 (more than 50 %)."""
    pop = _population()
    f = np.full(15, 0.3 / 14)
    f[0] = 0.7          # P(copy of 0) = 0.49: 7 and 8 copies both occur among the seeds below
    seen = {}
    for seed in range(400):
        off = breed(pop, f, INTERPOLATE, RADIUS, *BOUNDS, np.random.default_rng(seed))
        seen.setdefault(off.copies, off)
        if 7 in seen and 8 in seen:
            break
    assert not seen[7].mutated.any()
    assert np.array_equal(seen[8].mutated, np.arange(15) % 2 == 1)


def test_no_mutation_without_copies_interpolation_stays_in_hull():
    """Equal fitness: no individual is copied 8 times (P ~ 1e-10), so children are pure crossovers, each on a segment between its parents."""
    pop = _population()
    off = breed(pop, np.ones(15), INTERPOLATE, RADIUS, *BOUNDS, np.random.default_rng(12))
    assert not off.mutated.any()
    for child, (a, b) in zip(off.genes, off.parents):
        if a == b:
            assert np.array_equal(child, pop[a])
        else:
            assert 0 <= line_position(child, pop[a], pop[b]) <= 1


def test_children_kept_in_bounds():
    """Genes are clipped into the bounds after extrapolation and mutation."""
    rng = np.random.default_rng(13)
    lower, upper = np.zeros(4), np.ones(4)
    pop = rng.uniform(0, 1, size=(15, 4))
    hit = False
    for mode in (EXTRAPOLATE, INTERPOLATE):
        for _ in range(20):
            f = rng.uniform(0, 1, 15) ** 8       # skewed: frequent copies and mutation
            off = breed(pop, f, mode, np.full(4, 2.0), lower, upper, rng)
            assert np.all(off.genes >= lower) and np.all(off.genes <= upper)
            hit |= bool(np.any(off.genes == 0.0) or np.any(off.genes == 1.0))
    assert hit   # extrapolation from a population filling the box must have hit a bound


# ----------------------------------------------------------------------------- the optimizer
X0 = np.array([10.0, -5.0, 0.5, 100.0])
LOWER = np.array([0.0, -20.0, 0.0, 50.0])
UPPER = np.array([20.0, 0.0, 1.0, 150.0])
R = np.array([1.0, 2.0, 0.1, 5.0])


def _optimizer(seed: int = 0, **settings) -> PaperEvolution:
    return PaperEvolution(X0, LOWER, UPPER, R, np.random.default_rng(seed), PaperSettings(**settings))


def test_initial_population_is_mutated_seed():
    """Generation 0: 15 members, each the seed mutated by eq. 9 (within one radius), all different."""
    opt = _optimizer()
    xs = opt.ask()
    assert len(xs) == 15
    for x in xs:
        assert np.all(np.abs(x - X0) <= R) and not np.array_equal(x, X0)
    assert len({tuple(x) for x in xs}) == 15
    assert np.array_equal(_optimizer(include_seed=True).ask()[0], X0)


def _pair_position(child: np.ndarray, population: np.ndarray) -> list[float]:
    """Line positions u of child on every line through two members it lies on."""
    out = []
    for a, b in itertools.combinations(range(len(population)), 2):
        d = population[a] - population[b]
        u = (child - population[b]) / d
        if np.allclose(u, u[0], atol=1e-9):
            out.append(float(u[0]))
    return out


def test_generations_alternate_interpolation_and_extrapolation():
    """Generation 1 children lie between two members of generation 0; generation 2 children lie outside such a segment."""
    opt = _optimizer(seed=3)
    rng = np.random.default_rng(30)
    populations = []
    for _ in range(3):
        cands = opt.ask_candidates()
        populations.append(np.array([c.x for c in cands]))
        opt.tell(cands, rng.uniform(0.5, 1.0, len(cands)))    # mild differences: few copies
    assert [h['next_crossover'] for h in opt.history[:2]] == [INTERPOLATE, EXTRAPOLATE]
    for gen, inside in ((1, True), (2, False)):
        assert not opt.history[gen - 1]['copy_rule']
        for child in populations[gen]:
            if any(np.array_equal(child, p) for p in populations[gen - 1]):
                continue      # a copy
            us = _pair_position(child, populations[gen - 1])
            assert us, 'child is not on any line through two parents'
            if inside:
                assert any(0 <= u <= 1 for u in us)
            else:
                assert any(u <= 0 or u >= 1 for u in us)
                assert not any(1e-9 < u < 1 - 1e-9 for u in us)


def test_optimizer_keeps_genes_in_bounds():
    """Over many generations with a skewed fitness, every asked gene set lies within the bounds."""
    opt = PaperEvolution(X0, LOWER, UPPER, R * 10, np.random.default_rng(4))
    rng = np.random.default_rng(5)
    at_bound = False
    for _ in range(30):
        cands = opt.ask_candidates()
        xs = np.array([c.x for c in cands])
        assert np.all(xs >= LOWER) and np.all(xs <= UPPER)
        at_bound |= bool(np.any(xs == LOWER) or np.any(xs == UPPER))
        opt.tell(cands, rng.uniform(0, 1, len(cands)) ** 30)   # one member usually dominates
    assert at_bound and any(h['copy_rule'] for h in opt.history)


def test_paper_rejects_negative_fitness():
    """The paper's selection needs fitness >= 0 (eq. 15 is positive): a negative one is refused."""
    opt = _optimizer()
    cands = opt.ask_candidates()
    with pytest.raises(OptimizerError):
        opt.tell(cands[:1], [-1.0])
    assert opt.evaluations == 0


def test_without_copy_rule_population_stays_in_initial_affine_hull():
    """Crossover alone (eqs. 10, 11) only forms affine combinations: with mild fitness differences the copy rule never fires and every later member lies in the affine hull of generation 0 (14-D for 15 members in 26-D)."""
    d = 26
    opt = PaperEvolution(np.zeros(d), np.full(d, -1e6), np.full(d, 1e6), np.ones(d),
                         np.random.default_rng(6))
    gen0 = np.array(opt.ask())
    opt.release()
    rng = np.random.default_rng(7)
    for _ in range(20):
        cands = opt.ask_candidates()
        opt.tell(cands, rng.uniform(0.9, 1.0, len(cands)))
    assert not any(h['copy_rule'] for h in opt.history)
    basis = (gen0[1:] - gen0[0]).T                            # (26, 14)
    offsets = (np.array([c.x for c in opt.current_batch()]) - gen0[0]).T
    coef = np.linalg.lstsq(basis, offsets, rcond=None)[0]
    assert np.linalg.matrix_rank(basis) == 14
    assert np.allclose(basis @ coef, offsets, atol=1e-6 * np.abs(offsets).max())


def test_restart_mutates_best_so_far_and_leaves_the_hull():
    """restart_every=3 (the paper's battery change): generation 3 is the best individual found so far (by told fitness) mutated by eq. 9, within one radius of it; with include_seed it is member 0 unmutated; the new population leaves the affine hull of generation 0; crossover starts anew with interpolation."""
    d = 26
    opt = PaperEvolution(np.zeros(d), np.full(d, -1e6), np.full(d, 1e6), np.ones(d),
                         np.random.default_rng(8), PaperSettings(restart_every=3, include_seed=True))
    gen0 = np.array(opt.ask())
    opt.release()
    rng = np.random.default_rng(9)
    best_x, best_f = None, -1.0
    for _ in range(3):
        cands = opt.ask_candidates()
        fs = rng.uniform(0.9, 1.0, len(cands))
        opt.tell(cands, fs)
        j = int(np.argmax(fs))
        if fs[j] > best_f:
            best_x, best_f = np.array(cands[j].x), float(fs[j])
    assert opt.generation == 3
    assert [h['next_crossover'] for h in opt.history] == [INTERPOLATE, EXTRAPOLATE, 'restart']
    assert opt.history[-1]['restart_from'] == opt.result().key
    new = np.array([c.x for c in opt.current_batch()])
    assert np.array_equal(new[0], best_x)                      # include_seed: the best itself
    assert np.all(np.abs(new[1:] - best_x) <= 1.0) and not np.any(np.all(new[1:] == best_x, axis=1))
    basis = (gen0[1:] - gen0[0]).T
    offsets = (new[1:] - gen0[0]).T
    coef = np.linalg.lstsq(basis, offsets, rcond=None)[0]
    assert not np.allclose(basis @ coef, offsets, atol=1e-3)   # out of generation 0's hull
    assert opt.crossover_for(4) == INTERPOLATE and opt.crossover_for(5) == EXTRAPOLATE
    assert opt.restarts_at(6) and not opt.restarts_at(5)


def test_restart_survives_a_checkpoint():
    """An optimizer restored from state_dict() mid-run restarts at the same generation with the same genes."""
    from aibo_gait_ros.core.evolution.registry import optimizer_from_state
    a = _optimizer(seed=11, restart_every=2)
    rng = np.random.default_rng(12)
    fits = [rng.uniform(0.5, 1.0, 15) for _ in range(4)]
    cands = a.ask_candidates()
    a.tell(cands, fits[0])
    b = optimizer_from_state(a.state_dict())
    for opt in (a, b):
        for f in fits[1:]:
            cs = opt.ask_candidates()
            opt.tell(cs, f)
    assert [h['next_crossover'] for h in b.history] == [INTERPOLATE, 'restart', INTERPOLATE, 'restart']
    assert np.array_equal(np.array(a.ask()), np.array(b.ask()))


def test_restart_every_must_be_positive():
    with pytest.raises(OptimizerError):
        _optimizer(restart_every=0)
