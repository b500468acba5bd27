"""Connecting to Ray and mapping tasks over it (imported lazily; the ``scale`` extra).

Without an address a local Ray starts on this machine's cores; ``--address auto`` joins a running
cluster, ``ray://host:10001`` connects a client. Tasks are plain functions of picklable
arguments, so a sweep's results equal a local run's at the same seeds: the same function runs
with the same arguments, only elsewhere.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from rldwa.errors import RldwaError

RAY_HINT = "rldwa sweep needs Ray: pip install 'rldwa[scale]' (or use evaluate --jobs N)"


def import_ray() -> Any:
    """The ``ray`` module, or an :class:`RldwaError` with the install hint."""
    try:
        import ray
    except ImportError:
        raise RldwaError(RAY_HINT) from None
    return ray


def connect(address: str | None = None, num_cpus: int | None = None) -> Any:
    """Initialise Ray once per process and return the module.

    Parameters
    ----------
    address : str, optional
        None: start a local Ray with ``num_cpus`` (default all cores); ``auto`` or
        ``ray://host:port``: join that cluster (which must have rldwa installed).
    num_cpus : int, optional
        Local Ray only: CPUs to offer.
    """
    ray = import_ray()
    if ray.is_initialized():
        return ray
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                              "configure_logging": False}
    try:
        if address is None:
            ray.init(num_cpus=num_cpus or os.cpu_count() or 1, **kwargs)
        else:
            ray.init(address=address, **kwargs)
    except Exception as exc:  # Ray raises bare Exceptions (e.g. its startup timeout)
        where = address or "a local Ray"
        raise RldwaError(f"cannot start or reach {where}: {str(exc).splitlines()[0]}") from None
    return ray


def ray_map(fn: Callable, tasks: list, num_cpus: float = 1.0, max_retries: int = 3
            ) -> Iterator:
    """Run ``fn(task)`` for every task as a Ray task; yield the results in task order.

    A task whose worker dies is retried (``max_retries``) by Ray.
    """
    ray = import_ray()
    remote = ray.remote(num_cpus=num_cpus, max_retries=max_retries)(fn)
    refs = [remote.remote(t) for t in tasks]
    done = 0
    try:
        for ref in refs:
            yield ray.get(ref)
            done += 1
    finally:
        for ref in refs[done:]:  # the caller stopped early (an error, Ctrl-C): drop the rest
            ray.cancel(ref)


def mapper(address: str | None = None, num_cpus: int | None = None
           ) -> Callable[[Callable, list], Iterable]:
    """An ordered ``map(fn, tasks)`` on Ray (for :func:`rldwa.eval.runner.evaluate`)."""
    connect(address, num_cpus)
    return lambda fn, tasks: ray_map(fn, tasks)
