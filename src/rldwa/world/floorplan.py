"""Procedural floor plans: a rectangular flat split into rooms with doors, then furnished.

Steps 1-3 of :mod:`rldwa.world.apartment`: :func:`draw_layout` draws a :class:`Layout` from a
:class:`numpy.random.Generator` only (same generator state, same plan) and :func:`rasterise`
turns it into an :class:`~rldwa.world.grid.OccupancyGrid`. Lengths in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rldwa.world.grid import OccupancyGrid

OUTER_WALL = 0.12
"""Outer wall thickness, m."""
INNER_WALL = 0.10
"""Interior wall thickness, m."""
DOOR_WIDTH = (1.0, 1.25)
"""Range of door gap widths, m."""
MIN_ROOM = 2.4
"""Smallest room side a split may create, m."""
DOOR_KEEPOUT = 1.0
"""Furniture keeps this far from every door centre, m."""


@dataclass(frozen=True)
class Room:
    """An axis-aligned room between wall centre lines, m."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)


@dataclass(frozen=True)
class Door:
    """A gap of ``width`` m centred on ``(x, y)`` in a wall; ``vertical`` walls run along y."""

    x: float
    y: float
    width: float
    vertical: bool


@dataclass(frozen=True)
class Layout:
    """The drawn floor plan before rasterisation."""

    size: tuple[float, float]
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    walls: tuple[tuple[tuple[float, float], tuple[float, float], float], ...]
    rects: tuple[tuple[float, float, float, float], ...]
    circles: tuple[tuple[float, float, float], ...]


# ---------------------------------------------------------------------- floor plan
def _split_rooms(
    rng: np.random.Generator, size: tuple[float, float], n_rooms: int
) -> tuple[list[Room], list[Door], list[tuple]]:
    w, h = size
    c = 0.5 * OUTER_WALL
    rooms = [Room(c, c, w - c, h - c)]
    doors: list[Door] = []
    walls: list[tuple] = []
    for _ in range(n_rooms - 1):
        order = sorted(range(len(rooms)), key=lambda i: -rooms[i].area)
        for idx in order:
            room = rooms[idx]
            rw, rh = room.x1 - room.x0, room.y1 - room.y0
            vertical = rw >= rh if abs(rw - rh) > 1.0 else bool(rng.random() < 0.5)
            span = rw if vertical else rh
            if span < 2 * MIN_ROOM:
                vertical = not vertical
                span = rw if vertical else rh
                if span < 2 * MIN_ROOM:
                    continue
            placed = False
            for _try in range(8):
                lo = (room.x0 if vertical else room.y0) + MIN_ROOM
                hi = (room.x1 if vertical else room.y1) - MIN_ROOM
                s = float(rng.uniform(lo, hi))
                ends = [(s, room.y0), (s, room.y1)] if vertical else [(room.x0, s), (room.x1, s)]
                if any(math.hypot(ex - d.x, ey - d.y) < 0.5 * d.width + 0.4
                       for ex, ey in ends for d in doors):
                    continue  # the new wall would end inside a doorway
                placed = True
                break
            if not placed:
                continue
            # one door in the new wall, away from its ends
            width = float(rng.uniform(*DOOR_WIDTH))
            a, b = (room.y0, room.y1) if vertical else (room.x0, room.x1)
            margin = 0.3 + 0.5 * width
            centre = float(rng.uniform(a + margin, b - margin))
            half = 0.5 * INNER_WALL
            d0, d1 = centre - 0.5 * width - half, centre + 0.5 * width + half
            if vertical:
                walls.append(((s, a), (s, d0), INNER_WALL))
                walls.append(((s, d1), (s, b), INNER_WALL))
                doors.append(Door(s, centre, width, True))
                rooms[idx:idx + 1] = [Room(room.x0, room.y0, s, room.y1),
                                      Room(s, room.y0, room.x1, room.y1)]
            else:
                walls.append(((a, s), (d0, s), INNER_WALL))
                walls.append(((d1, s), (b, s), INNER_WALL))
                doors.append(Door(centre, s, width, False))
                rooms[idx:idx + 1] = [Room(room.x0, room.y0, room.x1, s),
                                      Room(room.x0, s, room.x1, room.y1)]
            break
    return rooms, doors, walls


def _rect_point_distance(r: tuple[float, float, float, float], x: float, y: float) -> float:
    dx = max(r[0] - x, 0.0, x - r[2])
    dy = max(r[1] - y, 0.0, y - r[3])
    return math.hypot(dx, dy)


def _furnish(
    rng: np.random.Generator, rooms: list[Room], doors: list[Door]
) -> tuple[list[tuple], list[tuple]]:
    rects: list[tuple] = []
    circles: list[tuple] = []
    for room in rooms:
        # inner faces of the walls bounding this room (walls are at most OUTER_WALL thick)
        fx0, fy0 = room.x0 + 0.5 * OUTER_WALL, room.y0 + 0.5 * OUTER_WALL
        fx1, fy1 = room.x1 - 0.5 * OUTER_WALL, room.y1 - 0.5 * OUTER_WALL
        for _piece in range(int(rng.integers(1, 4))):
            for _try in range(6):
                if rng.random() < 0.6:  # a rectangle flush against one wall
                    length = float(rng.uniform(0.6, 1.9))
                    depth = float(rng.uniform(0.4, 0.9))
                    side = int(rng.integers(4))
                    if side in (0, 1):  # bottom / top wall
                        if fx1 - fx0 < length + 0.2:
                            continue
                        x = float(rng.uniform(fx0, fx1 - length))
                        y = fy0 if side == 0 else fy1 - depth
                        shape = (x, y, x + length, y + depth)
                    else:  # left / right wall
                        if fy1 - fy0 < length + 0.2:
                            continue
                        y = float(rng.uniform(fy0, fy1 - length))
                        x = fx0 if side == 2 else fx1 - depth
                        shape = (x, y, x + depth, y + length)
                    if any(_rect_point_distance(shape, d.x, d.y) < DOOR_KEEPOUT for d in doors):
                        continue
                    rects.append(shape)
                    break
                r = float(rng.uniform(0.2, 0.45))
                m = r + 0.6
                if fx1 - fx0 < 2 * m or fy1 - fy0 < 2 * m:
                    continue
                cx = float(rng.uniform(fx0 + m, fx1 - m))
                cy = float(rng.uniform(fy0 + m, fy1 - m))
                if any(math.hypot(cx - d.x, cy - d.y) - r < DOOR_KEEPOUT for d in doors):
                    continue
                circles.append((cx, cy, r))
                break
    return rects, circles


def draw_layout(
    rng: np.random.Generator,
    size: tuple[float, float] | None = None,
    n_rooms: int | None = None,
) -> Layout:
    """Draw a floor plan: flat size (m), rooms, doors, walls and furniture."""
    if size is None:
        size = (round(float(rng.uniform(8.0, 14.0)) * 10) / 10,
                round(float(rng.uniform(6.0, 10.0)) * 10) / 10)
    if n_rooms is None:
        n_rooms = int(rng.integers(2, 6))
    w, h = size
    c = 0.5 * OUTER_WALL
    outer = [((c, c), (w - c, c), OUTER_WALL), ((w - c, c), (w - c, h - c), OUTER_WALL),
             ((w - c, h - c), (c, h - c), OUTER_WALL), ((c, h - c), (c, c), OUTER_WALL)]
    rooms, doors, walls = _split_rooms(rng, size, n_rooms)
    rects, circles = _furnish(rng, rooms, doors)
    return Layout(size, tuple(rooms), tuple(doors), tuple(outer + walls), tuple(rects),
                  tuple(circles))


def rasterise(layout: Layout, resolution: float = 0.05) -> OccupancyGrid:
    """The occupancy grid of a floor plan (origin (0, 0), every cell known)."""
    grid = OccupancyGrid.empty(layout.size, resolution)
    for p0, p1, t in layout.walls:
        grid.add_wall(p0, p1, t)
    for r in layout.rects:
        grid.add_rect(*r)
    for cx, cy, r in layout.circles:
        grid.add_circle(cx, cy, r)
    return grid
