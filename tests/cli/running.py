"""Running `dirax` in-process for the CLI tests: the exit status must be 0, (stdout, stderr)."""

from __future__ import annotations

from dirax.cli.main import main


def run(capsys, *argv):
    """`dirax ARGV...` in this process; asserts exit status 0 and returns (stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out, err
