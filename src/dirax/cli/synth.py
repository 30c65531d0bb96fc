"""The `dirax synth-fit` and `dirax synth-render` commands: argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.audio.matching.fit` (sound matching, ch. 4) and the synth's `render`. SYNTH is `fm` (the
FM synth of Figure 4.1, `dx.audio.fm_synth`, its module switches from `--options FILE`) or a
dirax program over one axis in a .py file.
"""

from __future__ import annotations

import json
from pathlib import Path

from dirax.cli.args import SYNTH_HELP, make_synth, read_options, synth_for_target
from dirax.cli.output import check_output_folder
from dirax.errors import AudioError, DiraxError
from dirax.optimize import rundir


def print_fit(result, out) -> None:
    best = result.summary()
    print(
        f"best restart {result.best_restart}: weighted loss {result.loss:.4g} "
        f"(1 = the median random start); {len(result.selected)} result(s) selected "
        f"(restarts {result.selected}); loop {result.wall_seconds:.1f} s",
        file=out,
    )
    stopped = [i for i, s in enumerate(result.status) if s == "terminated"]
    if stopped:
        print(f"stopped early (Pareto rank): restarts {stopped}", file=out)
    if best["restarts_dropped"]:
        print(f"dropped (non-finite loss): restarts {best['restarts_dropped']}", file=out)
    if result.finetuned is not None:
        ft = result.finetuned
        print(
            f"finetune (impulse at {ft.onset:.4f} s): loss of the first 2048 samples "
            f"{ft.loss_before:.4g} -> {ft.loss_after:.4g}; attack (first 0.07 s) spectral L2 "
            f"{ft.attack_l2_before:.3g} -> {ft.attack_l2_after:.3g}",
            file=out,
        )
    for path in result.files.values():
        print(f"wrote {path}", file=out)


def cmd_synth_fit(args, out) -> int:
    from dirax.audio.matching import fit

    out_dir = _out_folder(args)
    # checked before the target is read and the step compiled: a folder holding another run,
    # a file, no write access; with --force the old run goes only once this one writes
    with rundir.claim(out_dir, "synth-fit", force=args.force, resume=bool(args.resume)):
        options = read_options(args.options)
        synth, target = synth_for_target(args, options, "synth-fit", out)
        result = fit(
            synth,
            target,
            restarts=args.restarts,
            iters=args.iters,
            seed=args.seed,
            method=args.method,
            out=out_dir,
            resume=bool(args.resume),
            progress=not args.quiet,
            learning_rate=args.lr,
            finetune=_finetune_options(args),
        )
    print_fit(result, out)
    return 0


def _finetune_options(args):
    """--finetune [--onset S] [--finetune-iters N] -> fit(finetune=...); the finetune's
    options without --finetune are an error (they would be silently ignored)."""
    given = {
        key: value
        for key, value in (("onset", args.onset), ("iters", args.finetune_iters))
        if value is not None
    }
    if not args.finetune:
        if given:
            flags = ", ".join("--" + ("finetune-iters" if k == "iters" else k) for k in given)
            raise DiraxError(f"{flags} set(s) the finetune; add --finetune to run it")
        return False
    return given


def _out_folder(args) -> Path:
    """Where the fit writes (--out, --resume, else out/synth-fit/TARGET); `rundir.claim`
    checks it before any work."""
    if args.resume and args.out and Path(args.out) != Path(args.resume):
        raise DiraxError("--resume DIR continues the fit in DIR; drop --out or give the same DIR")
    return Path(args.resume or args.out or f"out/synth-fit/{Path(args.target).stem}")


def cmd_synth_render(args, out) -> int:
    from dirax.audio.wav import write_wav

    check_output_folder(Path(args.output))  # before the render, not after it
    document = _read_params(args.params)
    rate, samples = int(document["rate"]), int(document["samples"])
    synth = make_synth(args.synth, document.get("options", {}), rate, samples / rate)
    if args.synth == "fm":
        audio = synth.render(samples=samples, params=document["params"])
    else:
        audio = synth.render(shape=(samples,), params=document["params"])
        audio = audio if audio.ndim == 1 else audio.sum(axis=-1)
    path = Path(args.output)
    write_wav(path, audio, rate)
    print(f"wrote {path} ({samples} samples at {rate} Hz, 16-bit PCM)", file=out)
    return 0


def _read_params(path: str) -> dict:
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise AudioError(f"--params {path}: cannot read it as JSON ({error})") from None
    missing = [
        k
        for k in ("rate", "samples", "params")
        if not isinstance(document, dict) or k not in document
    ]
    if missing:
        raise AudioError(
            f"--params {path}: missing {', '.join(missing)}; give the params.json that "
            "`dirax synth-fit` wrote"
        )
    return document


def add_parser(sub) -> None:
    """Register `dirax synth-fit` and `dirax synth-render` on an argparse subparsers object."""
    p = sub.add_parser(
        "synth-fit",
        help="fit a synth's parameters to a target sound",
        description="Match SYNTH to a target sound (dissertation ch. 4): multi-resolution "
        "spectral, log-mel and Wasserstein losses, Adam, restarts batched with jax.vmap, "
        "gradients by Aδ (default), Pareto-rank early termination and the §4.3.3 selection. "
        "Writes best.wav, best_2..4.wav, params.json, spectrograms.png, convergence.png, "
        "history.csv and summary.json into --out; Ctrl-C leaves a checkpoint that --resume "
        "continues. A folder that holds an earlier run is refused (--resume continues a "
        "synth-fit, --force replaces it).",
    )
    p.add_argument("synth", metavar="SYNTH", help=SYNTH_HELP)
    p.add_argument("--target", required=True, help="the sound to match (WAV, FLAC, OGG)")
    p.add_argument("--out", help="output folder (default: out/synth-fit/TARGET)")
    p.add_argument("--restarts", type=int, default=16, help="random starts, one batch (default 16)")
    p.add_argument("--iters", type=int, default=400, help="iterations per restart (default 400)")
    p.add_argument("--seed", type=int, default=0, help="seed of starts and noise (default 0)")
    p.add_argument(
        "--method",
        choices=("adelta", "ad"),
        default="adelta",
        help="gradient method (default adelta; ad = the plain-AD baseline)",
    )
    p.add_argument("--options", metavar="FILE", help="JSON object of the FM synth's modules")
    p.add_argument("--rate", type=int, default=16000, help="working sample rate (default 16000)")
    p.add_argument(
        "--lr",
        type=float,
        default=0.02,
        help="Adam learning rate, in units of each parameter's range (default 0.02)",
    )
    p.add_argument(
        "--finetune",
        action="store_true",
        help="after the fit, swap the noise branch for a filtered impulse at the onset and "
        "refit the impulse and the ADSR on the first 2048 samples (§4.4.5); writes "
        "best_finetuned.wav (FM synth only)",
    )
    p.add_argument(
        "--onset",
        type=float,
        metavar="SECONDS",
        help="the impulse's time for --finetune (default: where the target first reaches "
        "10%% of its peak)",
    )
    p.add_argument(
        "--finetune-iters",
        type=int,
        metavar="N",
        help="Adam iterations of --finetune (default 200)",
    )
    p.add_argument("--resume", metavar="DIR", help="continue the fit checkpointed in DIR")
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=cmd_synth_fit)

    r = sub.add_parser(
        "synth-render",
        help="render a synth's parameters (a synth-fit params.json) to a WAV file",
        description="Render SYNTH with the parameters, options, rate and length of a "
        "params.json written by `dirax synth-fit`, as 16-bit PCM WAV.",
    )
    r.add_argument("synth", metavar="SYNTH", help=SYNTH_HELP)
    r.add_argument("--params", required=True, help="params.json of a synth-fit")
    r.add_argument("-o", "--output", required=True, help="the WAV file to write")
    r.set_defaults(run=cmd_synth_render)


__all__ = ["add_parser", "cmd_synth_fit", "cmd_synth_render", "make_synth", "read_options"]
