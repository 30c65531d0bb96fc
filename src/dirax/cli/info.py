"""The `dirax info` command: a program's axes, ops, parameters, Dirac parameters, continuity.

Part of the command line (`dirax.cli.main` registers `add_parser`); the facts come from
`Program.info()`. `--dump` prints the traced IR, `--dump-after PASS` the IR after one pass of
`dirax.compile.compile_graph` (any name of `dirax.compile.PASSES`), so
the pipeline can be watched one pass at a time.
"""

from __future__ import annotations

from dirax.cli.args import SPEC_HELP
from dirax.cli.output import first_line, param_count
from dirax.errors import DiraxError
from dirax.loader import load_program
from dirax.shaders import default_size


def _fmt_value(value, collapse: bool = False) -> str:
    if isinstance(value, tuple) and collapse and len(set(value)) == 1:
        return _fmt_value(value[0])
    if isinstance(value, tuple):
        return "(" + ", ".join(_fmt_value(v) for v in value) + ")"
    return f"{value:g}"


def pass_names() -> tuple[str, ...]:
    """The passes --dump-after can show: the compile path's own list, in pipeline order."""
    from dirax.compile import PASSES

    return PASSES


def check_pass(name: str) -> None:
    if name not in pass_names():
        raise DiraxError(
            f"--dump-after: unknown pass {name!r}; the passes are: {', '.join(pass_names())}"
        )


def _print_params(info: dict, out) -> None:
    for p in info["params"]:
        shape = "scalar" if not p["shape"] else f"vec{p['shape'][0]}"
        lo, hi = p["range"]
        size = p["shape"][0] if p["shape"] else 1
        if p["dirac"] and len(p["dirac"]) == size:
            dirac = "Dirac"
        elif p["dirac"]:
            dirac = f"Dirac in components {p['dirac']}"
        else:
            dirac = "-"
        print(
            f"  {p['name']:<16} {shape:<7} default {_fmt_value(p['default']):<22} "
            f"range [{_fmt_value(lo, True)}, {_fmt_value(hi, True)}]  {dirac}",
            file=out,
        )


def _continuity(cont: list[bool]) -> str:
    if all(cont):
        return "continuous"
    if not any(cont):
        return "discontinuous"
    return ", ".join(
        f"channel{i} {'continuous' if c else 'discontinuous'}" for i, c in enumerate(cont)
    )


def _print_ir(program, dump: bool, dump_after: str | None, out) -> None:
    from dirax.compile import compile_graph
    from dirax.ir.printer import dump as dump_text

    if dump:
        print(dump_text(compile_graph(program)), file=out)
    if dump_after is not None:
        graph = compile_graph(program, dump_after)
        print(f"--- IR after {dump_after} ---\n{dump_text(graph)}", file=out)


def cmd_info(args, out) -> int:
    if args.dump_after is not None:
        check_pass(args.dump_after)  # before anything is printed
    program = load_program(args.shader)
    info = program.info()
    print(f"program   {info['name']}", file=out)
    print(f"about     {first_line(program.__doc__)}", file=out)
    print(f"axes      {', '.join(info['axes'])}", file=out)
    channels = info["channels"]
    print(f"output    {'scalar' if channels == 0 else f'vec{channels}'}", file=out)
    if len(info["axes"]) == 2:
        w, h = default_size(program)
        print(f"size      {w}x{h} (default for render)", file=out)
    print(f"nodes     {info['nodes']}", file=out)
    ops = ", ".join(f"{op} {n}" for op, n in sorted(info["ops"].items(), key=lambda kv: -kv[1]))
    print(f"ops       {ops}", file=out)
    print(f"params    {param_count(program)}", file=out)
    _print_params(info, out)
    dirac_params = info["dirac_params"]
    print("Dirac params (move a discontinuity): " + (", ".join(dirac_params) or "none"), file=out)
    print(f"output continuity: {_continuity(info['output_continuous'])}", file=out)
    _print_ir(program, args.dump, args.dump_after, out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax info` on an argparse subparsers object."""
    p = sub.add_parser(
        "info",
        help="describe a program: parameters, Dirac parameters, ops",
        description="Describe a program: axes, node count, op histogram, parameters (shape, "
        "default, range), which parameters are Dirac (move a discontinuity), output continuity.",
    )
    p.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p.add_argument("--dump", action="store_true", help="also print the program's IR")
    p.add_argument(
        "--dump-after",
        metavar="PASS",
        help="also print the IR after one compile pass: trace, or a transform such as ad, "
        "adelta or smooth",
    )
    p.set_defaults(run=cmd_info)


__all__ = ["add_parser", "check_pass", "cmd_info", "pass_names"]
