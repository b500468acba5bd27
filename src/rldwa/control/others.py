"""Other people near the robot: positions and velocities for the personal-space critic.

The perception reports, besides the followed person, the other people it located in a frame
(``FollowerInput.others``). :class:`OthersTracker` keeps a short memory of them: each
measurement is associated with the nearest known person within ``GATE`` m (greedy nearest
first), whose velocity becomes an exponentially smoothed finite difference; unmatched
measurements start a new entry (velocity 0); an entry unseen for ``FORGET`` s is dropped. The
robot then keeps ``min_distance`` from them too, on their predicted motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rldwa.types import PersonMeasurement

#: Association radius, m.
GATE = 0.8
#: An entry unseen this long is forgotten, s (as the target's ``predict_horizon``: someone who
#: walked at the robot and left the camera's view beside it is most likely still there). On
#: random-0, run seed 2, a scripted walker seen in a few frames only walks into the robot from
#: the side: 24 contact steps at 1 s, 20 at 3 s (its velocity is under-estimated; tracking people
#: in the LiDAR scan would be needed).
FORGET = 3.0
#: Weight of a new finite-difference velocity, (0, 1].
SMOOTH = 0.3
#: Velocities are clipped to this walking speed, m/s.
MAX_SPEED = 1.5


class OthersTracker:
    """Nearest-neighbour memory of the other people (module docstring)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget everyone."""
        self._x: list[np.ndarray] = []
        self._v: list[np.ndarray] = []
        self._t: list[float] = []

    def update(self, time: float, measurements: Sequence[PersonMeasurement]) -> None:
        """Fuse this step's measurements (non-finite ones are ignored) and forget stale entries."""
        free = list(range(len(self._x)))
        for m in measurements:
            if not (math.isfinite(m.x) and math.isfinite(m.y) and math.isfinite(m.stamp)):
                continue
            z = np.array([m.x, m.y], dtype=float)
            best, best_d = -1, GATE
            for i in free:
                d = float(np.hypot(*(z - self._x[i])))
                if d < best_d:
                    best, best_d = i, d
            if best < 0:
                self._x.append(z)
                self._v.append(np.zeros(2))
                self._t.append(float(m.stamp))
                continue
            free.remove(best)
            dt = float(m.stamp) - self._t[best]
            if dt > 1e-6:
                v = (z - self._x[best]) / dt
                s = float(np.hypot(*v))
                if s > MAX_SPEED:
                    v *= MAX_SPEED / s
                self._v[best] = (1 - SMOOTH) * self._v[best] + SMOOTH * v
            self._x[best], self._t[best] = z, float(m.stamp)
        keep = [i for i, t in enumerate(self._t) if time - t <= FORGET]
        self._x = [self._x[i] for i in keep]
        self._v = [self._v[i] for i in keep]
        self._t = [self._t[i] for i in keep]

    def states(self, time: float, max_age: float = math.inf) -> np.ndarray:
        """``[x, y, vx, vy]`` rows (K, 4) predicted to ``time`` (s), m and m/s, of the entries
        seen within ``max_age`` s."""
        rows = [np.r_[x + v * max(0.0, time - t), v]
                for x, v, t in zip(self._x, self._v, self._t, strict=True)
                if time - t <= max_age]
        return np.array(rows, dtype=float).reshape(-1, 4)


__all__ = ["OthersTracker"]
