"""Hostile command lines: refused in one line, exit 2, before any work and without leftovers.

These run ``rldwa.cli.main`` in-process (argument checks allocate nothing, so no memory cap is
needed); the file cases are in ``test_hostile_files.py`` under a cap.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _hostile import listing

from rldwa.cli import MAX_RUNS, main
from rldwa.eval.runner import MAX_RUNS as RUNNER_MAX_RUNS


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], pattern: str,
             folder: Path) -> str:
    before = listing(folder)
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert pattern in lines[0], lines[0]
    assert listing(folder) == before
    return lines[0]


@pytest.mark.parametrize("argv", [
    ["show", "s1-u-path", "--out", "x.png"],
    ["evaluate", "--scenario", "s1-u-path"],
    ["demo"],
    ["train"],
])
def test_negative_seed(argv: list[str], tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _refused(capsys, [*argv, "--seed", "-1"], "--seed: must lie in [0, 4294967295]", tmp_path)


@pytest.mark.parametrize("value", ["300000000", "0", "-3", "1e9", "x"])
def test_runs_out_of_bounds(value: str, tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _refused(capsys, ["evaluate", "--scenario", "random", "--runs", value], "--runs", tmp_path)
    assert MAX_RUNS == RUNNER_MAX_RUNS


def test_train_out_is_an_existing_file(tmp_path: Path, capsys) -> None:
    f = tmp_path / "taken"
    f.write_text("mine")
    _refused(capsys, ["train", "--out", str(f), "--quiet"], "exists and is not a folder",
             tmp_path)
    assert f.read_text() == "mine"


def test_evaluate_json_is_a_folder(tmp_path: Path, capsys) -> None:
    (tmp_path / "d").mkdir()
    _refused(capsys, ["evaluate", "--scenario", "s1-u-path", "--json", str(tmp_path / "d")],
             "is a folder, not a file", tmp_path)


def test_evaluate_plots_is_a_file(tmp_path: Path, capsys) -> None:
    (tmp_path / "p").write_text("")
    _refused(capsys, ["evaluate", "--scenario", "s1-u-path", "--plots", str(tmp_path / "p")],
             "exists and is not a folder", tmp_path)


def test_output_under_a_file_is_refused(tmp_path: Path, capsys) -> None:
    (tmp_path / "f").write_text("")
    _refused(capsys, ["evaluate", "--scenario", "s1-u-path", "--json",
                      str(tmp_path / "f" / "m.json")], "is not a folder", tmp_path)


def test_replay_out_suffix_checked_before_the_bag(tmp_path: Path, capsys) -> None:
    # the bag does not exist: the --out check comes first, before any reading
    _refused(capsys, ["replay", str(tmp_path / "nobag"), "--out", str(tmp_path / "x.txt")],
             "--out must end in .csv or .json", tmp_path)


def test_show_bad_suffix_and_bench_json_folder(tmp_path: Path, capsys) -> None:
    _refused(capsys, ["show", "s1-u-path", "--out", str(tmp_path / "x.gif")], "'.gif'",
             tmp_path)
    _refused(capsys, ["bench", "--json", str(tmp_path)], "is a folder", tmp_path)


def test_warnings_do_not_add_stderr_lines(tmp_path: Path, capsys) -> None:
    import warnings

    from rldwa import cli

    real = cli._cmd_show

    def noisy(args):
        warnings.warn("something noisy", UserWarning, stacklevel=1)
        return real(args)

    cli_parser = cli.build_parser

    def parser():
        p = cli_parser()
        p._subparsers._group_actions[0].choices["show"].set_defaults(func=noisy)
        return p

    try:
        cli.build_parser = parser
        with warnings.catch_warnings():
            _refused(capsys, ["show", str(tmp_path / "none.yaml"), "--out",
                              str(tmp_path / "x.png")], "scenario file not found", tmp_path)
    finally:
        cli.build_parser = cli_parser


def test_names_from_files_cannot_choose_where_figures_go(tmp_path: Path, capsys) -> None:
    """Scenario ``name: ../../x`` or ``/abs/x``: the figures stay inside ``--plots``."""
    work = tmp_path / "work"
    work.mkdir()
    scen = []
    for i, name in enumerate(["../../escaped", str(tmp_path / "abs" / "escaped")]):
        p = work / f"s{i}.yaml"
        p.write_text(f"name: {name}\nmap: {{size: [4, 3], resolution: 0.05}}\n"
                     "robot: {start: [1.0, 1.5, 0.0]}\nperson: {route: [[2.5, 1.5], [3.0, 1.5]]}"
                     "\nduration: 1.0\n")
        scen.append(str(p))
    plots = work / "plots"
    rc = main(["evaluate", "--scenario", *scen, "--controller", "omni-p", "--runs", "1",
               "--plots", str(plots), "--json", str(work / "m.json"), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    made = sorted(p.name for p in plots.iterdir())
    assert len(made) == 2 and all(m.endswith("escaped_omni-p_seed0.png") for m in made), made
    assert all("/" not in m and not m.startswith(".") for m in made)
    strays = [p for p in tmp_path.rglob("*escaped*") if p.parent != plots]
    assert strays == []


@pytest.mark.parametrize(("setting", "pattern"), [
    ("val_worlds=abc", "preset val_worlds takes an integer"),
    ("val_worlds=0", "preset val_worlds must lie in [1, 1000]"),
    ("val_score=foo", "preset val_score must be one of"),
    ("val_paired=maybe", "preset val_paired takes true or false"),
    ("nope=1", "unknown preset setting 'nope'"),
    ("val_worlds", "--preset-set takes FIELD=VALUE"),
    ("net_arch=64,x", "preset net_arch takes a comma-separated list of integers"),
])
def test_bad_preset_settings_name_the_field(setting: str, pattern: str, tmp_path: Path,
                                            capsys) -> None:
    _refused(capsys, ["train", "--out", str(tmp_path / "o"), "--quiet", "--preset-set",
                      setting], pattern, tmp_path)
