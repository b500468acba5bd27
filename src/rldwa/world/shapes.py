"""Obstacle shapes for inline maps: parsing and rasterising onto grid cell centres.

An inline-map obstacle (DESIGN.md section 4) is a mapping with exactly one kind::

    {rect: [x0, y0, x1, y1]}   {circle: [x, y, r]}   {polygon: [[x, y], ...]}
    {wall: [[x0, y0], [x1, y1]], thickness: 0.1}

:func:`parse_shape` is the one place that checks such a mapping (the scenario loader and
:meth:`rldwa.world.grid.OccupancyGrid.add_shape` both use it); each shape's ``mask(xs, ys,
resolution)`` gives the cells whose centre it covers. Coordinates are metres in the map frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from rldwa.config import suggest
from rldwa.errors import MapError

SHAPE_KINDS: tuple[str, ...] = ("rect", "circle", "polygon", "wall")
DEFAULT_WALL_THICKNESS = 0.1
"""Wall thickness when the spec gives none, m."""


class Rect(NamedTuple):
    """Axis-aligned rectangle with corners (x0, y0), (x1, y1), m (either order)."""

    x0: float
    y0: float
    x1: float
    y1: float

    def mask(self, xs: np.ndarray, ys: np.ndarray, resolution: float) -> np.ndarray:
        """Boolean (H, W): cell centres ``xs`` (W,), ``ys`` (H,) inside the rectangle."""
        xa, xb = sorted((self.x0, self.x1))
        ya, yb = sorted((self.y0, self.y1))
        return np.outer((ys >= ya) & (ys <= yb), (xs >= xa) & (xs <= xb))


class Circle(NamedTuple):
    """Disc of centre (x, y) and radius r, m."""

    x: float
    y: float
    r: float

    def mask(self, xs: np.ndarray, ys: np.ndarray, resolution: float) -> np.ndarray:
        """Boolean (H, W): cell centres inside the disc."""
        return (xs[None, :] - self.x) ** 2 + (ys[:, None] - self.y) ** 2 <= self.r * self.r


class Polygon(NamedTuple):
    """Simple polygon, vertices (N, 2) in m, N >= 3; filled by the even-odd rule."""

    points: np.ndarray

    def mask(self, xs: np.ndarray, ys: np.ndarray, resolution: float) -> np.ndarray:
        """Boolean (H, W): cell centres inside the polygon."""
        pts = self.points
        X, Y = np.meshgrid(xs, ys)
        inside = np.zeros(X.shape, dtype=bool)
        n = len(pts)
        for k in range(n):
            (xa, ya), (xb, yb) = pts[k], pts[(k + 1) % n]
            crosses = (ya > Y) != (yb > Y)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_int = xa + (Y - ya) * (xb - xa) / (yb - ya)
            inside ^= crosses & (X < x_int)
        return inside


class Wall(NamedTuple):
    """Segment p0-p1 thickened to ``thickness`` m (never thinner than one cell)."""

    p0: tuple[float, float]
    p1: tuple[float, float]
    thickness: float = DEFAULT_WALL_THICKNESS

    def mask(self, xs: np.ndarray, ys: np.ndarray, resolution: float) -> np.ndarray:
        """Boolean (H, W): cell centres within half the thickness of the segment."""
        X, Y = np.meshgrid(xs, ys)
        a = np.asarray(self.p0, dtype=float)
        b = np.asarray(self.p1, dtype=float)
        ab = b - a
        denom = float(ab @ ab)
        t = (
            np.zeros_like(X)
            if denom == 0
            else np.clip(((X - a[0]) * ab[0] + (Y - a[1]) * ab[1]) / denom, 0.0, 1.0)
        )
        dist = np.hypot(X - (a[0] + t * ab[0]), Y - (a[1] + t * ab[1]))
        return dist <= max(0.5 * self.thickness, 0.5 * resolution)


Shape = Rect | Circle | Polygon | Wall


def _floats(value: Any, n: int, kind: str, what: str) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise MapError(f"{kind} must be {what}, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise MapError(f"{kind} must be {what} of finite numbers, got {value!r}")
        out.append(float(v))
    return out


def polygon(points: Any) -> Polygon:
    """A :class:`Polygon` from ``[[x, y], ...]``; raises :class:`MapError` if malformed."""
    if not isinstance(points, (list, tuple, np.ndarray)) or len(points) < 3:
        raise MapError("a polygon needs at least 3 [x, y] vertices")
    pts = np.array([_floats(p, 2, "a polygon vertex", "[x, y]") for p in points], dtype=float)
    return Polygon(pts)


def parse_shape(spec: Any) -> Shape:
    """Check one inline-map obstacle mapping and return its shape.

    Raises
    ------
    MapError
        Not a mapping, not exactly one known kind (the message suggests the nearest), a
        ``thickness`` on something other than a wall or not positive, or malformed numbers.
    """
    if not isinstance(spec, Mapping):
        raise MapError(f"must be a mapping like {{rect: [x0, y0, x1, y1]}}, got {spec!r}")
    kinds = [k for k in spec if k != "thickness"]
    if len(kinds) != 1 or kinds[0] not in SHAPE_KINDS:
        bad = next((k for k in kinds if k not in SHAPE_KINDS), None)
        hint = suggest(str(bad), SHAPE_KINDS) if bad is not None else ""
        raise MapError(f"must have exactly one of {', '.join(SHAPE_KINDS)}"
                       f" (and 'thickness' for a wall), got keys {list(spec)}{hint}")
    kind = kinds[0]
    val = spec[kind]
    if "thickness" in spec and kind != "wall":
        raise MapError("'thickness' is only valid for a wall")
    if kind == "rect":
        return Rect(*_floats(val, 4, "rect", "[x0, y0, x1, y1]"))
    if kind == "circle":
        x, y, r = _floats(val, 3, "circle", "[x, y, r]")
        if r <= 0:
            raise MapError(f"circle radius must be positive, got {r}")
        return Circle(x, y, r)
    if kind == "polygon":
        return polygon(val)
    if not isinstance(val, (list, tuple)) or len(val) != 2:
        raise MapError(f"wall must be [[x0, y0], [x1, y1]], got {val!r}")
    a, b = (_floats(p, 2, "wall", "[[x0, y0], [x1, y1]]") for p in val)
    thickness = spec.get("thickness", DEFAULT_WALL_THICKNESS)
    if isinstance(thickness, bool) or not isinstance(thickness, (int, float)) \
            or not math.isfinite(thickness) or thickness <= 0:
        raise MapError(f"thickness must be a positive number, got {thickness!r}")
    return Wall((a[0], a[1]), (b[0], b[1]), float(thickness))

