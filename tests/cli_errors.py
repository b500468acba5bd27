"""The CLI contract on bad input, for the CLI tests: exit 2, one stderr line, no traceback."""

from __future__ import annotations

from rldwa.cli import main


def one_line_error(capsys, argv: list[str]) -> str:
    """Run ``rldwa argv``; assert exit code 2 and exactly one ``rldwa: error:`` line; return it."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rldwa: error: ")
    assert err.endswith("\n") and err.count("\n") == 1
    assert "Traceback" not in err
    return lines[0]
