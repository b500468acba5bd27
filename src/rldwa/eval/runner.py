"""Closed-loop evaluation runs: a scenario, a controller, a seed -> metrics and a log.

Controllers (``omni-rl``, ``omni-p`` and ``omni-p:K`` with gain K, ``omni-dwa``, ``diff``) are
built by
:func:`rldwa.control.controllers.make_follower`; the simulated base is ``diff`` for ``diff`` and
``omni`` otherwise (:func:`~rldwa.control.controllers.sim_drive`).

The person's measured position (``ideal`` perception: true position plus noise while in view)
is the follower's goal; the metrics use ground truth, as the paper's UWB system did. Run ``k`` of
a batch uses seed ``seed + k``; its generator drives the sensor noise and a small run-to-run
variation of the person (walking speed x U(0.9, 1.1)), so the seven runs per cell of the table
are different walks, as in the paper.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.control.controllers import check_controller, load_policy, make_follower, sim_drive
from rldwa.control.follower import FollowerInput
from rldwa.errors import RldwaError
from rldwa.eval.metrics import RunMetrics, compute_metrics
from rldwa.world.registry import load_scenario
from rldwa.world.scenario import Scenario

SPEED_JITTER = 0.1


class RunResult(NamedTuple):
    """One evaluated run.

    Attributes
    ----------
    metrics : RunMetrics
        Its figures.
    log : dict of ndarray
        Its ground-truth log (``SimLog.to_arrays()``).
    scenario : str
        The scenario name or file it was loaded from (to draw it again).
    """

    metrics: RunMetrics
    log: dict[str, np.ndarray]
    scenario: str = ""


def vary_scenario(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The run-to-run variation: the person's speed scaled by U(1 - j, 1 + j)."""
    factor = float(rng.uniform(1.0 - SPEED_JITTER, 1.0 + SPEED_JITTER))
    person = dataclasses.replace(scenario.person, speed=scenario.person.speed * factor)
    return dataclasses.replace(scenario, person=person)


def run_episode(
    scenario: Scenario,
    controller: str,
    seed: int,
    config: Config | None = None,
    policy: str | Path | None = None,
    vary: bool = True,
    gain: float | None = None,
) -> RunResult:
    """Run one closed-loop episode until the simulator is done and score it.

    ``gain`` (1/s) is ``omni-p``'s proportional gain when the name does not carry one.
    """
    from rldwa.sim.simulator import Simulator

    config = config or Config()
    drive = check_controller(controller)
    rng = np.random.default_rng(seed)
    if vary:
        scenario = vary_scenario(scenario, rng)
    follower = make_follower(controller, scenario.grid, config, policy, gain=gain)
    sim = Simulator(scenario, config, sim_drive(drive), rng=rng)
    obs = sim.reset()
    while not sim.done:
        out = follower.step(FollowerInput(obs.time, obs.odom, obs.scan, obs.person))
        obs = sim.step(out.command)
    log = sim.log.to_arrays()
    ref = str(scenario.source) if scenario.source is not None else scenario.name
    metrics = compute_metrics(log, scenario.name, controller, seed, config.sim.profile)
    return RunResult(metrics, log, ref)


def _job(args: tuple[str, str, int, Config, str | None, float | None]) -> RunResult:
    name, controller, seed, config, policy, gain = args
    res = run_episode(load_scenario(name), controller, seed, config, policy, gain=gain)
    return res._replace(scenario=name)


def evaluate(
    scenarios: Sequence[str],
    controllers: Sequence[str],
    runs: int,
    seed: int = 0,
    config: Config | None = None,
    policy: str | Path | None = None,
    jobs: int = 1,
    progress: bool = True,
    on_result: Callable[[RunResult], None] | None = None,
    gain: float | None = None,
) -> list[RunResult]:
    """Run every scenario x controller ``runs`` times (seeds ``seed .. seed + runs - 1``).

    Scenario names or files are loaded (and validated) before anything runs, so a bad name fails
    at once. ``jobs > 1`` spreads the runs over worker processes; results come back in the
    deterministic order scenario, controller, run.
    """
    from tqdm import tqdm

    config = config or Config()
    if runs < 1:
        raise RldwaError("--runs must be at least 1")
    for c in controllers:
        check_controller(c)
    for s in scenarios:
        load_scenario(s)
    if policy is not None and any(c == "omni-rl" for c in controllers):
        load_policy(policy)  # fail early on a bad policy file
    tasks = [
        (s, c, seed + k, config, None if policy is None else str(policy), gain)
        for s in scenarios
        for c in controllers
        for k in range(runs)
    ]
    results: list[RunResult] = []
    bar = tqdm(total=len(tasks), desc="runs", unit="run", disable=not progress)
    try:
        for res in _map(_job, tasks, jobs):
            results.append(res)
            if on_result is not None:
                on_result(res)
            bar.update(1)
            bar.set_postfix_str(f"{res.metrics.scenario}/{res.metrics.controller}")
    finally:
        bar.close()
    return results


def _map(fn: Callable, tasks: list, jobs: int) -> Iterable:
    if jobs <= 1 or len(tasks) <= 1:
        return map(fn, tasks)
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    pool = ctx.Pool(min(jobs, len(tasks)))

    def gen() -> Iterable:
        try:
            yield from pool.imap(fn, tasks)
        finally:
            pool.terminate()

    return gen()
