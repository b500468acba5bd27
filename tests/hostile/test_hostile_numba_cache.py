"""A user who cannot write the package folder, ``$HOME`` or ``$NUMBA_CACHE_DIR``.

numba's ``cache=True`` then finds no cache folder and raised "no locator available" at import:
every command died. We are root here (permissions do not stop us), so the folders are made
unwritable the way that stops root too: each ``__pycache__`` of a copy of the package is a
*file*, and ``HOME``, ``XDG_CACHE_HOME`` and ``NUMBA_CACHE_DIR`` point below ``/dev/null``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _hostile import MEM_CAP

import rldwa

KERNEL = """
import numpy as np, rldwa, numba
from rldwa.world.grid import OccupancyGrid
g = OccupancyGrid.empty((4.0, 3.0), 0.05)
g.add_rect(1.0, 1.0, 2.0, 2.0)
r = g.cast_rays(0.5, 0.5, np.array([0.0, 0.7, 1.2]), 10.0)
print(rldwa.__file__, numba.config.CACHE_DIR or "-", np.round(r, 2).tolist())
"""


@pytest.fixture(scope="module")
def locked(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    root = tmp_path_factory.mktemp("ro")
    pkg = root / "site"
    shutil.copytree(Path(rldwa.__file__).parent, pkg / "rldwa",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for d in [p for p in (pkg / "rldwa").rglob("*") if p.is_dir()] + [pkg / "rldwa"]:
        (d / "__pycache__").write_text("not a folder")  # numba's in-tree cache cannot be made
    tmp = root / "tmp"
    tmp.mkdir()
    env = {**os.environ, "PYTHONPATH": str(pkg), "HOME": "/dev/null/home",
           "XDG_CACHE_HOME": "/dev/null/cache", "NUMBA_CACHE_DIR": "/dev/null/numba",
           "TMPDIR": str(tmp), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("PYTHONWARNINGS", None)
    return pkg, env


def _run(code: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    import resource

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEM_CAP, MEM_CAP))

    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, text=True,
                          capture_output=True, timeout=240, preexec_fn=cap)


def _expected() -> str:
    from rldwa.world.grid import OccupancyGrid

    g = OccupancyGrid.empty((4.0, 3.0), 0.05)
    g.add_rect(1.0, 1.0, 2.0, 2.0)
    return str(np.round(g.cast_rays(0.5, 0.5, np.array([0.0, 0.7, 1.2]), 10.0), 2).tolist())


def test_cli_falls_back_to_a_private_temporary_cache(locked, tmp_path: Path) -> None:
    pkg, env = locked
    p = subprocess.run([sys.executable, "-m", "rldwa.cli", "show", "s1-u-path", "--out",
                        str(tmp_path / "s1.png")], env=env, cwd=pkg.parent, text=True,
                       capture_output=True, timeout=240)
    assert p.returncode == 0 and p.stderr == "", p.stderr[-2000:]  # no warning lines either
    assert (tmp_path / "s1.png").stat().st_size > 1000
    cache = Path(env["TMPDIR"]) / f"rldwa-numba-{os.getuid()}"
    assert list(cache.rglob("*.nbi"))  # numba wrote its cache in the private folder
    assert (cache.stat().st_mode & 0o777) == 0o700


def test_compiles_without_a_cache_when_nothing_is_writable(locked) -> None:
    pkg, env = locked
    code = ("import rldwa.jit as j; j.private_cache_dir = lambda base=None: None\n" + KERNEL)
    p = _run(code, env, pkg.parent)
    assert p.returncode == 0 and p.stderr == "", p.stderr[-2000:]
    where, cache, ranges = p.stdout.split(" ", 2)
    assert where.startswith(str(pkg))  # the locked copy was imported, not the checkout
    assert cache == "/dev/null/numba"  # unchanged: nothing writable, compiled uncached
    assert ranges.strip() == _expected()  # same rays as the normal install


def test_a_shared_or_foreign_cache_folder_is_never_used(tmp_path: Path) -> None:
    """numba's cache index is a pickle: a folder others can write must not be read."""
    from rldwa.jit import private_cache_dir

    mine = tmp_path / f"rldwa-numba-{os.getuid()}"
    mine.mkdir(mode=0o700)
    assert private_cache_dir(str(tmp_path)) == str(mine)
    mine.chmod(0o777)  # group/world writable: someone could plant a cache
    other = private_cache_dir(str(tmp_path))
    assert other is not None and other != str(mine)
    assert (Path(other).stat().st_mode & 0o777) == 0o700
    assert private_cache_dir("/dev/null/x") is None
