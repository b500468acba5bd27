"""Profile, parameter, gain and sweep arguments: bad input is one line and exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from cli_errors import one_line_error
from rldwa.config import Config, load_config
from rldwa.errors import RldwaError
from rldwa.eval.sweep import format_sweep, parse_sweep, set_key


@pytest.mark.parametrize(("argv", "needle"), [
    (["--profile", "fantasy"], "profile"),
    (["--set", "perception.sync=soon"], "perception.sync"),
    (["--set", "perception.latency"], "GROUP.KEY=VALUE"),
    (["--set", "perception.latncy_s=0.1"], "latency_s"),
    (["--sweep", "perception.latency_s="], "--sweep"),
    (["--sweep", "perception.miss_prob=0,2"], "miss_prob"),
    (["--controller", "omni-p:fast"], "omni-p:K"),
    (["--controller", "diff:2"], "only omni-p"),
    (["--gain", "-1"], "gain"),
])
def test_bad_profile_arguments_are_one_line_errors(capsys, argv, needle):
    line = one_line_error(capsys, ["evaluate", "--scenario", "s1-u-path", "--runs", "1",
                                    *argv])
    assert needle in line


def test_params_file_errors_name_the_file(capsys, tmp_path: Path):
    bad = tmp_path / "p.yaml"
    bad.write_text("- not a mapping\n")
    assert "p.yaml" in one_line_error(capsys, ["demo", "--params", str(bad), "--out",
                                                str(tmp_path)])
    assert "not found" in one_line_error(capsys, ["demo", "--params", str(tmp_path / "x.yaml"),
                                                   "--out", str(tmp_path)])


def test_sweep_values_and_set_key():
    key, values = parse_sweep("perception.latency_s=0,0.05,0.25", Config())
    assert key == "perception.latency_s" and values == [0, 0.05, 0.25]
    cfg = set_key(load_config(profile="real"), "perception.sync", "latest")
    assert cfg.perception.sync == "latest" and cfg.perception.latency_s == 0.12
    with pytest.raises(RldwaError, match="unknown key"):
        set_key(Config(), "perception.nope", 1)
    rows = [{"value": 0.1, "controller": "omni-p", "dtheta_mae_deg": 3.0,
             "dtheta_uwb_mae_deg": 6.0, "mean_abs_domega": 0.01, "in_view_fraction": 1.0,
             "wall_collisions": 0.0, "person_contacts": 0.0}]
    assert ("| 0.1 | omni-p | 3.00 | 6.00 | 0.0100 | 100.0 % | 0.0 | 0.0 |"
            in format_sweep(rows, key))
