"""Aδ against its baselines at equal wall time (issue 15: scope 6 and 7; spec §6.1 item 15):
`dx.audio.compare` on in-domain targets with known parameters (`dx.audio.sample_params`,
rendered by the FM synth) and on the bundled instrument notes (examples/sounds/*.wav).

Per in-domain target and method: successes (relative multi-resolution spectral distance of
the read-out result below --threshold), the best distance, the expected time to success
(Table 3.2 style), whether the best result's carrier waveform (and all five waveforms) equal
the target's, and its pitch verdict: the best result's carrier frequency against the
target's known one (match within a semitone; an octave error when within a semitone of a
nonzero whole number of octaves; off otherwise; `dirax.audio.pitch.pitch_verdict`), and the
same verdict on YIN f0 estimates of both sounds where YIN finds a pitch (these inharmonic FM
targets mostly have none). Per instrument: each method's best distance and YIN verdict.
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
from dirax.audio.pitch import pitch_verdict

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
            "restart_distance": m["restart_distance"],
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


def summarize(path: Path) -> str:
    """Markdown tables of the rows in `path`: in-domain totals per method, then instruments."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    inside = [r for r in rows if r["kind"] == "in-domain"]
    methods = list(inside[0]["methods"]) if inside else []
    lines = [
        f"In-domain: {len(inside)} targets.",
        "",
        "| Method | Successes | Targets reached | Exp. time to success (s, median over "
        "reached targets) | Median best distance | Lowest of all (targets) | Carrier waveform "
        "| All 5 waveforms | "
        "Carrier f0 match | Carrier octave errors | Renders (median) | YIN octave errors / "
        "pitched |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    winners = [min(r["methods"], key=lambda n: r["methods"][n]["best_distance"]) for r in inside]
    for name in methods:
        ms = [r["methods"][name] for r in inside]
        reached = [m for m in ms if m["succeeded"] > 0]
        times = [m["expected_time_to_success_s"] for m in reached]
        # the carrier frequency of the best result against the target's known one (YIN finds
        # no pitch in most of these inharmonic FM targets: its verdicts are mostly "unknown")
        pitch = [pitch_verdict(2.0 ** m["carrier_octaves"], 1.0) for m in ms]
        yin = [m["pitch"] for m in ms]
        time_cell = f"{np.median(times):.3g}" if times else "×"
        lines.append(
            f"| {name} | {sum(m['succeeded'] for m in ms)}/{sum(m['restarts'] for m in ms)} | "
            f"{len(reached)}/{len(ms)} | {time_cell} | "
            f"{np.median([m['best_distance'] for m in ms]):.3g} | {winners.count(name)} | "
            f"{sum(m['carrier_ok'] for m in ms)}/{len(ms)} | "
            f"{sum(m['waveforms_ok'] == 5 for m in ms)}/{len(ms)} | "
            f"{pitch.count('match')}/{len(ms)} | "
            f"{sum(p.startswith('octave') for p in pitch)}/{len(ms)} | "
            f"{int(np.median([m['evaluations'] for m in ms]))} | "
            f"{sum(y.startswith('octave') for y in yin)}/{sum(y != 'unknown' for y in yin)} |"
        )
    wavs = [r for r in rows if r["kind"] == "instrument"]
    if wavs:
        lines += ["", "| Instrument | " + " | ".join(wavs[0]["methods"]) + " |"]
        lines.append("|---" * (len(wavs[0]["methods"]) + 1) + "|")
        for r in wavs:
            cells = [f"{m['best_distance']:.3g} ({m['pitch']})" for m in r["methods"].values()]
            lines.append(f"| {r['target']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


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
    parser.add_argument("--summarize", action="store_true", help="print the tables of --out")
    args = parser.parse_args()
    if args.summarize:
        print(summarize(Path(args.out)))
        return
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
