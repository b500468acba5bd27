"""Occupancy grids: the map model, its queries, the distance field and ray casting.

Conventions (as ``nav_msgs/OccupancyGrid``): ``data[row, col]`` with row 0 at the bottom
(``y = origin_y``), cell (row j, col i) covering ``x in [ox + i r, ox + (i+1) r)`` and
``y in [oy + j r, oy + (j+1) r)``; values ``0`` free, ``100`` occupied, ``-1`` unknown, and 1..99
for the ``scale`` mode's intermediate occupancy. A cell is an *obstacle* when its value is at least
:attr:`OccupancyGrid.lethal_threshold`, or when it is unknown and ``unknown_is_obstacle`` is set.
Leaving the map counts as unknown.

Map files live in :mod:`rldwa.world.mapio` and obstacle shapes in :mod:`rldwa.world.shapes`;
:meth:`OccupancyGrid.from_yaml`, :meth:`~OccupancyGrid.to_yaml` and the ``add_*`` methods
delegate there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from rldwa.errors import MapError
from rldwa.world import mapio, shapes
from rldwa.world.mapio import FREE, OCCUPIED, UNKNOWN
from rldwa.world.raycast import cast_rays, free_squares

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid"]

#: Cell indices at or beyond this magnitude (and NaN) are treated as outside the map.
_FAR_CELL = 2.0**62


class OccupancyGrid:
    """A 2D occupancy grid in the map frame.

    Parameters
    ----------
    data : ndarray of int8, shape (H, W)
        Cell values (0 free, 100 occupied, -1 unknown, 1..99 partial), row 0 at the bottom.
    resolution : float
        Cell side, m.
    origin : tuple of float
        World (x, y) of the lower-left corner of cell (0, 0), m (the grid is axis-aligned; a
        map_server origin yaw is resampled away on load, see :mod:`rldwa.world.mapio`).
    unknown_is_obstacle : bool
        Whether unknown cells (and the outside of the map) block motion, rays and sight.
    lethal_threshold : int
        Known cells with a value at least this are obstacles.
    """

    def __init__(
        self,
        data: np.ndarray,
        resolution: float,
        origin: tuple[float, float] = (0.0, 0.0),
        unknown_is_obstacle: bool = True,
        lethal_threshold: int = 65,
    ) -> None:
        data = np.asarray(data)
        if data.ndim != 2 or data.size == 0:
            raise MapError(f"map data must be a non-empty 2D array, got shape {data.shape}")
        if not (math.isfinite(resolution) and resolution > 0):
            raise MapError(f"map resolution must be positive, got {resolution}")
        mapio.check_cells(*data.shape)
        if not all(math.isfinite(float(v)) and abs(float(v)) <= mapio.MAX_COORDINATE
                   for v in origin[:2]):
            raise MapError(f"map origin must be finite and within {mapio.MAX_COORDINATE:g} m "
                           f"of 0, got {[float(v) for v in origin[:2]]}")
        self.data = data.astype(np.int8, copy=True)
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self._unknown_is_obstacle = bool(unknown_is_obstacle)
        self.lethal_threshold = int(lethal_threshold)
        self._cache: dict[str, np.ndarray] = {}

    @property
    def unknown_is_obstacle(self) -> bool:
        """Whether unknown cells (and the outside of the map) block; setting it rebuilds caches."""
        return self._unknown_is_obstacle

    @unknown_is_obstacle.setter
    def unknown_is_obstacle(self, value: bool) -> None:
        self._unknown_is_obstacle = bool(value)
        self._invalidate()

    # ------------------------------------------------------------------ construction
    @classmethod
    def empty(
        cls,
        size: tuple[float, float],
        resolution: float = 0.05,
        origin: tuple[float, float] = (0.0, 0.0),
        fill: int = FREE,
        **kwargs: Any,
    ) -> OccupancyGrid:
        """A grid of ``size = (width_m, height_m)`` filled with ``fill``.

        Raises
        ------
        MapError
            Size or resolution out of the limits of :func:`rldwa.world.mapio.check_grid_size`
            (checked before anything is allocated).
        """
        h, w = mapio.check_grid_size(float(size[0]), float(size[1]), float(resolution))
        return cls(np.full((h, w), fill, dtype=np.int8), resolution, origin, **kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path, unknown_is_obstacle: bool = True) -> OccupancyGrid:
        """Load a ROS map_server map (YAML + image): see :func:`rldwa.world.mapio.read_map_yaml`.

        Raises
        ------
        MapError
            Missing or malformed YAML/image, or invalid parameters; the message names the field.
        """
        m = mapio.read_map_yaml(path)
        return cls(m.data, m.resolution, m.origin, unknown_is_obstacle=unknown_is_obstacle)

    def to_yaml(self, path: str | Path) -> Path:
        """Save as a map_server trinary map (YAML + PGM beside it, written atomically).

        See :func:`rldwa.world.mapio.write_map_yaml`. Returns the YAML path.
        """
        return mapio.write_map_yaml(path, self.data, self.resolution, self.origin)

    # ------------------------------------------------------------------ properties
    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) = (H, W)."""
        return self.data.shape  # type: ignore[return-value]

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the map, m."""
        return self.data.shape[1] * self.resolution, self.data.shape[0] * self.resolution

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max), m, for ``matplotlib.imshow(origin='lower')``."""
        w, h = self.size_m
        return self.origin[0], self.origin[0] + w, self.origin[1], self.origin[1] + h

    def counts(self) -> dict[str, int]:
        """Number of occupied (100), free (0) and unknown (-1) cells."""
        return {
            "occupied": int(np.count_nonzero(self.data == OCCUPIED)),
            "free": int(np.count_nonzero(self.data == FREE)),
            "unknown": int(np.count_nonzero(self.data == UNKNOWN)),
        }

    @property
    def obstacle_mask(self) -> np.ndarray:
        """Boolean (H, W): cells that block motion, rays and sight."""
        if "mask" not in self._cache:
            mask = self.data >= self.lethal_threshold
            if self.unknown_is_obstacle:
                mask |= self.data < 0
            self._cache["mask"] = mask
        return self._cache["mask"]

    def distance_field(self) -> np.ndarray:
        """Distance from each cell centre to the nearest obstacle cell centre, m, shape (H, W).

        Computed once with ``scipy.ndimage.distance_transform_edt`` and cached. When the map has
        no obstacle at all, every value is ``inf``.
        """
        if "edt" not in self._cache:
            mask = self.obstacle_mask
            if not mask.any():
                edt = np.full(mask.shape, np.inf)
            else:
                edt = ndimage.distance_transform_edt(~mask)
            self._cache["edt"] = edt * self.resolution
        return self._cache["edt"]

    def raycast_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrays compiled kernels read: the obstacle mask (H, W) bool and its free-square
        table (4, H, W) uint8 (:func:`rldwa.world.raycast.free_squares`, read by
        :func:`rldwa.world.raycast.cast_ray_cells`).

        Both are the grid's caches (rebuilt after an edit), returned without copying.
        """
        if "squares" not in self._cache:
            self._cache["squares"] = free_squares(self.obstacle_mask)
        return self.obstacle_mask, self._cache["squares"]

    def _invalidate(self) -> None:
        self._cache.clear()

    # ------------------------------------------------------------------ coordinates
    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices ``(rows, cols)`` (int arrays) of world points ``xy`` of shape (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        with np.errstate(invalid="ignore"):
            col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution)
            row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution)
        # not finite, or too far to be an int64 cell index: outside (-1), without a cast warning
        col = np.where(np.abs(col) < _FAR_CELL, col, -1).astype(np.int64)
        row = np.where(np.abs(row) < _FAR_CELL, row, -1).astype(np.int64)
        return row, col

    def cell_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World centres (..., 2) of cells ``(rows, cols)``."""
        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        return np.stack(
            (
                self.origin[0] + (cols + 0.5) * self.resolution,
                self.origin[1] + (rows + 0.5) * self.resolution,
            ),
            axis=-1,
        )

    def in_bounds(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Boolean mask of cell indices inside the grid."""
        h, w = self.data.shape
        return (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)

    def is_obstacle(self, xy: np.ndarray) -> np.ndarray:
        """Whether world points (..., 2) lie in obstacle cells (outside: unknown_is_obstacle)."""
        rows, cols = self.world_to_cell(xy)
        inside = self.in_bounds(rows, cols)
        out = np.full(rows.shape, self.unknown_is_obstacle, dtype=bool)
        out[inside] = self.obstacle_mask[rows[inside], cols[inside]]
        return out

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance from world points (..., 2) to the nearest obstacle cell's edge, m.

        Looked up in :meth:`distance_field` at the point's cell, minus half a cell (the field
        measures centre to centre). Zero inside obstacles; outside the map 0 if unknown blocks,
        else ``inf``.
        """
        edt = self.distance_field()
        rows, cols = self.world_to_cell(xy)
        inside = self.in_bounds(rows, cols)
        out = np.full(rows.shape, 0.0 if self.unknown_is_obstacle else np.inf)
        # obstacle cells have a field of 0, so they come out 0 here
        out[inside] = np.maximum(edt[rows[inside], cols[inside]] - 0.5 * self.resolution, 0.0)
        return out

    # ------------------------------------------------------------------ rays and sight
    def cast_rays(
        self,
        x: float | np.ndarray,
        y: float | np.ndarray,
        angles: np.ndarray,
        max_range: float | np.ndarray,
    ) -> np.ndarray:
        """Ranges (m) from ``(x, y)`` along world ``angles`` to the first obstacle cell.

        Origins, angles and ``max_range`` broadcast together; the result has their shape.
        See :mod:`rldwa.world.raycast` for the algorithm.
        """
        return cast_rays(
            self.raycast_arrays()[1],
            self.origin,
            self.resolution,
            x,
            y,
            angles,
            max_range,
            outside_blocks=self.unknown_is_obstacle,
        )

    def line_of_sight(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Whether the segments ``p0 -> p1`` (each (..., 2), m) cross no obstacle cell."""
        p0 = np.asarray(p0, dtype=float)
        p1 = np.asarray(p1, dtype=float)
        p0, p1 = np.broadcast_arrays(p0, p1)
        d = p1 - p0
        length = np.hypot(d[..., 0], d[..., 1])
        ang = np.arctan2(d[..., 1], d[..., 0])
        r = self.cast_rays(p0[..., 0], p0[..., 1], ang, length)
        return (r >= length - 1e-9) & ~self.is_obstacle(p0)

    # ------------------------------------------------------------------ rasterisation
    def _cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        h, w = self.data.shape
        xs = self.origin[0] + (np.arange(w) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(h) + 0.5) * self.resolution
        return xs, ys

    def paint(self, shape: shapes.Shape, value: int = OCCUPIED) -> None:
        """Set every cell whose centre ``shape`` (:mod:`rldwa.world.shapes`) covers to ``value``."""
        xs, ys = self._cell_centres()
        self.data[shape.mask(xs, ys, self.resolution)] = value
        self._invalidate()

    def add_rect(self, x0: float, y0: float, x1: float, y1: float, value: int = OCCUPIED) -> None:
        """Fill the axis-aligned rectangle with corners (x0, y0), (x1, y1), m."""
        self.paint(shapes.Rect(x0, y0, x1, y1), value)

    def add_circle(self, x: float, y: float, r: float, value: int = OCCUPIED) -> None:
        """Fill the disc of centre (x, y) and radius r, m."""
        self.paint(shapes.Circle(x, y, r), value)

    def add_polygon(self, points: Sequence[Sequence[float]], value: int = OCCUPIED) -> None:
        """Fill a simple polygon given by its vertices [[x, y], ...], m (even-odd rule)."""
        self.paint(shapes.polygon(points), value)

    def add_wall(
        self,
        p0: Sequence[float],
        p1: Sequence[float],
        thickness: float = shapes.DEFAULT_WALL_THICKNESS,
        value: int = OCCUPIED,
    ) -> None:
        """Fill the segment p0-p1 thickened to ``thickness`` (m); never thinner than one cell."""
        self.paint(shapes.Wall((p0[0], p0[1]), (p1[0], p1[1]), thickness), value)

    def add_shape(self, spec: dict[str, Any]) -> None:
        """Rasterise one inline-map obstacle mapping (checked by :func:`shapes.parse_shape`)."""
        self.paint(shapes.parse_shape(spec))

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the caches (a worker process rebuilds them when needed)."""
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    def copy(self) -> OccupancyGrid:
        """A deep copy (caches are rebuilt lazily)."""
        return OccupancyGrid(
            self.data, self.resolution, self.origin, self.unknown_is_obstacle, self.lethal_threshold
        )

    def __repr__(self) -> str:
        h, w = self.data.shape
        return (
            f"OccupancyGrid({w}x{h} cells, resolution={self.resolution} m, "
            f"origin={self.origin}, unknown_is_obstacle={self.unknown_is_obstacle})"
        )
