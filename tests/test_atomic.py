"""Atomic output: ordinary permissions, nothing half-written left behind."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from rldwa.atomic import atomic_open, atomic_write_text
from rldwa.errors import RldwaError


def test_written_file_has_ordinary_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        p = atomic_write_text(tmp_path / "a" / "b.txt", "hello\n")
    finally:
        os.umask(old)
    assert p.read_text() == "hello\n"
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_failure_inside_the_block_keeps_the_old_file(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    p.write_text("old")
    with pytest.raises(ZeroDivisionError), atomic_open(p) as fh:
        fh.write("new, half")
        _ = 1 / 0
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["m.json"]


def test_unwritable_target_is_one_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RldwaError, match=r"cannot write table .*file/sub/t.md"):
        with atomic_open(blocker / "sub" / "t.md", what="table") as fh:
            fh.write("x")
