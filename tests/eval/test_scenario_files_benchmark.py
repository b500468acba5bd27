"""benchmarks/scenario_files_check.py: bad arguments are one-line usage errors, not tracebacks."""

from __future__ import annotations

import pytest

from benchmark_scripts import load_benchmark


@pytest.mark.parametrize("argv, names", [
    (["--policy", "BAD"], ("--policy", "bad.")),
    (["--scenarios", "no-such-room"], ("--scenarios", "no-such-room")),
    (["--seeds", "0"], ("--seeds",)),
])
def test_bad_arguments_are_a_one_line_error_before_any_run(tmp_path, capsys, argv,
                                                          names) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a policy")
    argv = [str(bad) if a == "BAD" else a for a in argv]
    with pytest.raises(SystemExit) as exc:
        load_benchmark("scenario_files_check").main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert all(n in err for n in names) and "Traceback" not in err
