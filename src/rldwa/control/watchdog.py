"""The follower's input watchdog: which sensor data may drive the robot this cycle.

:func:`input_problem` looks at one :class:`~rldwa.control.follower.FollowerInput` and returns why
it cannot be used (an empty string when it can). The follower stops (zero command, mode ``stop``,
that reason) in the same cycle whenever the answer is not empty. Unusable are:

- a time that is not finite;
- odometry that is missing, has a non-finite pose, twist or stamp, is older than
  ``stale_timeout`` or stamped more than ``clock_skew`` ahead of the current time (sensor data
  from the future: a frozen or mis-clocked source must not keep driving the robot);
- a scan that is missing, stale or from the future in the same sense, whose geometry
  (``angle_min``, ``angle_increment``, ``range_min``, ``range_max``) is not finite or not
  consistent, or that carries no information at all (:func:`scan_problem`);
- a person measurement (when one is given) with a non-finite position or stamp, or a stamp more
  than ``clock_skew`` in the future.

Stamps that repeat are not refreshed data: odometry or a scan whose stamp stops advancing becomes
stale ``stale_timeout`` after that stamp; a person measurement that repeats its stamp does not
make the person any younger (:class:`~rldwa.control.target.TargetEstimator` keeps the age of the
first one), so the follower goes on to search after ``detection_timeout``.

Scan ranges follow ROS REP 117: a finite range inside ``[range_min, range_max]`` is a return,
``+inf`` means "nothing within range" (free space, usable: an empty room gives a scan of only
``+inf``), ``-inf`` means "something closer than range_min" (usable, an obstacle), ``NaN`` and
finite values outside the interval are invalid readings. A scan is unusable when none of its
beams is a return or an infinity.
"""

from __future__ import annotations

import math
from typing import Any

from rldwa.types import scan_problem


def _age(now: float, stamp: float, stale: float, skew: float, what: str) -> str:
    if not math.isfinite(stamp):
        return f"{what} stamp is not finite"
    age = now - stamp
    if age > stale:
        return f"{what} is stale ({_fmt(age)} s old, limit {stale:g} s)"
    if -age > skew:
        return f"{what} is stamped {_fmt(-age)} s in the future (clock skew limit {skew:g} s)"
    return ""


def _fmt(x: float) -> str:
    return f"{x:.2f}" if abs(x) < 1e6 else f"{x:.3g}"


def input_problem(inp: Any, stale: float, skew: float) -> str:
    """Why the follower input ``inp`` cannot drive the robot, or ``""`` (see the module doc).

    Parameters
    ----------
    inp : FollowerInput
        ``time``, ``odom``, ``scan``, ``person``.
    stale : float
        Maximum age of odometry and scan, s.
    skew : float
        Maximum amount by which any stamp may lie ahead of ``time``, s.
    """
    try:
        now = float(inp.time)
    except (TypeError, ValueError):
        return "time is not a number"
    if not math.isfinite(now):
        return "time is not finite"
    o = inp.odom
    if o is None:
        return "no odometry"
    if not all(math.isfinite(v) for v in (o.x, o.y, o.theta)):
        return "odometry pose is not finite"
    if not all(math.isfinite(v) for v in (o.vx, o.vy, o.omega)):
        return "odometry twist is not finite"
    why = _age(now, o.stamp, stale, skew, "odometry")
    if why:
        return why
    if inp.scan is None:
        return "no scan"
    why = _age(now, inp.scan.stamp, stale, skew, "scan") or scan_problem(inp.scan)
    if why:
        return why
    p = inp.person
    if p is not None:
        if not (math.isfinite(p.x) and math.isfinite(p.y)):
            return "person position is not finite"
        if not math.isfinite(p.stamp):
            return "person stamp is not finite"
        if p.stamp - now > skew:
            return (f"person is stamped {_fmt(p.stamp - now)} s in the future "
                    f"(clock skew limit {skew:g} s)")
    return ""
