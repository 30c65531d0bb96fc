"""The genetic search over per-node smoothing rules (spec §4, after Sitthi-Amorn et al. 2011).

Part of `dirax.tune`: it proposes variants (`variants.py`), asks a scoring function for their
(error, time) (`evaluate.Evaluator.score` in practice) and keeps every scored variant in an
archive whose Pareto frontier (`frontier.py`) is the result.

- Generation 0: one all-same variant per rule, per ρ mode for the gaussian rule and per MC
  count, then two-point crossovers among those until the population is full.
- Each later generation: elitism 25 % (lowest Pareto rank, ties in a random order),
  crossover 20 % (two tournament parents), crossover with an initial all-same variant 20 %,
  mutation 35 %. Mutation picks a new gene and a span from [0, 0, 0, 1, 2, 4]: 0 is the whole
  subtree of a random node, k > 0 is k DFS-adjacent nodes. Crossover copies a random DFS
  segment [lo, hi] of parent b into parent a. Tournament: 4 distinct members, the lowest rank
  wins, ties broken at random. Every child is repaired (`variants.repair`) and rejected if
  already seen, up to 100 tries.
- Stopping: after `generations` generations (generation 0 counts), or at the end of the first
  generation that ends after the wall-clock budget ("short tuning": a later generation is
  never cut). Generation 0 stops filling up with crossovers once the budget is spent, after
  its all-same variants: with a compile of seconds per variant, a full generation 0 of 40
  would otherwise take several times a short budget.

Reproducibility. All random choices come from one `numpy` Generator seeded with `seed`, drawn
in a fixed order. The only other input to the decisions is the Pareto rank of each member of
the current population, a function of the *order* of the errors and of the times. Errors are
deterministic (fixed points, fixed MC seeds); times are measured and noisy. So two runs with
the same seed make identical decisions as long as the times rank alike, and are
bit-identical when the timer is deterministic (the tests pass a stub timer). The stopping rule
of a wall-clock budget is the one other non-deterministic input: it decides how many
generations run, not what they contain.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from dirax.tune.evaluate import FAILED_ERROR, FAILED_TIME, Score
from dirax.tune.frontier import non_dominated, pareto_ranks
from dirax.tune.variants import MC_SAMPLES, RHO_MODES, RULES, Gene, Space, Variant, repair

SPANS = (0, 0, 0, 1, 2, 4)  # mutation span; 0 = the whole subtree of the chosen node
DORN_ONLY = ("none", "dorn")


@dataclass(frozen=True)
class GAConfig:
    """Constants of the search (spec §4 CODE-HINT values by default)."""

    population: int = 40
    generations: int = 20
    seed: int = 2
    budget: float | None = None  # seconds of wall clock; None: run all generations
    rules: tuple[str, ...] = RULES
    mc_samples: tuple[int, ...] = MC_SAMPLES  # a subset keeps CPU-sized runs (and tests) short
    elitism: float = 0.25
    crossover: float = 0.20
    crossover_initial: float = 0.20
    tournament: int = 4
    spans: tuple[int, ...] = SPANS
    retries: int = 100

    def __post_init__(self):
        if self.population < 2 or self.generations < 1:
            raise ValueError("population must be >= 2 and generations >= 1")
        if not self.mc_samples or not set(self.mc_samples) <= set(MC_SAMPLES):
            raise ValueError(f"mc_samples must be a subset of {MC_SAMPLES}, got {self.mc_samples}")


@dataclass(frozen=True)
class Individual:
    """A scored variant: where it came from and when."""

    variant: Variant
    score: Score
    generation: int
    origin: str  # "initial", "initial-crossover", "crossover", "crossover-initial", "mutation"
    index: int = 0  # position in the archive (evaluation order)

    @property
    def point(self) -> tuple[float, float]:
        return (self.score.error, self.score.time)


@dataclass
class SearchResult:
    archive: list[Individual]
    generations: int
    stopped: str  # "generations" or "budget"
    seconds: float
    populations: list[list[int]] = field(default_factory=list)  # archive indices per generation

    @property
    def front(self) -> list[Individual]:
        """The non-dominated individuals of the whole archive, fastest first (failures out)."""
        ok = [i for i in self.archive if i.score.ok]
        return [ok[k] for k in non_dominated([i.point for i in ok])]


class Search:
    """One run of the genetic search; `run()` returns the archive."""

    def __init__(
        self,
        space: Space,
        score: Callable[[Variant], Score],
        config: GAConfig = GAConfig(),
        *,
        progress: bool = False,
        clock: Callable[[], float] = time.monotonic,
        label: str = "tune",
    ):
        unknown = [r for r in config.rules if r not in RULES]
        if unknown or not config.rules:
            raise ValueError(f"rules must be a non-empty subset of {RULES}, got {config.rules}")
        self.space, self.config, self.clock = space, config, clock
        self._score = score
        self.rng = np.random.default_rng(config.seed)
        self.archive: list[Individual] = []
        self.seen: set[Variant] = set()
        self.progress, self.label = progress, label
        self.initial = self.initial_variants()

    # --- variation operators ------------------------------------------------------------------
    def initial_variants(self) -> list[Variant]:
        """One all-same variant per rule (per ρ mode for gaussian, per count for mc)."""
        out = []
        for rule in self.config.rules:
            if rule == "mc":
                out += [self.space.uniform(Gene("mc", n)) for n in self.config.mc_samples]
            elif rule == "gaussian":
                out += [self.space.uniform(Gene("gaussian", 0, rho)) for rho in RHO_MODES]
            else:
                out.append(self.space.uniform(Gene(rule)))
        unique = list(dict.fromkeys(out))  # a program without binary nodes: one gaussian
        return unique

    def random_gene(self) -> Gene:
        rules = self.config.rules
        rule = rules[int(self.rng.integers(len(rules)))]
        counts = self.config.mc_samples
        samples = counts[int(self.rng.integers(len(counts)))]
        rho = RHO_MODES[int(self.rng.integers(len(RHO_MODES)))]
        return Gene(rule, samples, rho)

    def choose_span(self) -> int:
        return self.config.spans[int(self.rng.integers(len(self.config.spans)))]

    def mutation_positions(self, span: int) -> tuple[int, ...]:
        """The positions a mutation of `span` rewrites: the subtree of a random node (0), or
        `span` DFS-adjacent nodes from a random one (fewer at the end of the order)."""
        at = int(self.rng.integers(len(self.space)))
        if span == 0:
            return self.space.subtrees[at]
        return tuple(range(at, min(at + span, len(self.space))))

    def mutate(self, parent: Variant) -> Variant:
        gene = self.random_gene()
        genes = list(parent)
        for k in self.mutation_positions(self.choose_span()):
            genes[k] = gene
        return repair(self.space, tuple(genes))

    def crossover_segment(self) -> tuple[int, int]:
        lo, hi = sorted(int(v) for v in self.rng.integers(len(self.space), size=2))
        return lo, hi

    def crossover(self, a: Variant, b: Variant) -> Variant:
        lo, hi = self.crossover_segment()
        return repair(self.space, a[:lo] + b[lo : hi + 1] + a[hi + 1 :])

    def tournament(self, population: list[Individual], ranks: list[int]) -> Individual:
        """4 distinct members at random; a random one among those of the lowest rank."""
        size = min(self.config.tournament, len(population))
        picks = self.rng.choice(len(population), size=size, replace=False)
        best = min(ranks[int(i)] for i in picks)
        winners = [int(i) for i in picks if ranks[int(i)] == best]
        return population[winners[int(self.rng.integers(len(winners)))]]

    def _fresh(self, make: Callable[[], Variant]) -> Variant | None:
        """A variant never seen before, or None after `retries` duplicates."""
        for _ in range(self.config.retries):
            child = make()
            if child not in self.seen:
                self.seen.add(child)
                return child
        return None

    # --- the loop -----------------------------------------------------------------------------
    def _evaluate(self, variant: Variant, generation: int, origin: str, bar) -> Individual:
        try:
            score = self._score(variant)
        except Exception as error:  # a failed variant scores worst, the search goes on
            score = Score(FAILED_ERROR, FAILED_TIME, FAILED_ERROR, FAILED_TIME, 0, repr(error))
        ind = Individual(variant, score, generation, origin, len(self.archive))
        self.archive.append(ind)
        if bar is not None:
            bar.update(1)
        return ind

    def _generation_zero(self, bar, start: float | None = None) -> list[Individual]:
        pop = []
        for v in self.initial:
            self.seen.add(v)
            pop.append(self._evaluate(v, 0, "initial", bar))
        while len(pop) < self.config.population and not (
            start is not None and self._over_budget(start)
        ):

            def make():
                i, j = self.rng.choice(len(self.initial), size=2, replace=len(self.initial) < 2)
                return self.crossover(self.initial[int(i)], self.initial[int(j)])

            child = self._fresh(make)
            if child is None:
                break
            pop.append(self._evaluate(child, 0, "initial-crossover", bar))
        return pop

    def _next_generation(self, pop: list[Individual], g: int, bar) -> list[Individual]:
        c, size = self.config, self.config.population
        ranks = pareto_ranks([i.point for i in pop])
        shuffle = self.rng.permutation(len(pop))
        order = sorted(range(len(pop)), key=lambda i: (ranks[i], int(shuffle[i])))
        n_elite = max(1, math.ceil(c.elitism * size))
        n_cross, n_init = round(c.crossover * size), round(c.crossover_initial * size)
        n_mut = max(0, size - n_elite - n_cross - n_init)
        elites = [pop[i] for i in order[:n_elite]]

        def cross():
            a, b = self.tournament(pop, ranks), self.tournament(pop, ranks)
            return self.crossover(a.variant, b.variant)

        def cross_initial():
            a = self.tournament(pop, ranks)
            b = self.initial[int(self.rng.integers(len(self.initial)))]
            return self.crossover(a.variant, b)

        def mutate():
            return self.mutate(self.tournament(pop, ranks).variant)

        children = []
        for origin, make, count in (
            ("crossover", cross, n_cross),
            ("crossover-initial", cross_initial, n_init),
            ("mutation", mutate, n_mut),
        ):
            for _ in range(count):
                child = self._fresh(make)
                if child is not None:
                    children.append(self._evaluate(child, g, origin, bar))
        return elites + children

    def run(self) -> SearchResult:
        from tqdm import tqdm

        c = self.config
        start = self.clock()
        total = c.population * c.generations
        bar = tqdm(total=total, desc=self.label, disable=not self.progress, leave=False)
        populations = []
        try:
            pop = self._generation_zero(bar, start)
            populations.append([i.index for i in pop])
            g, stopped = 1, "generations"
            while g < c.generations:
                if self._over_budget(start):
                    stopped = "budget"
                    break
                bar.set_postfix_str(f"gen {g}, front {self._front_size()}")
                pop = self._next_generation(pop, g, bar)
                populations.append([i.index for i in pop])
                g += 1
        finally:
            bar.close()
        return SearchResult(self.archive, g, stopped, self.clock() - start, populations)

    def _over_budget(self, start: float) -> bool:
        return self.config.budget is not None and self.clock() - start >= self.config.budget

    def _front_size(self) -> int:
        return len(non_dominated([i.point for i in self.archive if i.score.ok]))
