"""Observation of the yaw policy: the paper's three features, optionally with more.

Six layouts (``kind``), all ``float32``:

``paper``
    ``[d, dtheta, omega_prev]`` (3 values): distance robot -> person ``d`` in m, bounded to
    ``[0, 15]``; bearing error ``dtheta = wrap(atan2(y_p - y_r, x_p - x_r) - theta_r)`` in rad,
    ``[-pi, pi]``; the previous yaw-rate command ``omega_prev`` in rad/s, within the yaw-rate
    limit (``RobotConfig.max_omega``, 1.5, unless given: a policy uses its action scale).
``lidar36``
    ``[s_0 ... s_35, d, dtheta, omega_prev]`` (39 values): the 360-degree scan min-pooled into 36
    sectors of 10 degrees (sector ``k`` covers sensor-frame angles
    ``[-pi + k 2pi/36, -pi + (k+1) 2pi/36)``), invalid or out-of-range returns read as
    ``range_max``, then the three paper features. 39 inputs is the only size that reproduces the
    paper's parameter counts (actor 218,114, critic 218,369).
``delay``
    ``[d, dtheta, omega_prev, omega_-2 ... omega_-6, los_rate, age]`` (10 values): the paper's
    three, the five yaw-rate commands before ``omega_prev`` (rad/s, ``[-1.5, 1.5]``; together
    0.3 s of commands at 20 Hz, longer than the worst latency trained for), the rate of the line
    of sight to the person estimate in the map frame (rad/s, ``[-3, 3]``,
    :func:`rldwa.control.target.los_rate`) and the age of the newest measurement (s, now minus
    its capture stamp, ``[0, 3]``). With a perception latency the bearing the policy sees can
    lag the truth by what the robot turned since the capture (placed with the latest pose);
    the recent commands and the age make that observable (the delayed task is not Markov in the
    paper's three alone); the line-of-sight rate gives the person's motion the estimate knows.
``latency``
    ``[d, dtheta, omega_prev, omega_odom, placement_yaw, age]`` (6 values): the paper's three,
    the yaw rate the odometry measures (rad/s, ``[-1.5, 1.5]``: the executed rate behind a
    lagging base, the state of a first-order actuator), the rotation the placement of the
    newest measurement did not account for (rad, ``[-1, 1]``,
    :attr:`rldwa.control.target.PersonTracker.placement_yaw`: the robot's own rotation between
    the capture stamp and the pose it was placed with; 0 with ``perception.sync: capture``)
    and the measurement age (s, ``[0, 0.4]``, :data:`LATENCY_AGE_MAX`). With the latest-pose
    placement the bearing seen is off by about ``placement_yaw`` (the robot turned while the
    frame travelled), which is exactly what makes the delayed task non-Markov in the paper's
    three; with this feature the one policy serves both placements (it is 0 when the placement
    is right).
``latency_rate``
    ``[d, dtheta, omega_prev, omega_odom, placement_yaw, age, los_rate]`` (7 values): ``latency``
    and the line-of-sight rate of the person estimate in the map frame (rad/s, ``[-3, 3]``,
    :func:`rldwa.control.target.los_rate`; on ground truth the true one). The bearing error
    changes at ``los_rate - omega``: without it a policy can only track a moving person with a
    high gain (a proportional law's steady-state error is ``rate / K``); with it, it can feed
    the person's angular motion forward.
``latency_ff``
    ``[d, dtheta, omega_prev, omega_odom, placement_yaw, age, ff_rate]`` (7 values): ``latency``
    and the line-of-sight rate a residual policy feeds forward (rad/s, ``[-3, 3]``,
    :func:`rldwa.control.target.feedforward_rate`: the estimate's whole rate when its
    placement was at the capture stamp, the robot's own part otherwise). A residual policy
    (``inference.feedforward``) adds ``k ff_rate`` to its output; seeing the rate it knows the
    command it is adding to, so it can hold the total command smooth (``omega_prev`` is the
    total, the feedforward included).

:class:`ObservationBuilder` keeps the command history of one run (``reset()`` at its start;
each call receives ``omega_prev``, the command just executed, and remembers it), so the
training environment and :class:`rldwa.control.heading.SacHeading` build the same vector.

Only NumPy: this module is used at run time by :class:`rldwa.control.heading.SacHeading` and
in training by :class:`rldwa.rl.env.PersonFollowYawEnv`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from rldwa.config import RobotConfig
from rldwa.types import LaserScan

ObsKind = Literal["paper", "lidar36", "delay", "latency", "latency_rate", "latency_ff"]
OBS_KINDS: tuple[str, ...] = ("paper", "lidar36", "delay", "latency", "latency_rate",
                              "latency_ff")

D_MAX = 15.0
"""Upper bound of the distance feature, m (the paper's bound)."""
N_SECTORS = 36
"""LiDAR sectors of the ``lidar36`` observation."""

FEATURE_NAMES = ("d", "dtheta", "omega_prev")
HISTORY = 5
"""Commands before ``omega_prev`` in the ``delay`` observation."""
LOS_RATE_MAX = 3.0
"""Bound of the line-of-sight rate feature, rad/s."""
AGE_MAX = 3.0
"""Bound of the measurement-age feature, s."""
PLACEMENT_YAW_MAX = 1.0
"""Bound of the placement-yaw feature, rad (1.5 rad/s for 0.25 s is 0.375 rad)."""
LATENCY_AGE_MAX = 0.4
"""Bound of the ``latency`` observation's age feature, s: the trained ranges (latency up to
0.25 s, frames at 10 Hz, short miss bursts) give ages below it, and the shipped policy, trained
with the bound 3 s, turns right whatever the bearing for ages beyond ~0.6 s (measured on a grid,
d = 2 m) -- an estimate older than this is shown as this old."""


#: The kinds built from the ``latency`` features (and one more for the last two).
_LATENCY_KINDS = ("latency", "latency_rate", "latency_ff")


class ObsSpec(NamedTuple):
    """Layout and bounds of one observation kind.

    Attributes
    ----------
    kind : str
        ``paper`` or ``lidar36``.
    names : tuple of str
        One name per entry (``sector_00`` ... then ``d``, ``dtheta``, ``omega_prev``).
    low, high : ndarray of float32, shape (n,)
        Bounds (m, rad, rad/s).
    """

    kind: str
    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray

    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.names)


def obs_spec(kind: str, range_max: float = 12.0, omega_max: float | None = None) -> ObsSpec:
    """Return the :class:`ObsSpec` of ``kind`` (``range_max``: LiDAR range, m, for ``lidar36``;
    ``omega_max``: bound of ``omega_prev``, rad/s, default ``RobotConfig.max_omega``).

    Raises
    ------
    ValueError
        Unknown ``kind``.
    """
    if omega_max is None:
        omega_max = RobotConfig().max_omega
    low3 = [0.0, -math.pi, -omega_max]
    high3 = [D_MAX, math.pi, omega_max]
    if kind == "paper":
        names, low, high = FEATURE_NAMES, low3, high3
    elif kind == "lidar36":
        names = tuple(f"sector_{k:02d}" for k in range(N_SECTORS)) + FEATURE_NAMES
        low = [0.0] * N_SECTORS + low3
        high = [float(range_max)] * N_SECTORS + high3
    elif kind == "delay":
        names = (FEATURE_NAMES + tuple(f"omega_{k + 2}" for k in range(HISTORY))
                 + ("los_rate", "age"))
        low = low3 + [-omega_max] * HISTORY + [-LOS_RATE_MAX, 0.0]
        high = high3 + [omega_max] * HISTORY + [LOS_RATE_MAX, AGE_MAX]
    elif kind in _LATENCY_KINDS:
        names = (*FEATURE_NAMES, "omega_odom", "placement_yaw", "age")
        low = [*low3, -omega_max, -PLACEMENT_YAW_MAX, 0.0]
        high = [*high3, omega_max, PLACEMENT_YAW_MAX, LATENCY_AGE_MAX]
        if kind == "latency_rate":
            names, low, high = (*names, "los_rate"), [*low, -LOS_RATE_MAX], [*high, LOS_RATE_MAX]
        elif kind == "latency_ff":
            names, low, high = (*names, "ff_rate"), [*low, -LOS_RATE_MAX], [*high, LOS_RATE_MAX]
    else:
        raise ValueError(f"unknown observation kind {kind!r}; choose from {', '.join(OBS_KINDS)}")
    return ObsSpec(kind, names, np.array(low, np.float32), np.array(high, np.float32))


#: Entries that change sign in the mirror image of a situation (the reflection y -> -y of the
#: robot frame): bearings, yaw rates and rotations. Distances, ranges and ages do not.
SIGNED_FEATURES = frozenset({"dtheta", "omega_prev", "omega_odom", "placement_yaw", "los_rate",
                             "ff_rate", *(f"omega_{k + 2}" for k in range(HISTORY))})


@functools.cache
def _signed_entries(kind: str) -> tuple[int, ...]:
    """Indices of the :data:`SIGNED_FEATURES` in the layout of ``kind`` (once per kind)."""
    return tuple(i for i, name in enumerate(obs_spec(kind).names) if name in SIGNED_FEATURES)


@functools.cache
def _mirror_signs(kind: str) -> np.ndarray:
    """float32 (n,): -1 on the :data:`SIGNED_FEATURES` of ``kind``, +1 elsewhere (read-only)."""
    signs = np.ones(obs_spec(kind).size, dtype=np.float32)
    signs[list(_signed_entries(kind))] = -1.0
    signs.setflags(write=False)
    return signs


def mirror_observation(kind: str, obs: np.ndarray) -> np.ndarray:
    """The observation of the mirror image of the situation (reflection ``y -> -y``).

    Mirroring the world left-right negates every bearing, yaw rate and rotation
    (:data:`SIGNED_FEATURES`) and, for ``lidar36``, reverses the sectors (sector ``k``, angles
    ``[-pi + k D, -pi + (k+1) D)``, becomes sector ``n - 1 - k``). The yaw task is symmetric
    under this reflection (robot, person model, noise and reward are), so the mirrored
    situation calls for the opposite yaw rate: an ideal policy is odd, ``pi(M o) = -pi(o)``.

    Parameters
    ----------
    kind : str
        Observation kind.
    obs : ndarray, shape (..., n)
        Observations of ``kind``.

    Returns
    -------
    ndarray of float32, shape (..., n)
    """
    x = np.array(obs, dtype=np.float32)  # a copy
    signs = _mirror_signs(kind)
    if x.ndim and x.shape[-1] == signs.size:
        x *= signs  # x * -1.0 on the signed entries, x * 1.0 (itself) on the others
    else:
        x[..., list(_signed_entries(kind))] *= -1.0
    if kind == "lidar36":
        x[..., :N_SECTORS] = x[..., N_SECTORS - 1::-1]
    return x


def lidar_sectors(scan: LaserScan, n: int = N_SECTORS) -> np.ndarray:
    """Min-pool a scan into ``n`` equal angular sectors over the full turn.

    Parameters
    ----------
    scan : LaserScan
        Beams in the sensor frame. Readings below ``range_min`` (``-inf`` in REP 117: an object
        too close to measure) count as ``range_min``; no return (``+inf``, NaN, beyond
        ``range_max``) counts as ``range_max``.
    n : int
        Number of sectors; sector ``k`` covers ``[-pi + k 2pi/n, -pi + (k+1) 2pi/n)``.

    Returns
    -------
    ndarray of float32, shape (n,)
        Smallest range per sector, m, in ``[0, range_max]`` (``range_max`` for an empty sector).
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        too_close = r < scan.range_min  # REP 117: -inf (or a short reading) = something very close
    r = np.where(scan.valid_mask(), r, np.where(too_close, scan.range_min, scan.range_max))
    m = len(r)
    full_turn = abs(m * scan.angle_increment - 2.0 * math.pi) < 1e-6
    from_minus_pi = abs(scan.angle_min + math.pi) < 1e-6 and scan.angle_increment > 0
    if m % n == 0 and full_turn and from_minus_pi:
        # Regular case (360 beams from -pi): each sector is a contiguous block of m / n beams.
        return r.reshape(n, m // n).min(axis=1).astype(np.float32)
    ang = (np.asarray(scan.angles) + math.pi) % (2.0 * math.pi)
    ids = np.minimum((ang // (2.0 * math.pi / n)).astype(np.intp), n - 1)
    out = np.full(n, scan.range_max, dtype=np.float64)
    np.minimum.at(out, ids, r)
    return out.astype(np.float32)


def build_observation(
    kind: str,
    d: float,
    dtheta: float,
    omega_prev: float,
    scan: LaserScan | None = None,
    range_max: float = 12.0,
    omega_max: float | None = None,
) -> np.ndarray:
    """Assemble one observation of ``kind``, clipped to its bounds.

    Parameters
    ----------
    kind : str
        ``paper`` or ``lidar36``.
    d : float
        Robot -> person distance, m.
    dtheta : float
        Bearing error of the person, rad (wrapped to [-pi, pi)).
    omega_prev : float
        Previous yaw-rate command, rad/s.
    scan : LaserScan, optional
        Required for ``lidar36``.
    range_max : float
        Upper bound of the sectors, m (``LidarConfig.range_max``).
    omega_max : float, optional
        Bound of ``omega_prev``, rad/s (default ``RobotConfig.max_omega``).

    Returns
    -------
    ndarray of float32, shape (3,) or (39,)
    """
    spec = obs_spec(kind, range_max, omega_max)
    feats = np.array([d, dtheta, omega_prev], dtype=np.float32)
    if kind in ("delay", *_LATENCY_KINDS):
        raise ValueError(f"the {kind} observation needs more inputs: use ObservationBuilder")
    if kind == "lidar36":
        if scan is None:
            raise ValueError("the lidar36 observation needs a LaserScan")
        feats = np.concatenate((lidar_sectors(scan), feats))
    return np.clip(feats, spec.low, spec.high)


_BIG = float(np.finfo(np.float64).max)


def _clipped_features(vals: Sequence[float], low: Sequence[float],
                      high: Sequence[float]) -> np.ndarray:
    """``np.clip(np.nan_to_num(np.array(vals, float64)), low, high).astype(float32)`` in scalars
    (a few features: NumPy's per-call cost is most of it). NaN -> 0, +-inf -> +-float64 max, then
    ``np.clip``'s rule ``x if x > low else low``, ``x if x < high else high`` (signed zeros as
    NumPy's; :func:`clipped_features_reference` is the array form, tests compare the bits)."""
    out = []
    for v, lo, hi in zip(vals, low, high, strict=True):
        x = float(v)
        if x != x:
            x = 0.0
        elif x == math.inf:
            x = _BIG
        elif x == -math.inf:
            x = -_BIG
        x = x if x > lo else lo
        out.append(x if x < hi else hi)
    return np.array(out, dtype=np.float32)


def clipped_features_reference(vals: Sequence[float], low: np.ndarray,
                               high: np.ndarray) -> np.ndarray:
    """The NumPy form of :func:`_clipped_features` (the ``latency`` observation)."""
    feats = np.nan_to_num(np.array(vals, dtype=np.float64))
    return np.clip(feats, low, high).astype(np.float32)


class ObservationBuilder:
    """Builds one run's observations of ``kind``, keeping the command history it needs.

    Parameters
    ----------
    kind : str
        One of :data:`OBS_KINDS`.
    range_max : float
        LiDAR range for ``lidar36``, m.
    omega_max : float, optional
        Bound of the command features, rad/s (default ``RobotConfig.max_omega``).
    """

    def __init__(self, kind: str, range_max: float = 12.0,
                 omega_max: float | None = None) -> None:
        self.spec = obs_spec(kind, range_max, omega_max)
        self.kind = kind
        self.range_max = float(range_max)
        self.omega_max = omega_max
        self._hist = np.zeros(HISTORY + 1)  # [omega_prev, omega_-2, ...]
        self._started = False
        self._low = tuple(float(v) for v in self.spec.low)
        self._high = tuple(float(v) for v in self.spec.high)

    def reset(self) -> None:
        """Start a run: the robot was at rest (every past command 0)."""
        self._hist[:] = 0.0
        self._started = False

    def __call__(self, d: float, dtheta: float, omega_prev: float,
                 scan: LaserScan | None = None, los_rate: float = 0.0,
                 age: float = 0.0, omega_odom: float = 0.0,
                 placement_yaw: float = 0.0, ff_rate: float = 0.0) -> np.ndarray:
        """The observation for this step (``omega_prev``: the command executed last, rad/s;
        ``omega_odom``: the measured yaw rate, rad/s; ``placement_yaw``, rad, ``age``, s, and
        ``ff_rate``, rad/s: see the module docstring)."""
        if self.kind in _LATENCY_KINDS:
            vals = [d, dtheta, omega_prev, omega_odom, placement_yaw, age]
            if self.kind == "latency_rate":
                vals.append(los_rate)
            elif self.kind == "latency_ff":
                vals.append(ff_rate)
            return _clipped_features(vals, self._low, self._high)
        if self.kind != "delay":
            return build_observation(self.kind, d, dtheta, omega_prev, scan, self.range_max,
                                     self.omega_max)
        if self._started:
            self._hist[1:] = self._hist[:-1].copy()
        self._started = True
        self._hist[0] = omega_prev
        feats = np.concatenate(([d, dtheta], self._hist, [los_rate, age])).astype(np.float32)
        return np.clip(feats, self.spec.low, self.spec.high)
