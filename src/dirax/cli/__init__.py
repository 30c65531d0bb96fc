"""The `dirax` command line: one module per command, `main` to run them.

The top of the stack: the only package that parses arguments and prints for people.
`dirax.cli.main.main` is the entry point (`dirax ...`, `python -m dirax.cli ...`);
`args` and `output` hold what several commands share. Command modules import `args`,
`output` and the API below, never `main` and never each other; `main` imports them all.
This file imports nothing, so that importing one command module loads only what it needs.
"""
