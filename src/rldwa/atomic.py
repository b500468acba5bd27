"""Atomic file output: write to a temporary file beside the target, then rename.

A reader never sees a half-written file, and an error (or Ctrl-C) leaves the previous file, or
nothing, behind. The result gets the permissions an ordinary ``open(path, "w")`` would give
(``0o666`` less the umask), not the private ``0o600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from rldwa.errors import RldwaError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_open(
    path: str | Path, mode: str = "w", what: str = "", **kwargs: Any
) -> Iterator[IO[Any]]:
    """Open a temporary file for writing that replaces ``path`` when the block succeeds.

    Parameters
    ----------
    path : str or Path
        Target file; its parent folders are created.
    mode : {"w", "wb"}
        Text or binary.
    what : str
        What is written, for the error message (``"figure"`` -> "cannot write figure PATH").
    **kwargs
        Passed to :func:`os.fdopen` (``encoding``, ``newline``).

    Raises
    ------
    RldwaError
        The folder or file cannot be written (one line naming the path).
    """
    path = Path(path)
    label = f"{what} " if what else ""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise RldwaError(f"cannot write {label}{path}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RldwaError(f"cannot write {label}{path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_writable_dir(folder: str | Path) -> Path:
    """Create ``folder`` if needed and check a file can be written there, before long work.

    Raises
    ------
    RldwaError
        The folder cannot be created or written (one line naming it).
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise RldwaError(f"cannot write to {folder}: {exc.strerror or exc}") from None
    return folder


def safe_filename(*parts: object, suffix: str = "", limit: int = 120) -> str:
    """A file name built from ``parts`` (joined by ``_``) that stays inside its folder.

    Names that come from file contents (a scenario's ``name: /etc/x`` or ``../../x``) must
    not choose where a file is written: every character outside ``[A-Za-z0-9._-]`` becomes
    ``_``, leading dots are dropped (no ``..``, no hidden files) and the stem is cut to
    ``limit`` characters.

    Examples
    --------
    >>> safe_filename("../../etc/passwd", "diff", suffix=".png")
    'etc_passwd_diff.png'
    """
    raw = "_".join(str(p) for p in parts)
    name = re.sub(r"[^A-Za-z0-9._-]+", "_", raw)
    name = re.sub(r"\.{2,}", ".", name).lstrip("._")[:limit] or "unnamed"
    return name + suffix


def check_can_create(path: str | Path, what: str = "") -> Path:
    """Check, without creating anything, that ``path`` (a file or folder) could be written.

    The nearest existing ancestor must be a writable folder, and ``path`` itself, when it
    exists, must not be a special file.

    Raises
    ------
    RldwaError
        One line naming the path and the problem.
    """
    path = Path(path)
    label = f"{what} " if what else ""
    probe = path if path.is_dir() else path.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise RldwaError(f"cannot write {label}{path}: {probe} is not a folder")
    try:  # an unnamed temporary file: nothing is left behind, even on a crash
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise RldwaError(f"cannot write {label}{path}: cannot write to {probe}: "
                         f"{exc.strerror or exc}") from None
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8); returns the path."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return Path(path)
