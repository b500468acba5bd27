"""``numba.njit(cache=True)`` that never kills a command when no cache can be written.

numba looks for a cache folder at decoration time (the package's ``__pycache__``, then
``$NUMBA_CACHE_DIR``, then the user cache folder under ``$HOME``) and raises "no locator
available" when none is writable: for a user who cannot write the installed package or
``$HOME`` every command would die at import. :func:`njit_cached` then uses a private folder
under the system temporary directory (created mode 0700 and used only when this user owns it:
numba's cache index is a pickle, so a folder others can write must never be read), and as the
last resort compiles without a cache.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba


def private_cache_dir(base: str | None = None) -> str | None:
    """A cache folder only this user can write, under ``base`` (default: the temp folder)."""
    try:
        root = Path(base or tempfile.gettempdir())
        uid = os.getuid() if hasattr(os, "getuid") else 0
        path = root / f"rldwa-numba-{uid}"
        path.mkdir(mode=0o700, exist_ok=True)
        st = path.lstat()
        if (not stat.S_ISDIR(st.st_mode) or st.st_uid != uid
                or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
            path = Path(tempfile.mkdtemp(prefix="rldwa-numba-", dir=root))
        with tempfile.TemporaryFile(dir=path):
            pass
        return str(path)
    except OSError:
        return None


def njit_cached(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, **options)`` with the fallbacks of the module docstring."""

    def wrap(func: Callable[..., Any]) -> Any:
        try:
            return numba.njit(cache=True, **options)(func)
        except RuntimeError as exc:
            if "no locator" not in str(exc):
                raise
        folder = private_cache_dir()
        if folder is not None:
            numba.config.CACHE_DIR = folder
            try:
                return numba.njit(cache=True, **options)(func)
            except RuntimeError:
                pass
        return numba.njit(cache=False, **options)(func)

    return wrap
