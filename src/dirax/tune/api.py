"""`tune_smoothing(program, budget="10m")`: the Pareto front of per-node smoothing rules.

The entry point of `dirax.tune` (and of `dirax smooth`): it resolves the program (a Program,
or a scene name with a geometry and parallax), scores the baselines (no AA, supersampling),
runs the genetic search (`genetic.py`) over our rules and, unless the search is Dorn-only
itself, a Dorn-only search for comparison, then writes the reports (`report.py`).

The budget is the wall clock of the two searches together (ours gets 1 - dorn_share of it);
setting up the ground truth and writing the reports come on top. Each search stops at the end
of the first generation that ends after its share, so a run overshoots by up to a generation.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from dirax.errors import SmoothingError
from dirax.program import Program
from dirax.transforms.smooth.transform import check_sigma
from dirax.tune import truth as T
from dirax.tune.evaluate import MAX_NODES, Evaluator
from dirax.tune.genetic import DORN_ONLY, GAConfig, Individual, Search, SearchResult
from dirax.tune.variants import MC_SAMPLES, RULES, Space, TuneError, Variant

SUPERSAMPLING_COUNTS = tuple(2**k for k in range(1, 12))  # 2 ... 2048
_BUDGET = re.compile(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*([smh]?)\s*")
_UNIT = {"": 1.0, "s": 1.0, "m": 60.0, "h": 3600.0}


def parse_budget(budget) -> float | None:
    """Seconds from "10m", "90s", "1.5h", "45" or a number; None stays None (no budget)."""
    if budget is None:
        return None
    if isinstance(budget, bool):
        raise TuneError(f"a tuning budget is a duration such as '10m' or '90s', got {budget!r}")
    if isinstance(budget, int | float):
        seconds = float(budget)
    elif isinstance(budget, str) and (match := _BUDGET.fullmatch(budget.lower())):
        seconds = float(match.group(1)) * _UNIT[match.group(2)]
    else:
        raise TuneError(
            f"cannot read the tuning budget {budget!r}: write a number of seconds or a "
            "duration such as '90s', '10m' or '1h'"
        )
    if not (math.isfinite(seconds) and seconds > 0):
        raise TuneError(f"the tuning budget must be a positive duration, got {budget!r}")
    return seconds


def resolve_program(program, geometry: str = "plane", parallax: str = "none", size=None):
    """(Program, scene description or None). A string names a scene of `dirax.scenes` (built
    with `geometry`, `parallax` and `size`, its picture laid out over that many pixels) or,
    failing that, a program the CLI loader finds."""
    if isinstance(program, Program):
        from dirax.scenes import SceneProgram  # loads the scenes only when a program is given

        if isinstance(program, SceneProgram):
            scene = {"name": program.shader, "geometry": program.geometry}
            return program, scene | {"parallax": program.parallax}
        return program, None
    if not isinstance(program, str):
        raise TuneError(f"tune_smoothing takes a dirax program or a name, got {program!r}")
    from dirax import scenes  # the benchmark scenes ship with dirax (and load only when named)

    if program in scenes.SHADER_NAMES:
        if geometry not in scenes.GEOMETRIES:
            raise TuneError(f"unknown geometry {geometry!r}; choose one of {scenes.GEOMETRIES}")
        if parallax not in scenes.PARALLAX:
            raise TuneError(f"unknown parallax {parallax!r}; choose one of {scenes.PARALLAX}")
        scene = {"name": program, "geometry": geometry, "parallax": parallax}
        size = None if size is None else tuple(int(v) for v in size)
        return scenes.scene(program, geometry=geometry, parallax=parallax, size=size), scene
    from dirax.loader import load_program

    return load_program(program), None


@dataclass(frozen=True)
class FrontMember:
    """One non-dominated variant. `rules` maps node ids of `dx.compile_graph(program)` to
    rule names ("gaussian", "mc:16", ...), `rho` the ρ mode of each binary node; `error` and
    `time` are relative to no AA, `error_abs` the RMS error, `seconds` one W x H image."""

    variant: Variant
    rules: dict[int, str]
    rho: dict[int, str]
    error: float
    time: float
    error_abs: float
    seconds: float
    generation: int
    origin: str


@dataclass
class TuneResult:
    """What `tune_smoothing` found.

    front: the non-dominated variants of every one evaluated, fastest first.
    dorn_front: the same for the Dorn-only search (empty when it did not run).
    supersampling: one dict per sample count n (n, error, time, error_abs, seconds).
    harness: "gl" or "jax", the harness that timed the variants and supersampling.
    no_aa: {"error_abs", "seconds"}: the unsmoothed program, the unit of error and time.
    archive / dorn_archive: every evaluated `genetic.Individual`, in evaluation order.
    search / dorn_search: the `genetic.SearchResult`s (generations run, why they stopped).
    files: name -> path of each report written under `out`.
    """

    program: Program
    scene: dict | None
    space: Space
    size: tuple[int, int]
    sigma: float
    front: list[FrontMember]
    dorn_front: list[FrontMember]
    supersampling: list[dict]
    no_aa: dict
    search: SearchResult
    dorn_search: SearchResult | None
    config: GAConfig
    seconds: float
    files: dict[str, Path] = field(default_factory=dict)
    harness: str = "jax"  # what timed the variants: "gl" or "jax" (`tune.gl`, `tune.timing`)
    evaluator: Evaluator | None = None  # what scored them (to re-time or re-score variants)

    @property
    def archive(self) -> list[Individual]:
        return self.search.archive

    def pick(self, max_time: float = 10.0) -> FrontMember:
        """The lowest-error front variant at most `max_time` x no-AA (else the fastest)."""
        if not self.front:
            raise TuneError(
                "no variant succeeded, so there is nothing to pick; front.json lists why"
            )
        fast = [m for m in self.front if m.time <= max_time]
        return min(fast, key=lambda m: m.error) if fast else self.front[0]

    def smoothed(self, member: FrontMember | None = None):
        """A `SmoothedProgram` of a front member (default: `pick()`), to render."""
        from dirax.smoothing import smooth

        member = member or self.pick()
        return smooth(self.program, self.sigma, "none", self.space.node_rules(member.variant))


def _member(space: Space, ind: Individual) -> FrontMember:
    rules = {i: g.name for i, g in zip(space.ids, ind.variant, strict=True)}
    rho = {i: g.rho for i, g, b in zip(space.ids, ind.variant, space.binary, strict=True) if b}
    s = ind.score
    return FrontMember(
        ind.variant,
        rules,
        rho,
        s.error,
        s.time,
        s.error_abs,
        s.seconds,
        ind.generation,
        ind.origin,
    )


@dataclass(frozen=True)
class TuneOptions:
    """Everything `tune_smoothing` takes besides the program, with its defaults (its
    docstring says what each one does)."""

    budget: float | str | None = "10m"
    geometry: str = "plane"
    seed: int = 2
    population: int = 40
    generations: int = 20
    dorn_only: bool = False
    out: str | Path | None = None
    parallax: str = "none"
    size: tuple[int, int] | None = None
    sigma: float = 0.5
    points: int = T.TRUTH_POINTS
    truth_samples: int = T.TRUTH_SAMPLES
    image_spp: int = T.IMAGE_SPP
    dorn_share: float = 0.25
    supersampling: tuple[int, ...] = SUPERSAMPLING_COUNTS
    mc_samples: tuple[int, ...] = MC_SAMPLES
    max_nodes: int = MAX_NODES
    progress: bool = False
    timer: Callable | None = None
    cache_dir: str | Path | None = None
    harness: str = "auto"


def tune_smoothing(
    program,
    budget="10m",
    geometry: str = "plane",
    seed: int = 2,
    population: int = 40,
    generations: int = 20,
    dorn_only: bool = False,
    out=None,
    *,
    parallax: str = "none",
    size: tuple[int, int] | None = None,
    sigma: float = 0.5,
    points: int = T.TRUTH_POINTS,
    truth_samples: int = T.TRUTH_SAMPLES,
    image_spp: int = T.IMAGE_SPP,
    dorn_share: float = 0.25,
    supersampling=SUPERSAMPLING_COUNTS,
    mc_samples=MC_SAMPLES,
    max_nodes: int = MAX_NODES,
    progress: bool = False,
    timer=None,
    cache_dir=None,
    harness: str = "auto",
) -> TuneResult:
    """Search per-node smoothing rules of `program` for the best error-time trade-offs.

    program: a dirax Program (used as is), or a scene name (built with `geometry` and
    `parallax`) or CLI program spec. budget: wall clock of the searches ("10m", "90s", "1h",
    seconds, or None for `generations` generations). seed: the search's random choices.
    dorn_only: search rules {none, dorn} only (the Dorn et al. baseline). out: a folder for
    pareto.png, front.json, rules.md, strip.png and variant_NN.json (None: write nothing).
    mc_samples: the MC counts searched (a subset of 2, 4, 8, 16, 32). max_nodes: variants whose
    smoothed graph is larger fail (compiling them would take minutes on a CPU).
    timer: replaces the measured timing (`evaluate.default_timer` signature), for tests.
    harness: what times variants and supersampling: "gl" (their GLSL shaders on a headless
    GL context, `tune.gl`), "jax" (the XLA-compiled evaluators) or "auto" (GL when a context
    can be made, else JAX; a `timer` stub means JAX).
    Returns a `TuneResult`. The same run with the options in one object: `run_tuning`.
    """
    options = TuneOptions(
        budget=budget,
        geometry=geometry,
        seed=seed,
        population=population,
        generations=generations,
        dorn_only=dorn_only,
        out=out,
        parallax=parallax,
        size=size,
        sigma=sigma,
        points=points,
        truth_samples=truth_samples,
        image_spp=image_spp,
        dorn_share=dorn_share,
        supersampling=supersampling,
        mc_samples=mc_samples,
        max_nodes=max_nodes,
        progress=progress,
        timer=timer,
        cache_dir=cache_dir,
        harness=harness,
    )
    return run_tuning(program, options)


def run_tuning(program, options: TuneOptions = TuneOptions()) -> TuneResult:
    """`tune_smoothing(program, ...)` with its options in one object: check the request,
    run the searches, score the supersampling baseline, write the reports."""
    plan = _plan(program, options)
    # only once everything is checked: bad input leaves no empty output folder behind
    out = None if options.out is None else Path(options.out)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    cache: Path | None = None
    if options.cache_dir is not None:
        cache = Path(options.cache_dir)
    elif out is not None:
        cache = out / "cache"
    evaluator = Evaluator(
        plan.program,
        plan.space,
        plan.size,
        sigma=options.sigma,
        points=options.points,
        truth_samples=options.truth_samples,
        cache_dir=cache,
        timer=options.timer,
        max_nodes=options.max_nodes,
        harness=plan.harness,
    )
    search, dorn_search = _run_searches(plan, evaluator, options.progress)
    result = _result(plan, evaluator, search, dorn_search, options)
    if out is not None:
        from dirax.tune.report import write_reports

        result.files = write_reports(result, evaluator, out, image_spp=options.image_spp)
    result.seconds = time.monotonic() - plan.started
    return result


@dataclass(frozen=True)
class _Plan:
    """A checked request: the program, its search space and the configs of the searches."""

    program: Program
    scene: dict | None
    size: tuple[int, int]
    space: Space
    dorn_only: bool
    config: GAConfig
    dorn_config: GAConfig | None  # the Dorn-only comparison; None: it does not run
    started: float  # time.monotonic() when the run began (the reports' seconds count from it)
    harness: str = "auto"  # the timing harness asked for ("auto", "gl", "jax"), checked


def _plan(program, options: TuneOptions) -> _Plan:
    """Check the request (TuneError before anything runs or is written) and lay out the
    searches: ours gets 1 - dorn_share of the budget, the Dorn-only comparison the rest."""
    seconds_budget = parse_budget(options.budget)
    from dirax.tune.gl import harness_for

    harness = "jax" if options.timer is not None else harness_for(options.harness)
    prog, scene = resolve_program(program, options.geometry, options.parallax, options.size)
    if len(prog.axes) != 2:
        raise TuneError(f"the tuner smooths images: {prog.name!r} has axes {prog.axes}")
    dorn_share = options.dorn_share
    if not 0.0 <= dorn_share < 1.0:
        raise TuneError(f"dorn_share must be in [0, 1), got {dorn_share!r}")
    from dirax.shaders import default_size

    try:
        check_sigma(options.sigma, len(prog.axes))
    except SmoothingError as error:
        raise TuneError(f"sigma: {error}") from None
    width, height = options.size or default_size(prog)
    size = (width, height)
    started = time.monotonic()
    rules = DORN_ONLY if options.dorn_only else RULES
    space = Space.of(prog, rules)
    ours_budget = dorn_budget = seconds_budget
    run_dorn = not options.dorn_only and dorn_share > 0
    if seconds_budget is not None and run_dorn:
        ours_budget, dorn_budget = seconds_budget * (1 - dorn_share), seconds_budget * dorn_share
    counts = (options.population, options.generations, options.seed)
    mc_samples = tuple(options.mc_samples)
    try:
        config = GAConfig(*counts, ours_budget, rules, mc_samples)
    except ValueError as error:
        raise TuneError(str(error)) from None
    # GAConfig checks only what `config` shares with it, so this cannot fail
    dorn_config = GAConfig(*counts, dorn_budget, DORN_ONLY, mc_samples) if run_dorn else None
    return _Plan(prog, scene, size, space, options.dorn_only, config, dorn_config, started, harness)


def _run_searches(plan: _Plan, evaluator: Evaluator, progress: bool):
    """The search over our rules (or Dorn's only) and, unless that was it, the Dorn-only one."""
    name = plan.program.name
    label = f"{name} {'dorn-only' if plan.dorn_only else 'ours'}"
    search = Search(plan.space, evaluator.score, plan.config, progress=progress, label=label).run()
    if plan.dorn_config is None:
        return search, None
    dorn_space = Space(plan.space.graph, DORN_ONLY, plan.space.fixed)
    dorn_search = Search(
        dorn_space, evaluator.score, plan.dorn_config, progress=progress, label=f"{name} dorn"
    ).run()
    return search, dorn_search


def _result(plan: _Plan, evaluator: Evaluator, search, dorn_search, options) -> TuneResult:
    """The fronts of both searches, with the supersampling and no-AA baselines."""
    ss = evaluator.supersampling(options.supersampling)
    space = plan.space
    result = TuneResult(
        plan.program,
        plan.scene,
        space,
        plan.size,
        float(options.sigma),
        [_member(space, i) for i in search.front],
        [_member(space, i) for i in dorn_search.front] if dorn_search else [],
        ss,
        {"error_abs": evaluator.reference_error, "seconds": evaluator.reference_seconds},
        search,
        dorn_search,
        plan.config,
        0.0,
    )
    result.harness, result.evaluator = evaluator.harness, evaluator
    if plan.dorn_only:
        result.dorn_front = list(result.front)
    return result
