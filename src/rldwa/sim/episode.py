"""The one simulation loop: observe, decide, step, until the run ends.

Every closed loop in the package runs through :class:`EpisodeRunner`: the evaluation
(:func:`rldwa.eval.runner.run_episode`), the benchmarks (:mod:`rldwa.bench`), the training
environment's task (:class:`rldwa.rl.env.YawTask`) and, through it, the heading check
(:mod:`rldwa.rl.evaluate_heading`). A *controller* is any callable ``observation -> Command``;
:func:`follower_controller` wraps a :class:`~rldwa.control.follower.PersonFollower`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.sim.simulator import Observation, Simulator
from rldwa.types import Command

Controller = Callable[[Observation], Command]
"""``controller(observation) -> Command``: one control decision per period."""


def follower_controller(follower: PersonFollower) -> Controller:
    """The controller that hands each observation to ``follower`` and sends its command."""

    def control(obs: Observation) -> Command:
        return follower.step(FollowerInput(obs.time, obs.odom, obs.scan, obs.person,
                                           obs.others, obs.local_odom)).command

    return control


class EpisodeRunner:
    """A simulator driven by a controller.

    Parameters
    ----------
    sim : Simulator
        The world.
    controller : callable
        ``observation -> Command``.
    on_reset : callable, optional
        Called at every (re)start of a run (e.g. ``follower.reset``).
    """

    def __init__(self, sim: Simulator, controller: Controller,
                 on_reset: Callable[[], Any] | None = None) -> None:
        self.sim = sim
        self.controller = controller
        self.on_reset = on_reset
        self.obs: Observation | None = None

    def reset(self, **kwargs: Any) -> Observation:
        """Start a run (``kwargs`` go to :meth:`Simulator.reset`)."""
        if self.on_reset is not None:
            self.on_reset()
        self.obs = self.sim.reset(**kwargs)
        return self.obs

    @property
    def done(self) -> bool:
        """The simulator's end of run."""
        return bool(self.sim.done)

    def step(self) -> Observation:
        """One control period: the controller's command for the last observation, executed."""
        if self.obs is None:
            self.reset()
        self.obs = self.sim.step(self.controller(self.obs))  # type: ignore[arg-type]
        return self.obs

    def run(self) -> int:
        """Reset, then step until the run ends. Returns the number of steps."""
        self.reset()
        n = 0
        while not self.sim.done:
            self.step()
            n += 1
        return n

    def run_steps(self, steps: int) -> None:
        """``steps`` control periods, starting a new run whenever one ends (benchmarks)."""
        for _ in range(steps):
            if self.obs is None or self.sim.done:
                self.reset()
            self.step()
