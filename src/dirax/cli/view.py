"""The `dirax view` command: a local page to edit a program's parameters and animate it.

Part of the command line (`dirax.cli.main` registers `add_parser`); SOURCE is read as
`dirax export` reads it (`dirax.loader.load_source`), the server is `dirax.view.server`.
Serves until Ctrl-C.
"""

from __future__ import annotations

from dirax.cli.args import SOURCE_HELP, add_program_argument


def _open_browser(url: str, out) -> None:
    try:
        import webbrowser

        opened = webbrowser.open(url)
    except Exception as error:  # no browser, no display: the URL is printed anyway
        opened = False
        print(f"(could not open a browser: {error})", file=out)
    if not opened:
        print("(no browser opened; open the URL yourself)", file=out)


def cmd_view(args, out) -> int:
    from dirax.view.server import make_server
    from dirax.view.session import ViewSession

    session = ViewSession.load(args.source, args.program, args.save)
    server = make_server(session, args.port)
    try:
        removed = f", without {', '.join(sorted(session.program.removed))}"
        removed = removed if session.program.removed else ""
        print(f"dirax view: {session.program.name}{removed} at {server.url}", file=out)
        print(f"saving parameters to {session.save_path}; press Ctrl-C to stop", file=out)
        out.flush()
        if not args.no_browser:
            _open_browser(server.url, out)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            print("\ndirax view: stopped", file=out)
    finally:
        server.server_close()
    return 0


def add_parser(sub) -> None:
    """Register `dirax view` on an argparse subparsers object."""
    p = sub.add_parser(
        "view",
        help="open a local page that renders SOURCE with sliders for its parameters",
        description="Serve a local editing page on 127.0.0.1 (only): the program rendered "
        "live with WebGL2, one slider per parameter component, a time control (iTime), a box "
        "to edit the animate() function, and a button that saves the parameters to "
        "params.json. SOURCE is a fit result folder (saves to its params.json), a built-in "
        "name or a shader file (saves to --save, default ./params.json).",
    )
    p.add_argument("source", metavar="SOURCE", help=SOURCE_HELP)
    p.add_argument(
        "--port",
        type=int,
        default=8765,
        help="the port on 127.0.0.1 (default 8765; 0 picks a free one and prints it)",
    )
    p.add_argument("--no-browser", action="store_true", help="print the URL, do not open a browser")
    p.add_argument(
        "--save",
        metavar="PATH",
        help="where Save writes the parameters (default: the fit folder's params.json, "
        "else ./params.json)",
    )
    add_program_argument(p)
    p.set_defaults(run=cmd_view)


__all__ = ["add_parser", "cmd_view"]
