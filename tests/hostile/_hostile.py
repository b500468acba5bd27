"""Hostile-input harness: the CLI in a subprocess under a memory cap and a time limit.

:func:`run_group` runs many command lines in **one** subprocess (``_runner.py``), with
``RLIMIT_AS`` set in ``preexec_fn`` and a per-case alarm; :func:`run_one` runs a single
``python -m rldwa.cli`` (for cases that need their own process: environment variables,
whole-process crashes). :func:`assert_refused` checks the contract: exit code 2, exactly one
stderr line naming the problem, no traceback, nothing left behind.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

RUNNER = Path(__file__).with_name("_runner.py")
#: Address-space cap of the child. numba/llvmlite and torch reserve ~1-1.5 GiB of virtual
#: memory; measured here: show, evaluate (1 run) and train (5 steps) all run under 1.5 GiB,
#: so 2 GiB leaves room for the legitimate work and none for a 10^9-cell map.
MEM_CAP = 2 * 1024**3


def _cap() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEM_CAP, MEM_CAP))


def _env(extra: dict[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONWARNINGS", None)
    env.update(extra or {})
    return env


def run_group(cases: list[dict[str, Any]], timeout: float = 240.0) -> list[dict[str, Any]]:
    """Run ``cases`` (``argv``, ``cwd``, ``timeout``) in one capped subprocess."""
    proc = subprocess.run([sys.executable, str(RUNNER)], input=json.dumps(cases), text=True,
                          capture_output=True, timeout=timeout, preexec_fn=_cap, env=_env())
    lines = [json.loads(x) for x in proc.stdout.splitlines() if x.startswith("{")]
    assert len(lines) == len(cases), f"runner died (rc {proc.returncode}): {proc.stderr[-2000:]}"
    return lines


def run_one(argv: list[str], cwd: Path, env: dict[str, str] | None = None,
            timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """``python -m rldwa.cli ARGV`` in its own capped subprocess."""
    return subprocess.run([sys.executable, "-m", "rldwa.cli", *argv], cwd=cwd, text=True,
                          capture_output=True, timeout=timeout, preexec_fn=_cap, env=_env(env))


def listing(folder: Path) -> set[str]:
    """Every path under ``folder`` (to prove nothing was left behind)."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def assert_refused(result: dict[str, Any] | subprocess.CompletedProcess[str], pattern: str,
                   where: Path | None = None, before: set[str] | None = None) -> str:
    """Exit 2, one stderr line matching ``pattern``, no traceback, no new file in ``where``."""
    if isinstance(result, dict):
        assert not result["crash"], result
        rc, err = result["rc"], result["stderr"]
    else:
        rc, err = result.returncode, result.stderr
    lines = err.splitlines()
    assert rc == 2, (rc, err[-1500:])
    assert len(lines) == 1, err[-1500:]
    assert "Traceback" not in err
    assert lines[0].startswith("rldwa: error: "), lines[0]
    assert re.search(pattern, lines[0]), (pattern, lines[0])
    if where is not None and before is not None:
        assert listing(where) == before, listing(where) ^ before
    return lines[0]
