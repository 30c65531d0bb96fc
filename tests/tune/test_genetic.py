"""GA mechanics (spec T10) on a fake fitness: operators, selection, archive, reproducibility."""

from __future__ import annotations

import itertools
from collections import Counter

import pytest
from scipy.stats import chisquare

from dirax.compile import compile_graph
from dirax.tune.evaluate import Score
from dirax.tune.frontier import dominates, non_dominated
from dirax.tune.genetic import DORN_ONLY, GAConfig, Individual, Search
from dirax.tune.variants import MC_SAMPLES, RHO_MODES, Gene, Space, Variant
from tests.tune.programs import stripes

COST = {"none": 1.0, "dorn": 2.0, "gaussian": 3.0, "mc": 1.5}
QUALITY = {"none": 1.0, "dorn": 0.7, "gaussian": 0.4, "mc": 0.9}


@pytest.fixture(scope="module")
def space():
    return Space(compile_graph(stripes))


def fake_score(variant: Variant) -> Score:
    """A deterministic, rule-dependent stand-in for error and time (no rendering)."""
    time = 1.0 + sum(COST[g.rule] * (g.samples or 1) ** 0.5 for g in variant) / len(variant)
    error = 1.0
    for k, g in enumerate(variant):
        error *= QUALITY[g.rule] ** (1.0 / (1 + k % 5)) / (g.samples or 1) ** 0.01
        error *= {"zero": 1.0, "constant": 0.999, "affine": 0.998}[g.rho]
    return Score(error, time, error, time)


def make(space, **kw) -> Search:
    return Search(space, fake_score, GAConfig(**{"population": 12, "generations": 4, **kw}))


def test_initial_population_has_one_uniform_variant_per_rule(space):
    s = make(space)
    pop = s._generation_zero(None)
    assert len(pop) == 12
    first = [ind.variant for ind in pop[: len(s.initial)]]
    expected = (
        [space.uniform(Gene("none")), space.uniform(Gene("dorn"))]
        + [space.uniform(Gene("gaussian", 0, r)) for r in RHO_MODES]
        + [space.uniform(Gene("mc", n)) for n in MC_SAMPLES]
        + [space.uniform(Gene("convolve"))]  # distinct where the program has floor/fract/mod
    )
    assert sorted(first) == sorted(dict.fromkeys(expected))
    assert all(ind.origin == "initial-crossover" for ind in pop[len(s.initial) :])
    assert len({ind.variant for ind in pop}) == len(pop)
    # the fillers are crossovers of two initial variants: each gene comes from some initial one
    for ind in pop[len(s.initial) :]:
        for k, g in enumerate(ind.variant):
            assert any(g == v[k] or g.rule == v[k].rule == "mc" for v in s.initial)


def test_random_genes_mc_counts_and_uniform_rho(space):
    s = make(space)
    genes = [s.random_gene() for _ in range(10_000)]
    assert {g.samples for g in genes} <= set(MC_SAMPLES)
    for values in (
        [g.rho for g in genes],
        [g.samples for g in genes],
        [g.rule for g in genes],
    ):
        counts = Counter(values)
        assert chisquare(list(counts.values())).pvalue > 0.01


def test_mutation_spans(space):
    s = make(space)
    spans = Counter(s.choose_span() for _ in range(12_000))
    assert set(spans) == {0, 1, 2, 4}
    observed = [spans[0], spans[1], spans[2], spans[4]]
    assert chisquare(observed, [6000, 2000, 2000, 2000]).pvalue > 0.01
    for _ in range(200):
        span = s.choose_span()
        pos = s.mutation_positions(span)
        if span == 0:
            assert pos in space.subtrees
        else:  # span adjacent DFS positions, cut short only at the end of the order
            assert list(pos) == list(range(pos[0], pos[0] + len(pos)))
            assert len(pos) == span or pos[-1] == len(space) - 1


def test_mutation_writes_one_gene_over_its_span(space):
    s = make(space, rules=DORN_ONLY)  # none/dorn only: repair changes nothing
    parent = space.uniform(Gene("none"))
    for _ in range(100):
        child = s.mutate(parent)
        changed = [k for k in range(len(space)) if child[k] != parent[k]]
        if changed:
            assert {child[k] for k in changed} == {Gene("dorn")}


def test_crossover_copies_one_dfs_segment(space):
    s = make(space, rules=DORN_ONLY)
    a, b = space.uniform(Gene("none")), space.uniform(Gene("dorn"))
    for _ in range(200):
        state = s.rng.bit_generator.state
        lo, hi = s.crossover_segment()
        s.rng.bit_generator.state = state  # replay: crossover draws the same segment
        child = s.crossover(a, b)
        assert 0 <= lo <= hi < len(space)
        assert child[:lo] == a[:lo] and child[hi + 1 :] == a[hi + 1 :]
        assert child[lo : hi + 1] == b[lo : hi + 1]


def _individuals(points):
    return [
        Individual((Gene("none"),), Score(e, t, e, t), 0, "initial", i)
        for i, (e, t) in enumerate(points)
    ]


def test_tournament_returns_a_rank_minimal_member_of_its_sample(space):
    s = make(space)
    pop = _individuals([(1, 5), (2, 2), (3, 3), (4, 4), (5, 1), (6, 6), (2.5, 2.5), (7, 7)])
    ranks = [0, 0, 1, 2, 0, 3, 1, 4]
    wins = Counter()
    for _ in range(500):
        state = s.rng.bit_generator.state
        picks = s.rng.choice(len(pop), size=4, replace=False)
        s.rng.bit_generator.state = state
        winner = s.tournament(pop, ranks)
        best = min(ranks[int(i)] for i in picks)
        assert winner.index in [int(i) for i in picks]
        assert ranks[winner.index] == best
        wins[winner.index] += 1
    assert wins[0] and wins[1] and wins[4]  # ties among rank 0 broken both ways
    assert not wins[7]  # the worst member can only win alone, and it never is alone


def test_duplicates_are_rejected_after_100_tries(space):
    s = make(space)
    v = space.uniform(Gene("dorn"))
    s.seen.add(v)
    calls = itertools.count()

    def same():
        next(calls)
        return v

    assert s._fresh(same) is None
    assert next(calls) == 100


def test_archive_front_invariants_and_monotone_front(space):
    result = make(space, generations=5).run()
    archive = result.archive
    assert len({i.variant for i in archive}) == len(archive)  # no duplicate evaluated
    front = result.front
    for m in front:
        assert not any(dominates(i.point, m.point) for i in archive)
    expected = {archive[k].index for k in non_dominated([i.point for i in archive])}
    assert {m.index for m in front} == expected
    # the front of the archive after each generation weakly dominates the one before
    ends = [max(p) + 1 for p in result.populations]
    fronts = [
        [archive[k].point for k in non_dominated([i.point for i in archive[:n]])] for n in ends
    ]
    for before, after in itertools.pairwise(fronts):
        for p in before:
            assert any(q == p or dominates(q, p) for q in after)
    assert result.generations == 5 and result.stopped == "generations"


def test_elitism_keeps_the_lowest_ranks(space):
    from dirax.tune.frontier import pareto_ranks

    result = make(space, population=12, generations=4).run()
    n_elite = 3  # 25 % of 12
    for before, after in itertools.pairwise(result.populations):
        ranks = pareto_ranks([result.archive[k].point for k in before])
        kept = after[:n_elite]
        worst_kept = max(ranks[before.index(k)] for k in kept)
        assert all(k in before for k in kept)
        dropped = [r for k, r in zip(before, ranks, strict=True) if k not in kept]
        assert all(r >= worst_kept for r in dropped)
        assert len(after) == 12


def test_runs_are_bit_reproducible_for_a_seed(space):
    def trace(seed):
        r = make(space, seed=seed, generations=4).run()
        return [(i.variant, i.score, i.origin, i.generation) for i in r.archive]

    assert trace(5) == trace(5)
    assert trace(5) != trace(6)


def test_budget_stops_at_the_end_of_a_generation(space):
    ticks = itertools.count()
    clock = lambda: float(next(ticks))  # noqa: E731  one tick per clock read
    # a population larger than the 11 uniform variants of generation 0
    s = Search(space, fake_score, GAConfig(population=12, generations=20, budget=3.0), clock=clock)
    result = s.run()
    assert result.stopped == "budget"
    assert 1 < result.generations < 20
    sizes = [len(p) for p in result.populations]
    assert len(sizes) == result.generations and all(n == 12 for n in sizes)


def test_a_spent_budget_cuts_generation_zero_after_its_uniform_variants(space):
    ticks = itertools.count()
    clock = lambda: 100.0 * next(ticks)  # noqa: E731  the budget is spent at the first look
    config = GAConfig(population=30, generations=5, budget=50.0)
    result = Search(space, fake_score, config, clock=clock).run()
    assert result.stopped == "budget" and result.generations == 1
    (zero,) = result.populations
    assert len(zero) == len(Search(space, fake_score, config).initial) < 30


def test_failures_score_worst_and_the_search_goes_on(space):
    def flaky(variant):
        if any(g.rule == "mc" for g in variant):
            raise RuntimeError("compile failed")
        return fake_score(variant)

    result = Search(space, flaky, GAConfig(population=12, generations=3)).run()
    failed = [i for i in result.archive if not i.score.ok]
    assert failed and all(i.score.error == 1e4 and i.score.time == 1e6 for i in failed)
    assert all(i.score.ok for i in result.front)


def test_dorn_only_search_uses_none_and_dorn(space):
    result = make(space, rules=DORN_ONLY).run()
    assert {g.rule for i in result.archive for g in i.variant} <= {"none", "dorn"}
    assert len(result.archive) > 2


def test_config_is_checked():
    with pytest.raises(ValueError, match="population"):
        GAConfig(population=1)
