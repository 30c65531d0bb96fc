"""Aδ against its baselines at equal wall time (issue 15: scope 6 and 7; spec §6.1 item 15):
`dx.audio.compare` on in-domain targets with known parameters (`dx.audio.sample_params`,
rendered by the FM synth) and on the bundled instrument notes (examples/sounds/*.wav).

Per in-domain target and method: successes (relative multi-resolution spectral distance of
the read-out result below --threshold), the best distance, the expected time to success
(Table 3.2 style), whether the best result's carrier waveform (and all five waveforms) equal
the target's, and its pitch verdict (YIN f0 of the best result against the target's:
match within a semitone, octave error when within a semitone of a nonzero whole number of
octaves, off otherwise; `dirax.audio.pitch`). Per instrument: each method's best distance.
Rows are appended to --out (JSON lines) as they finish, so a cut-off run keeps its targets;
no new target starts after --minutes.

    PYTHONPATH=src nice -n 10 python benchmarks/synth_compare.py --targets 10 --restarts 4 \
        --iters 40 --out benchmarks/out/synth_compare.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import dirax as dx
from dirax.audio.compare import METHODS, compare

SOUNDS = Path(__file__).resolve().parent.parent / "examples" / "sounds"


def in_domain_row(k: int, args) -> dict:
    synth = dx.audio.fm_synth(rate=args.rate, duration=args.seconds)
    truth = dx.audio.sample_params(synth, 100 + k)
    target = synth.render(samples=int(args.seconds * args.rate), params=truth)
    result = _compare(synth, target, args, args.threshold)
    summary = result.summary()
    true_waves = dx.audio.waveforms(truth)
    row = {"kind": "in-domain", "target": k, "true_waveforms": true_waves}
    row["true_carrier_hz"] = float(2 ** float(np.ravel(truth["carrier_log2hz"])[0]))
    row |= {"target_f0_hz": summary["target_f0_hz"], "budget_s": summary["budget_seconds"]}
    row["methods"] = {}
    for name, m in summary["methods"].items():
        best = result.outcomes[name].best_params
        found_hz = float(2 ** float(np.ravel(best["carrier_log2hz"])[0]))
        row["methods"][name] = {
            "succeeded": m["succeeded"],
            "restarts": m["restarts"],
            "best_distance": m["best_distance"],
            "expected_time_to_success_s": m["expected_time_to_success_s"],
            "median_time_to_success_s": m["median_time_to_success_s"],
            "evaluations": m["evaluations"],
            "wall_seconds": m["wall_seconds"],
            "carrier_ok": m["waveforms"].get("carrier") == true_waves["carrier"],
            "waveforms_ok": sum(m["waveforms"].get(o) == w for o, w in true_waves.items()),
            "pitch": m["pitch"],
            "carrier_octaves": math.log2(found_hz / row["true_carrier_hz"]),
        }
    return row


def instrument_row(path: Path, args) -> dict:
    target = dx.audio.load_target(path, args.rate)
    synth = dx.audio.fm_synth(rate=args.rate, duration=target.seconds)
    result = _compare(synth, target, args, None)
    summary = result.summary()
    methods = {
        name: {"best_distance": m["best_distance"], "pitch": m["pitch"], "f0_hz": m["f0_hz"]}
        for name, m in summary["methods"].items()
    }
    return {
        "kind": "instrument",
        "target": path.name,
        "target_f0_hz": summary["target_f0_hz"],
        "budget_s": summary["budget_seconds"],
        "methods": methods,
    }


def _compare(synth, target, args, threshold):
    return compare(
        synth,
        target,
        methods=args.methods,
        restarts=args.restarts,
        iters=args.iters,
        seed=args.seed,
        threshold=threshold,
        progress=not args.quiet,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--targets", type=int, default=10)
    parser.add_argument("--first", type=int, default=0, help="index of the first target")
    parser.add_argument("--restarts", type=int, default=4)
    parser.add_argument("--iters", type=int, default=40)
    parser.add_argument("--seconds", type=float, default=0.5)
    parser.add_argument("--rate", type=int, default=16000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threshold", type=float, default=0.1)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument(
        "--instruments", default="", help="comma-separated WAV names in examples/sounds/ (or 'all')"
    )
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--out", default="benchmarks/out/synth_compare.jsonl")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    names = (
        sorted(p.name for p in SOUNDS.glob("*.wav"))
        if args.instruments == "all"
        else [n for n in args.instruments.split(",") if n]
    )
    jobs = [("in", k) for k in range(args.first, args.first + args.targets)]
    jobs += [("wav", n) for n in names]
    for kind, job in jobs:
        if time.perf_counter() - start > 60 * args.minutes:
            print(f"stopping: {args.minutes} minutes used; {kind} {job} not started")
            break
        row = in_domain_row(job, args) if kind == "in" else instrument_row(SOUNDS / job, args)
        row["elapsed_s"] = time.perf_counter() - start
        with out.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        print(json.dumps(row))


if __name__ == "__main__":
    main()
