"""``rldwa show``: scenario drawings, and one-line errors with exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from cli_errors import one_line_error
from rldwa.cli import main
from rldwa.errors import RldwaError
from rldwa.eval.report import plot_scenario
from rldwa.world.registry import load_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["s1-u-path", "s2-narrow", "s3-clutter", "s4-wall", "random"])
def test_show_writes_a_png(name: str, tmp_path: Path, capsys) -> None:
    out = tmp_path / "figs" / f"{name}.png"  # parent folder does not exist yet
    assert main(["show", name, "--out", str(out), "--seed", "3"]) == 0
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 10_000
    assert str(out) in capsys.readouterr().out
    assert [p.name for p in out.parent.iterdir()] == [out.name]  # no temporary left


def test_show_random_seeds_differ(tmp_path: Path) -> None:
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["show", "random", "--seed", "1", "--out", str(a)]) == 0
    assert main(["show", "random", "--seed", "2", "--out", str(b)]) == 0
    assert a.read_bytes() != b.read_bytes()




def test_show_unknown_name(tmp_path: Path, capsys) -> None:
    line = one_line_error(capsys, ["show", "s3-cluter", "--out", str(tmp_path / "x.png")])
    assert "unknown scenario 's3-cluter'" in line and "did you mean 's3-clutter'" in line
    for name in ("s1-u-path", "s2-narrow", "s3-clutter", "s4-wall", "random"):
        assert name in line
    assert not (tmp_path / "x.png").exists()


def test_show_bad_file(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nmap: {size: [4, 4]}\nrobot: {start: [1, 1, 0]}\n"
                   "person: {route: [[2, 2], [3, 3]], speeed: 0.5}\n")
    line = one_line_error(capsys, ["show", str(bad), "--out", str(tmp_path / "x.png")])
    assert str(bad) in line and "'speeed'" in line and "did you mean 'speed'" in line


def test_show_missing_file(tmp_path: Path, capsys) -> None:
    line = one_line_error(capsys, ["show", str(tmp_path / "none.yaml"),
                                    "--out", str(tmp_path / "x.png")])
    assert "scenario file not found" in line


def test_show_bad_extension(tmp_path: Path, capsys) -> None:
    line = one_line_error(capsys, ["show", "s1-u-path", "--out", str(tmp_path / "x.gif")])
    assert "'.gif'" in line and ".png" in line
    assert list(tmp_path.iterdir()) == []


def test_show_missing_argument(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["show", "s1-u-path"])
    assert exc.value.code == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.parametrize("ext", [".pdf", ".svg"])
def test_plot_scenario_vector_formats(tmp_path: Path, ext: str) -> None:
    out = plot_scenario(load_scenario("s4-wall"), tmp_path / f"s4{ext}")
    data = out.read_bytes()
    if ext == ".pdf":
        assert data.startswith(b"%PDF")
    else:
        assert b"<svg" in data[:2000]


def test_plot_scenario_unwritable(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RldwaError, match="cannot write figure"):
        plot_scenario(load_scenario("s1-u-path"), blocker / "sub" / "x.png")
