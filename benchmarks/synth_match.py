"""In-domain sound matching, Aδ against plain AD with the same starts (issue 15, spec §6.1
items 13-15 at reduced scale): targets rendered by the FM synth from known parameters
(`dx.audio.sample_params`), fitted by `dx.audio.fit`; reports per target and method the best
read-out L2 at 2048, whether the carrier waveform and the pitch (within 1 %) were recovered,
and the octave error of the best result.

    PYTHONPATH=src python benchmarks/synth_match.py --targets 3 --restarts 8 --iters 150
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import dirax as dx
from dirax.audio.matching import fit


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--targets", type=int, default=3)
    parser.add_argument("--restarts", type=int, default=8)
    parser.add_argument("--iters", type=int, default=150)
    parser.add_argument("--seconds", type=float, default=0.5)
    parser.add_argument("--methods", default="adelta,ad")
    parser.add_argument("--out", default=None, help="write the rows as JSON here")
    args = parser.parse_args()
    rate = 16000
    synth = dx.audio.fm_synth(rate=rate, duration=args.seconds)
    samples = int(args.seconds * rate)
    rows = []
    for k in range(args.targets):
        truth = dx.audio.sample_params(synth, 100 + k)
        target = synth.render(samples=samples, params=truth)
        for method in args.methods.split(","):
            start = time.perf_counter()
            result = fit(
                synth,
                target,
                restarts=args.restarts,
                iters=args.iters,
                seed=k,
                method=method,
                progress=False,
            )
            f_true = 2 ** float(np.asarray(truth["carrier_log2hz"]).reshape(-1)[0])
            f_found = 2 ** float(np.asarray(result.params["carrier_log2hz"]).reshape(-1)[0])
            octaves = math.log2(f_found / f_true)
            row = {
                "target": k,
                "method": method,
                "l2_2048": float(result.restart_terms[result.best_restart, 0, -1]),
                "loss": result.loss,
                "carrier_true": dx.audio.waveforms(truth)["carrier"],
                "carrier_found": dx.audio.waveforms(result.params)["carrier"],
                "f_true": f_true,
                "f_found": f_found,
                "pitch_within_1pct": abs(f_found / f_true - 1) < 0.01,
                "octave_error": abs(abs(octaves) - round(abs(octaves))) < 0.03
                and round(abs(octaves)) >= 1,
                "seconds": time.perf_counter() - start,
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump(rows, handle, indent=2)


if __name__ == "__main__":
    main()
