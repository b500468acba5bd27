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
from typing import Any, NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.control.controllers import (
    PolicyLike,
    check_controller,
    load_policy,
    make_follower,
    sim_drive,
)
from rldwa.control.follower import FollowerInput, FollowerOutput
from rldwa.control.policy import NumpyPolicy
from rldwa.errors import RldwaError
from rldwa.eval.follow_metrics import FollowTrace
from rldwa.eval.metrics import RunMetrics, compute_metrics
from rldwa.world.registry import load_scenario
from rldwa.world.scenario import Scenario
from rldwa.world.schema import validate_scenario

SPEED_JITTER = 0.1


class RunResult(NamedTuple):
    """One evaluated run.

    Attributes
    ----------
    metrics : RunMetrics
        Its figures.
    log : dict of ndarray
        Its ground-truth log (``SimLog.to_arrays()``).
    scenario : Scenario or None
        The scenario that was run (before the run-to-run variation), to draw it.
    """

    metrics: RunMetrics
    log: dict[str, np.ndarray]
    scenario: Scenario | None = None


def vary_scenario(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The run-to-run variation: the person's speed scaled by U(1 - j, 1 + j).

    The run keeps the scenario's time after the walk (``duration - walk_time``, the time the
    robot has to close up once the person stands at the end of the route): a slower walk makes
    the run longer by the added walking time (as :func:`rldwa.world.home.add_home_life` does for
    the added route); a faster one, or a run cut before the end of the walk, leaves the duration
    as it is. Without this, a random
    apartment (10 s margin over a ~100 s walk) walked 10 % slower ended while the person was still
    walking, and the robot, 1.5-2 m behind them, counted as not having caught up.
    """
    factor = float(rng.uniform(1.0 - SPEED_JITTER, 1.0 + SPEED_JITTER))
    person = dataclasses.replace(scenario.person, speed=scenario.person.speed * factor)
    longer = max(0.0, person.walk_time - scenario.person.walk_time)
    if scenario.duration <= scenario.person.walk_time:  # cut before the end of the walk: as is
        longer = 0.0
    return dataclasses.replace(scenario, person=person, duration=scenario.duration + longer)


MAX_RUNS = 10_000
"""Most runs per scenario and controller (the task list is built up front)."""


def run_episode(
    scenario: Scenario,
    controller: str,
    seed: int,
    config: Config | None = None,
    policy: PolicyLike = None,
    vary: bool = True,
    on_step: Callable[[Any, FollowerOutput, Any], None] | None = None,
    gain: float | None = None,
) -> RunResult:
    """Run one closed-loop episode until the simulator is done and score it.

    ``policy``: the yaw policy of ``omni-rl`` (a loaded :class:`NumpyPolicy`, a file, or None
    for the shipped one). ``on_step(obs, out, sim)``, if given, sees every step before the
    command is executed (the observation, the follower's output and the simulator):
    ``--bag-out`` writes it. ``gain`` (1/s) is ``omni-p``'s proportional gain when the name
    does not carry one.
    """
    from rldwa.sim.episode import EpisodeRunner
    from rldwa.sim.simulator import Simulator

    config = config or Config()
    drive = check_controller(controller)
    rng = np.random.default_rng(seed)
    if vary:
        scenario = vary_scenario(scenario, rng)
    follower = make_follower(controller, scenario.grid, config, policy, gain=gain)
    base = scenario
    sim = Simulator(scenario, config, sim_drive(drive), rng=rng)
    trace = FollowTrace()

    def control(obs: Any) -> Any:
        out = follower.step(FollowerInput(obs.time, obs.odom, obs.scan, obs.person, obs.others,
                                          obs.local_odom))
        est = out.target
        trace.append(out.mode, out.reason, None if est is None else est[:2],
                     float("nan") if est is None else est.age)
        if on_step is not None:
            on_step(obs, out, sim)
        return out.command

    EpisodeRunner(sim, control).run()
    log = sim.log.to_arrays()
    f = config.follow
    metrics = compute_metrics(log, scenario.name, controller, seed, config.sim.profile,
                              trace.to_arrays(), f.min_distance, f.truncate_distance)
    return RunResult(metrics, log, base)


def _job(
    args: tuple[Scenario, str, int, Config, NumpyPolicy | None, str | None, float | None],
) -> RunResult:
    scenario, controller, seed, config, policy, bag_dir, gain = args
    if bag_dir is None:
        res = run_episode(scenario, controller, seed, config, policy, gain=gain)
    else:
        from rldwa.ros2.export import RunBagWriter, bag_name, step_writer

        path = Path(bag_dir) / bag_name(scenario.name, controller, seed)
        with RunBagWriter(path, scenario.grid, config) as writer:
            res = run_episode(scenario, controller, seed, config, policy,
                              on_step=step_writer(writer), gain=gain)
    # the parent holds the scenario: do not send it back with every result
    return res._replace(scenario=None)


def evaluate(
    scenarios: Sequence[str | Scenario],
    controllers: Sequence[str],
    runs: int,
    seed: int = 0,
    config: Config | None = None,
    policy: PolicyLike = None,
    jobs: int = 1,
    progress: bool = True,
    on_result: Callable[[RunResult], None] | None = None,
    bag_out: str | Path | None = None,
    mapper: Callable[[Callable, list], Iterable] | None = None,
    gain: float | None = None,
) -> list[RunResult]:
    """Run every scenario x controller ``runs`` times (seeds ``seed .. seed + runs - 1``).

    Each scenario (a name, a file or a :class:`Scenario`) is loaded once, before anything runs,
    so a bad name fails at once, and every run and figure uses that one object: a generated
    scenario (``random``) is drawn from ``seed``. The policy is loaded once as well. ``jobs > 1``
    spreads the runs over worker processes (``mapper(fn, tasks)``, if given, runs them
    instead: an ordered map such as :func:`rldwa.scale.cluster.ray_map`); results come back in
    the deterministic order scenario, controller, run, each with its :class:`Scenario`.
    ``bag_out``: write each run as a rosbag2 there (:mod:`rldwa.ros2.export`).
    """
    from tqdm import tqdm

    config = config or Config()
    if not 1 <= runs <= MAX_RUNS:  # before the task list is built
        raise RldwaError(f"--runs must lie in [1, {MAX_RUNS}], got {runs}")
    for c in controllers:
        check_controller(c)
    worlds = [s if isinstance(s, Scenario) else load_scenario(s, seed=seed) for s in scenarios]
    for w in worlds:  # loading checked the default radii; the run's may differ
        validate_scenario(w, robot_radius=config.robot.radius,
                          person_radius=config.person.radius)
    pol = load_policy(policy) if "omni-rl" in controllers else None
    tasks = [
        (w, c, seed + k, config, pol, None if bag_out is None else str(bag_out),
         gain)
        for w in worlds
        for c in controllers
        for k in range(runs)
    ]
    results: list[RunResult] = []
    bar = tqdm(total=len(tasks), desc="runs", unit="run", disable=not progress)
    try:
        runs = mapper(_job, tasks) if mapper is not None else _map(_job, tasks, jobs)
        for task, res in zip(tasks, runs, strict=True):
            res = res._replace(scenario=task[0])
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
