"""Heading controllers: the yaw rate omega that keeps the person in the camera's view.

Every controller follows the :class:`HeadingController` protocol: ``reset()`` at the start of a
run, then ``controller(HeadingInput(d, dtheta, omega_prev, scan)) -> omega`` (rad/s) each control
step. ``omega_prev`` may be left ``None``: the controller then uses its own previous output.

- :class:`SacHeading`: the trained SAC policy (:class:`rldwa.control.policy.NumpyPolicy`) on the
  ``paper`` observation ``[d, dtheta, omega_prev]``, on ``lidar36`` (36 LiDAR sectors + those 3)
  on ``delay`` (those 3, five earlier commands, the line-of-sight rate and the age) or on
  ``latency`` (those 3, the odometry yaw rate, the placement yaw and the age).
  A card with ``inference.feedforward`` makes it a residual policy on the line-of-sight rate,
  ``omega = clip(k ff_rate + pi(o), +-1.5)``.
- :class:`ProportionalHeading`: the authors' heuristic ``omega = clip(1.3 dtheta, +-1.5)``
  (optionally with the same feedforward).
- :class:`ZeroHeading`: ``omega = 0`` (the robot keeps its heading).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from rldwa.config import RobotConfig
from rldwa.control.observation import ObservationBuilder, mirror_observation
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.types import LaserScan


class HeadingInput(NamedTuple):
    """What a heading controller sees at one control step.

    Attributes
    ----------
    d : float
        Robot -> person distance, m.
    dtheta : float
        Bearing error ``wrap(atan2(y_p - y_r, x_p - x_r) - theta_r)``, rad (positive: person left).
    omega_prev : float or None
        Previous yaw-rate command, rad/s (``None``: the controller's own last output).
    scan : LaserScan or None
        The current scan (needed by a ``lidar36`` policy only).
    los_rate : float
        Rate of the line of sight robot -> person in the map frame, rad/s
        (:func:`rldwa.control.target.los_rate`; used by a ``delay`` policy only).
    age : float
        Age of the newest person measurement (now minus its capture stamp), s (``delay`` and
        ``latency`` only).
    omega_odom : float
        Yaw rate measured by the odometry, rad/s (``latency`` only).
    placement_yaw : float
        Rotation the placement of the newest measurement did not account for, rad
        (:attr:`rldwa.control.target.PersonTracker.placement_yaw`; ``latency`` only).
    ff_rate : float
        Line-of-sight rate to feed forward, rad/s (:func:`rldwa.control.target.
        feedforward_rate`: the whole rate when the placement was time-correct, the robot's
        own part otherwise); used by a controller with a feedforward gain only.
    """

    d: float
    dtheta: float
    omega_prev: float | None = None
    scan: LaserScan | None = None
    los_rate: float = 0.0
    age: float = 0.0
    omega_odom: float = 0.0
    placement_yaw: float = 0.0
    ff_rate: float = 0.0


@runtime_checkable
class HeadingController(Protocol):
    """A yaw-rate law: ``reset()`` once per run, then ``__call__(inp) -> omega`` (rad/s)."""

    def reset(self) -> None: ...

    def __call__(self, inp: HeadingInput) -> float: ...


class _Stateful:
    """Remembers the last output, used when ``inp.omega_prev`` is ``None``."""

    def __init__(self) -> None:
        self.last_omega = 0.0

    def reset(self) -> None:
        """Forget the previous command (the robot starts at rest)."""
        self.last_omega = 0.0

    def _prev(self, inp: HeadingInput) -> float:
        return self.last_omega if inp.omega_prev is None else float(inp.omega_prev)


class ProportionalHeading(_Stateful):
    """The authors' heuristic: ``omega = clip(gain * dtheta, -max_omega, max_omega)``.

    Parameters
    ----------
    gain : float
        Proportional gain, 1/s.
    max_omega : float, optional
        Saturation, rad/s (default ``RobotConfig.max_omega``, 1.5).
    feedforward : float, optional
        Gain of the line-of-sight rate ``inp.ff_rate`` added before the saturation,
        ``omega = clip(gain dtheta + feedforward ff_rate)`` (default 0: the heuristic).
    """

    def __init__(self, gain: float = 1.3, max_omega: float | None = None,
                 feedforward: float = 0.0) -> None:
        super().__init__()
        self.gain = float(gain)
        self.max_omega = float(RobotConfig().max_omega if max_omega is None else max_omega)
        self.feedforward = float(feedforward)

    def __call__(self, inp: HeadingInput) -> float:
        u = self.gain * float(inp.dtheta)
        if self.feedforward:
            omega = with_feedforward(u, self.feedforward, inp.ff_rate, self.max_omega)
        else:
            omega = min(self.max_omega, max(-self.max_omega, u))
        self.last_omega = omega
        return omega


def with_feedforward(omega: float, gain: float, rate: float, max_omega: float) -> float:
    """``clip(omega + gain rate, +-max_omega)`` (a non-finite rate adds nothing): the residual
    law of :class:`SacHeading` with a card feedforward, and of the training environment
    (:class:`rldwa.rl.env.PersonFollowYawEnv` ``feedforward``)."""
    ff = gain * float(rate)
    u = omega + ff if math.isfinite(ff) else omega
    return min(max_omega, max(-max_omega, u))


class ZeroHeading(_Stateful):
    """``omega = 0``: the baseline that never turns."""

    def __call__(self, inp: HeadingInput) -> float:
        return 0.0


class SacHeading(_Stateful):
    """The trained SAC yaw policy.

    Parameters
    ----------
    policy : NumpyPolicy
        Loaded policy; its card's ``obs.kind`` selects the observation.
    range_max : float
        LiDAR range used to clip the ``lidar36`` sectors, m (default: the card's bound).
    mirror : bool, optional
        Make the policy odd under the left-right reflection of the task,
        ``omega = (pi(o) - pi(M o)) / 2`` with ``M`` :func:`~rldwa.control.observation.
        mirror_observation` (default: the card's ``inference.mirror``, else False). The yaw task
        is mirror-symmetric, so its ideal policy is odd; a trained actor is only approximately
        so, most where training rarely went (at rest with the person far to one side a
        network can turn the wrong way), and the projection removes that asymmetry at the cost
        of a second forward pass in the same batch.
    feedforward : float, optional
        Gain ``k`` of the residual policy ``omega = clip(k ff_rate + pi(o), +-scale)`` with
        ``ff_rate`` the :class:`HeadingInput`'s (:func:`rldwa.control.target.
        feedforward_rate`); default the card's ``inference.feedforward.gain``, else 0 (the
        actor alone, as before). The rate is odd under the reflection, so it is added outside
        the mirrored average and the whole law stays odd.
    """

    def __init__(self, policy: NumpyPolicy, range_max: float | None = None,
                 mirror: bool | None = None, feedforward: float | None = None) -> None:
        super().__init__()
        self.policy = policy
        inference = policy.card.get("inference") or {}
        if mirror is None:
            mirror = bool(inference.get("mirror", False))
        self.mirror = bool(mirror)
        if feedforward is None:
            feedforward = card_feedforward_gain(policy.card)
        self.feedforward = float(feedforward)
        obs = policy.card.get("obs", {})
        self.kind = str(obs.get("kind", "paper"))
        high = obs.get("high")
        if range_max is None:
            range_max = float(high[0]) if self.kind == "lidar36" and high else 12.0
        self.range_max = float(range_max)
        self.builder = ObservationBuilder(self.kind, self.range_max, self.policy.action_scale)

    def reset(self) -> None:
        """Forget the previous commands (the robot starts at rest)."""
        super().reset()
        self.builder.reset()

    @classmethod
    def load(cls, path: str | Path | None = None) -> SacHeading:
        """Load a policy file (default: the shipped :func:`default_policy_path`)."""
        return cls(NumpyPolicy.load(path or default_policy_path()))

    def observation(self, inp: HeadingInput):
        """The policy input (float32 array) for ``inp`` (a ``delay`` policy remembers it)."""
        return self.builder(inp.d, inp.dtheta, self._prev(inp), inp.scan, inp.los_rate,
                            inp.age, inp.omega_odom, inp.placement_yaw, inp.ff_rate)

    def __call__(self, inp: HeadingInput) -> float:
        o = self.observation(inp)
        if self.mirror:
            w = self.policy.act(np.stack((o, mirror_observation(self.kind, o))))
            omega = 0.5 * float(w[0] - w[1])
        else:
            omega = float(self.policy.act(o))  # within +-action_scale (tanh)
        omega = omega if math.isfinite(omega) else 0.0
        if self.feedforward:
            omega = with_feedforward(omega, self.feedforward, inp.ff_rate,
                                     self.policy.action_scale)
        self.last_omega = omega
        return omega


def card_feedforward_gain(card: Mapping[str, Any]) -> float:
    """The feedforward gain of a policy card (``inference.feedforward.gain``; 0 without)."""
    ff = (card.get("inference") or {}).get("feedforward") or {}
    return float(ff.get("gain", 0.0))
