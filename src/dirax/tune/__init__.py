"""Tuning the smoothing transform: a genetic search for per-node rules (spec ch. 5 §4-5).

Sits on top of `dirax.smoothing` (like `optimize` sits on top of the gradients): it scores
variants of a program's smoothing (one rule per expression node) against a Gaussian-jittered
ground truth and by their compiled run time, and keeps the Pareto front.

    variants.py   the genome: Space (expression nodes, DFS order), Gene, repair, JSON files
    truth.py      scattered-point evaluation, ground truth, the L2 metric
    timing.py     compiled, warmed-up, repeated timing
    evaluate.py   Evaluator: a variant -> Score(error, time), supersampling baseline
    frontier.py   Pareto ranks and the non-dominated set
    genetic.py    the search (Search, GAConfig)
    report.py     pareto.png, front.json, rules.md, strip.png, variant_NN.json
    api.py        tune_smoothing, TuneResult, parse_budget
"""

from dirax.tune.api import FrontMember, TuneResult, parse_budget, resolve_program, tune_smoothing
from dirax.tune.genetic import GAConfig, Search
from dirax.tune.variants import Gene, Space, TuneError, load_variant, save_variant

__all__ = [
    "FrontMember",
    "GAConfig",
    "Gene",
    "Search",
    "Space",
    "TuneError",
    "TuneResult",
    "load_variant",
    "parse_budget",
    "resolve_program",
    "save_variant",
    "tune_smoothing",
]
