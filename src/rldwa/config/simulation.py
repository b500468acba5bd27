"""The simulated world: the walking person and the simulator (step, perception, profile)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rldwa.dataclass_io import _fraction, _nonnegative, _one_of, _positive

__all__ = ["PersonConfig", "SimConfig"]


@dataclass(frozen=True)
class PersonConfig:
    """The followed person.

    Attributes
    ----------
    radius : float
        Disc radius seen by the LiDAR and used for collisions, m.
    speed : float
        Default walking speed along the route, m/s (a scenario may override it).
    sway_amplitude : float
        Lateral sway of the body centre while walking, m (amplitude; 0: none).
    sway_freq_hz : float
        Frequency of that sway, Hz (once per stride).
    speed_jitter : float
        Relative standard deviation of the walking speed around the route's speed (a smooth
        random modulation, correlation time ~2 s; 0: constant speed).
    stop_rate_hz : float
        Rate of short unscripted stops while walking, 1/s (0: none).
    stop_s : float
        Mean length of such a stop (exponential), s.
    behaviour : {"scripted", "yielding"}
        How the followed person moves (:mod:`rldwa.sim.pedestrians`): ``scripted`` walks the
        route and never yields (the worst case); ``yielding`` is the social force model
        (Helbing & Molnar 1995) steering around the robot, the others and the walls.
    others_behaviour : {"avoiding", "scripted", "yielding"}
        How the scenario's other walkers move: ``avoiding``
        (:class:`~rldwa.sim.avoidance.AvoidingWalker`) walks the route and gives way to the
        robot, the person and the others listed before it (velocity obstacles);
        ``scripted`` walks the route through everyone (the model before the eleventh
        session); ``yielding`` is the social force model, as for the person.
    """

    radius: float = 0.25
    speed: float = 0.5
    sway_amplitude: float = 0.0
    sway_freq_hz: float = 0.9
    speed_jitter: float = 0.0
    stop_rate_hz: float = 0.0
    stop_s: float = 1.0
    behaviour: Literal["scripted", "yielding"] = "scripted"
    others_behaviour: Literal["avoiding", "scripted", "yielding"] = "avoiding"

    def __post_init__(self) -> None:
        _positive(self, "radius", "speed", "sway_freq_hz", "stop_s")
        _nonnegative(self, "sway_amplitude", "stop_rate_hz")
        _fraction(self, "speed_jitter")
        _one_of(self, "behaviour", ("scripted", "yielding"))
        _one_of(self, "others_behaviour", ("avoiding", "scripted", "yielding"))


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Attributes
    ----------
    dt : float
        Control period, s (20 Hz).
    perception : {"ideal", "keypoints"}
        How the person's position reaches the follower in simulation: ``ideal`` hands the true
        position plus Gaussian noise while the person is in view; ``keypoints`` projects a
        synthetic 17-joint skeleton and reads a synthetic depth, then runs the real perception
        pipeline (:class:`rldwa.perception.pipeline.PersonLocalizer`: box, SORT, C, depth, map
        frame), as DESIGN.md asks for evaluation. Training the yaw policy uses ground truth
        and runs its simulator with ``ideal`` (cheaper by ~0.5 ms per step).
    ideal_noise : float
        Standard deviation of the position noise of the ``ideal`` perception, m.
    profile : {"ideal", "real"}
        Which sensing and actuation defaults the configuration was built on
        (:mod:`rldwa.profiles`): ``ideal`` (every sensor each step, no latency, exact odometry,
        commands executed at once) or ``real`` (the paper's hardware). Set it in a parameter
        file or with ``--profile``; :func:`load_config` then merges the profile's values under
        the file's own.
    """

    dt: float = 0.05
    perception: Literal["ideal", "keypoints"] = "keypoints"
    ideal_noise: float = 0.03
    profile: Literal["ideal", "real"] = "ideal"

    def __post_init__(self) -> None:
        _positive(self, "dt")
        _nonnegative(self, "ideal_noise")
        _one_of(self, "perception", ("ideal", "keypoints"))
