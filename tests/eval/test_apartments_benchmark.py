"""benchmarks/apartments.py: the issue-10 figures' command, with a candidate yaw policy."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmark_scripts import load_benchmark

ROOT = Path(__file__).resolve().parents[2]
IDEAL = ROOT / "src" / "rldwa" / "policies" / "omni_yaw_sac_ideal.npz"


def _main():
    return load_benchmark("apartments").main


def test_policy_flag_runs_omni_rl_with_that_policy(tmp_path, capsys) -> None:
    main = _main()
    mae = {}
    for name, extra in (("shipped", []), ("ideal", ["--policy", str(IDEAL)])):
        out = tmp_path / f"{name}.json"
        assert main(["--seeds", "3", "4", "--json", str(out), *extra]) == 0
        runs = json.loads(out.read_text())["runs"]
        assert len(runs) == 1 and runs[0]["controller"] == "omni-rl"
        mae[name] = runs[0]["dtheta_mae_deg"]
    assert mae["shipped"] != mae["ideal"]  # the flag reached the follower


def test_a_bad_policy_file_is_a_one_line_error_before_any_run(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a policy")
    with pytest.raises(SystemExit) as exc:
        _main()(["--seeds", "0", "1", "--policy", str(bad)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--policy" in err and "bad." in err and "Traceback" not in err  # names the file
