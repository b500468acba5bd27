"""Run many ``rldwa`` command lines in one process (one interpreter start-up for a group).

Reads a JSON list of ``{"argv": [...], "cwd": DIR, "timeout": s}`` from stdin and prints, for
each, one JSON line ``{"rc", "stderr", "stdout", "seconds", "crash"}``. Each case runs
``rldwa.cli.main(argv)`` with its stderr captured and a SIGALRM time limit; the memory cap is
set by the parent (``RLIMIT_AS``) for the whole group.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import sys
import time


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout


def main() -> None:
    from rldwa.cli import main as cli

    cases = json.loads(sys.stdin.read())
    signal.signal(signal.SIGALRM, _alarm)
    home = os.getcwd()
    for case in cases:
        err, out = io.StringIO(), io.StringIO()
        crash = ""
        rc = None
        os.chdir(case.get("cwd", home))
        t0 = time.perf_counter()
        signal.alarm(int(case.get("timeout", 20)))
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                try:
                    rc = cli(case["argv"])
                except SystemExit as exc:
                    rc = exc.code if isinstance(exc.code, int) else 1
        except _Timeout:
            crash = "timeout"
        except MemoryError:
            crash = "MemoryError"
        except BaseException as exc:  # the test reports it
            crash = f"{type(exc).__name__}: {str(exc)[:300]}"
        finally:
            signal.alarm(0)
            os.chdir(home)
        print(json.dumps({"rc": rc, "stderr": err.getvalue()[:4000],
                          "stdout": out.getvalue()[:2000],
                          "seconds": round(time.perf_counter() - t0, 3), "crash": crash}),
              flush=True)


if __name__ == "__main__":
    main()
