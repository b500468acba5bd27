"""Observation of the yaw policy: the paper's three features, optionally with 36 LiDAR sectors.

Two layouts (``kind``), both ``float32``:

``paper``
    ``[d, dtheta, omega_prev]`` (3 values): distance robot -> person ``d`` in m, bounded to
    ``[0, 15]``; bearing error ``dtheta = wrap(atan2(y_p - y_r, x_p - x_r) - theta_r)`` in rad,
    ``[-pi, pi]``; the previous yaw-rate command ``omega_prev`` in rad/s, ``[-1.5, 1.5]``.
``lidar36``
    ``[s_0 ... s_35, d, dtheta, omega_prev]`` (39 values): the 360-degree scan min-pooled into 36
    sectors of 10 degrees (sector ``k`` covers sensor-frame angles
    ``[-pi + k 2pi/36, -pi + (k+1) 2pi/36)``), invalid or out-of-range returns read as
    ``range_max``, then the three paper features. 39 inputs is the only size that reproduces the
    paper's parameter counts (actor 218,114, critic 218,369).

Only NumPy: this module is used at run time by :class:`rldwa.control.heading.SacHeading` and
in training by :class:`rldwa.rl.env.PersonFollowYawEnv`.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np

from rldwa.types import LaserScan

ObsKind = Literal["paper", "lidar36"]
OBS_KINDS: tuple[str, ...] = ("paper", "lidar36")

D_MAX = 15.0
"""Upper bound of the distance feature, m (the paper's bound)."""
OMEGA_MAX = 1.5
"""Yaw-rate bound, rad/s: the action scale and the bound of ``omega_prev``."""
N_SECTORS = 36
"""LiDAR sectors of the ``lidar36`` observation."""

FEATURE_NAMES = ("d", "dtheta", "omega_prev")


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


def obs_spec(kind: str, range_max: float = 12.0, omega_max: float = OMEGA_MAX) -> ObsSpec:
    """Return the :class:`ObsSpec` of ``kind`` (``range_max``: LiDAR range, m, for ``lidar36``).

    Raises
    ------
    ValueError
        Unknown ``kind``.
    """
    low3 = [0.0, -math.pi, -omega_max]
    high3 = [D_MAX, math.pi, omega_max]
    if kind == "paper":
        names, low, high = FEATURE_NAMES, low3, high3
    elif kind == "lidar36":
        names = tuple(f"sector_{k:02d}" for k in range(N_SECTORS)) + FEATURE_NAMES
        low = [0.0] * N_SECTORS + low3
        high = [float(range_max)] * N_SECTORS + high3
    else:
        raise ValueError(f"unknown observation kind {kind!r}; choose from {', '.join(OBS_KINDS)}")
    return ObsSpec(kind, names, np.array(low, np.float32), np.array(high, np.float32))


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

    Returns
    -------
    ndarray of float32, shape (3,) or (39,)
    """
    spec = obs_spec(kind, range_max)
    feats = np.array([d, dtheta, omega_prev], dtype=np.float32)
    if kind == "lidar36":
        if scan is None:
            raise ValueError("the lidar36 observation needs a LaserScan")
        feats = np.concatenate((lidar_sectors(scan), feats))
    return np.clip(feats, spec.low, spec.high)
