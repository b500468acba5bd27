"""Squeezing past a bystander: the navigator that a standing bystander beside a doorway holds for
``follow.squeeze_after`` s passes them at ``follow.squeeze_distance``; the followed person's space
never shrinks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rldwa.config import Config
from rldwa.planning.navigator import Navigator
from rldwa.types import LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid

CFG = Config()
TARGET = np.array([6.5, 3.0, 0.0, 0.0])  # the followed person stands 2.5 m past the door


def _doorway(width: float = 1.2) -> OccupancyGrid:
    """An 8 m x 6 m room split at x = 4 by a wall with a doorway of ``width`` centred on y = 3."""
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    lo, hi = 3.0 - width / 2, 3.0 + width / 2
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0)),
                 ((4, 0), (4, lo)), ((4, hi), (4, 6))]:
        g.add_wall(a, b, 0.1)
    return g


def _scan(grid: OccupancyGrid, x: float, y: float, th: float, body: np.ndarray,
          t: float) -> LaserScan:
    """360 beams of the map and of the bystander's body (a disc of ``person.radius``)."""
    ang = -math.pi + 2 * math.pi / 360 * np.arange(360) + th
    r = np.asarray(grid.cast_rays(x, y, ang, 12.0), dtype=float)
    dx, dy = body[0] - x, body[1] - y
    b = dx * np.cos(ang) + dy * np.sin(ang)
    h2 = b * b - (dx * dx + dy * dy - CFG.person.radius ** 2)
    hit = (h2 >= 0) & (b > 0)
    r = np.minimum(r, np.where(hit, b - np.sqrt(np.maximum(h2, 0.0)), np.inf))
    return LaserScan(r, -math.pi, 2 * math.pi / 360, 0.15, 12.0, t)


def _follow(bystander: tuple[float, float], squeeze_after: float, target_rows: int | None,
            steps: int = 500) -> tuple[float, float, float]:
    """Drive the navigator from (2, 3) toward :data:`TARGET` for ``steps`` periods of 0.05 s
    (first-order lag 0.1 s and the acceleration limit). Returns the final x, the closest centre
    distance to the bystander and the least wall clearance, m."""
    cfg = replace(CFG, follow=replace(CFG.follow, squeeze_after=squeeze_after))
    grid = _doorway()
    nav = Navigator(grid, cfg, "omni")
    by = np.array([*bystander, 0.0, 0.0])
    x, y, th, v, dt = 2.0, 3.0, 0.0, np.zeros(3), 0.05
    lim = nav.retreat_limits
    acc = np.array([lim.acc_lin, lim.acc_lin, lim.acc_ang]) * dt
    closest = wall = math.inf
    for k in range(steps):
        t = k * dt
        closest = min(closest, math.hypot(x - by[0], y - by[1]))
        wall = min(wall, float(grid.clearance(np.array([[x, y]]))[0]))
        out = nav.compute(t, Odometry(x, y, th, *v, stamp=t), _scan(grid, x, y, th, by, t),
                          TARGET[:2], omega=0.0, person=np.vstack((TARGET, by)),
                          target_rows=target_rows)
        u = np.array([out.command.vx, out.command.vy, 0.0])
        u = v + (u - v) * (1.0 - math.exp(-dt / 0.1))
        v = v + np.clip(u - v, -acc, acc)
        x += (v[0] * math.cos(th) - v[1] * math.sin(th)) * dt
        y += (v[0] * math.sin(th) + v[1] * math.cos(th)) * dt
    return x, closest, wall


@pytest.mark.parametrize("bystander", [(4.45, 2.5), (3.6, 2.5)])
def test_a_standing_bystander_is_planned_round_when_the_doorway_leaves_room(bystander) -> None:
    """The 1.2 m doorway leaves room to pass 0.8 m from someone standing 0.1 m inside its edge:
    the global plan goes round them (``Navigator._standing_keep_out``) and the robot passes at
    once, never squeezing (before the sixteenth session it waited 3 s, then passed at 0.6 m)."""
    m = CFG.follow.min_distance
    x, closest, wall = _follow(bystander, 1e6, target_rows=1)
    assert x > 5.0
    assert closest >= m - 0.02
    assert wall >= CFG.robot.radius


@pytest.mark.parametrize("bystander", [(4.45, 2.7), (3.6, 2.7)])
def test_a_bystander_beside_the_doorway_is_squeezed_past_after_waiting(bystander) -> None:
    m, squeeze = CFG.follow.min_distance, CFG.follow.squeeze_distance
    # never squeezing: held at the bystander's personal space, short of (or in) the doorway
    x, closest, _ = _follow(bystander, 1e6, target_rows=1)
    assert x < 4.0 and closest == pytest.approx(m, abs=0.02)
    # after squeeze_after s it goes through at the squeeze distance, off the walls, and arrives
    x, closest, wall = _follow(bystander, CFG.follow.squeeze_after, target_rows=1)
    assert x > 5.0
    assert squeeze - 0.03 <= closest < m - 0.1
    assert wall >= CFG.robot.radius


def test_the_followed_persons_space_never_shrinks() -> None:
    # both rows are the followed person's (target_rows=None): held, as without squeezing
    x, closest, _ = _follow((4.45, 2.5), CFG.follow.squeeze_after, target_rows=None, steps=300)
    assert x < 4.0 and closest == pytest.approx(CFG.follow.min_distance, abs=0.02)


@pytest.mark.parametrize(("speed", "away", "squeezes"), [
    (0.07, 0.4, True),    # creeping beside a bystander while the person walks away (random-146)
    (0.5, 0.0, False),    # following at the person's pace past a bystander: not held
    (0.0, 0.0, True),     # standing (the displacement test)
])
def test_held_is_standing_or_losing_ground(speed: float, away: float, squeezes: bool) -> None:
    nav = Navigator(_doorway(), CFG, "omni")
    fired = math.inf
    for k in range(121):  # 6 s at 20 Hz, a bystander near all along
        t = 0.05 * k
        nav._bystander_near = True
        nav._patience(t, np.array([2.0 + speed * t, 3.0]), 2.0 + away * t)
        if nav._squeeze and not math.isfinite(fired):
            fired = t
    assert math.isfinite(fired) == squeezes
    if squeezes:
        assert CFG.follow.squeeze_after <= fired <= CFG.follow.squeeze_after + 0.6
