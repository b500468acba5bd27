"""Occupancy grids: ROS map_server maps, rasterised shapes, distance field, ray casting.

Conventions (as ``nav_msgs/OccupancyGrid``): ``data[row, col]`` with row 0 at the bottom
(``y = origin_y``), cell (row j, col i) covering ``x in [ox + i r, ox + (i+1) r)`` and
``y in [oy + j r, oy + (j+1) r)``; values ``0`` free, ``100`` occupied, ``-1`` unknown, and 1..99
for the ``scale`` mode's intermediate occupancy. A cell is an *obstacle* when its value is at least
:attr:`OccupancyGrid.lethal_threshold`, or when it is unknown and ``unknown_is_obstacle`` is set.
Leaving the map counts as unknown.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import ndimage

from rldwa.errors import MapError
from rldwa.world.raycast import cast_rays

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

_YAML_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}


class OccupancyGrid:
    """A 2D occupancy grid in the map frame.

    Parameters
    ----------
    data : ndarray of int8, shape (H, W)
        Cell values (0 free, 100 occupied, -1 unknown, 1..99 partial), row 0 at the bottom.
    resolution : float
        Cell side, m.
    origin : tuple of float
        World (x, y) of the lower-left corner of cell (0, 0), m. A map_server origin yaw must be 0.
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
        """A grid of ``size = (width_m, height_m)`` filled with ``fill``."""
        if not (resolution > 0):
            raise MapError(f"map resolution must be positive, got {resolution}")
        if size[0] <= 0 or size[1] <= 0:
            raise MapError(f"map size must be positive, got {list(size)}")
        w = round(size[0] / resolution)
        h = round(size[1] / resolution)
        return cls(np.full((h, w), fill, dtype=np.int8), resolution, origin, **kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path, unknown_is_obstacle: bool = True) -> OccupancyGrid:
        """Load a ROS map_server map (YAML + image) with map_server's semantics.

        ``mode`` trinary (default), scale or raw; ``negate``; ``occupied_thresh``; ``free_thresh``;
        ``origin`` ``[x, y, yaw]``. The image is a PGM (P2/P5, 8 or 16 bit) or any format Pillow
        reads. Pixel occupancy ``p = (255 - v) / 255`` (``v / 255`` when negated): ``p >
        occupied_thresh`` occupied, ``p < free_thresh`` free, else unknown (trinary) or
        ``99 (p - free) / (occ - free)`` (scale); raw copies the pixel value.

        Raises
        ------
        MapError
            Missing or malformed YAML/image, or invalid parameters; the message names the field.
        """
        path = Path(path)
        try:
            meta = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise MapError(f"map file not found: {path}") from None
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise MapError(f"cannot read map YAML {path}: {str(exc).splitlines()[0]}") from None
        if not isinstance(meta, dict):
            raise MapError(f"map YAML {path} must be a mapping of map_server fields")
        for key in ("image", "resolution", "origin"):
            if key not in meta:
                raise MapError(f"map YAML {path}: missing required field {key!r}")
        resolution = _number(meta, "resolution", path)
        if resolution <= 0:
            raise MapError(f"map YAML {path}: 'resolution' must be positive, got {resolution}")
        origin = meta["origin"]
        if (
            not isinstance(origin, (list, tuple))
            or len(origin) not in (2, 3)
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in origin)
        ):
            raise MapError(f"map YAML {path}: 'origin' must be [x, y, yaw], got {origin!r}")
        if len(origin) == 3 and abs(float(origin[2])) > 1e-9:
            raise MapError(
                f"map YAML {path}: 'origin' yaw {origin[2]} is not supported (only 0); "
                "rotate the image instead"
            )
        negate = meta.get("negate", 0)
        if negate not in (0, 1, True, False):
            raise MapError(f"map YAML {path}: 'negate' must be 0 or 1, got {negate!r}")
        occ = _number(meta, "occupied_thresh", path, 0.65)
        free = _number(meta, "free_thresh", path, 0.196)
        if not 0.0 <= free < occ <= 1.0:
            raise MapError(
                f"map YAML {path}: need 0 <= free_thresh < occupied_thresh <= 1, "
                f"got free_thresh={free}, occupied_thresh={occ}"
            )
        mode = meta.get("mode", "trinary")
        if mode not in ("trinary", "scale", "raw"):
            raise MapError(f"map YAML {path}: 'mode' must be trinary, scale or raw, got {mode!r}")
        image = path.parent / str(meta["image"])
        pixels, maxval = read_image(image)
        data = pixels_to_occupancy(pixels, maxval, bool(negate), occ, free, mode)
        return cls(
            np.flipud(data),
            resolution,
            (float(origin[0]), float(origin[1])),
            unknown_is_obstacle=unknown_is_obstacle,
        )

    def to_yaml(self, path: str | Path) -> Path:
        """Save as a map_server trinary map: ``path`` (YAML) and a PGM beside it.

        Occupied cells are written 0, free 254 and unknown 205 (map_saver's values); partial
        occupancy is thresholded at 65 / 25, as map_saver does; free_thresh 0.196 keeps 205
        unknown. Returns the YAML path.
        """
        path = Path(path)
        pgm = path.with_suffix(".pgm")
        img = np.full(self.data.shape, 205, dtype=np.uint8)
        img[(self.data >= 0) & (self.data <= 25)] = 254
        img[self.data >= 65] = 0
        write_pgm(pgm, np.flipud(img))
        meta = {
            "image": pgm.name,
            "mode": "trinary",
            "resolution": self.resolution,
            "origin": [self.origin[0], self.origin[1], 0.0],
            "negate": 0,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
        }
        path.write_text(yaml.safe_dump(meta, sort_keys=False))
        return path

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
            self._cache["edt_cells"] = np.ascontiguousarray(np.minimum(edt, 1e6), dtype=np.float64)
            self._cache["edt"] = edt * self.resolution
        return self._cache["edt"]

    def raycast_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrays compiled ray kernels read: obstacle mask (H, W) bool and the distance
        field in cells (H, W) float64 (see :func:`rldwa.world.raycast.cast_ray_cells`).

        Both are the grid's caches (rebuilt after an edit), returned without copying.
        """
        self.distance_field()
        return self.obstacle_mask, self._cache["edt_cells"]

    def _invalidate(self) -> None:
        self._cache.clear()

    # ------------------------------------------------------------------ coordinates
    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices ``(rows, cols)`` (int arrays) of world points ``xy`` of shape (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        with np.errstate(invalid="ignore"):
            col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution)
            row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution)
        col = np.where(np.isfinite(col), col, -1).astype(np.int64)
        row = np.where(np.isfinite(row), row, -1).astype(np.int64)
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
        self.distance_field()
        return cast_rays(
            self.obstacle_mask,
            self._cache["edt_cells"],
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

    def _paint(self, mask: np.ndarray, value: int) -> None:
        self.data[mask] = value
        self._invalidate()

    def add_rect(self, x0: float, y0: float, x1: float, y1: float, value: int = OCCUPIED) -> None:
        """Fill the axis-aligned rectangle with corners (x0, y0), (x1, y1), m."""
        xs, ys = self._cell_centres()
        xa, xb = sorted((x0, x1))
        ya, yb = sorted((y0, y1))
        mx = (xs >= xa) & (xs <= xb)
        my = (ys >= ya) & (ys <= yb)
        self._paint(np.outer(my, mx), value)

    def add_circle(self, x: float, y: float, r: float, value: int = OCCUPIED) -> None:
        """Fill the disc of centre (x, y) and radius r, m."""
        xs, ys = self._cell_centres()
        self._paint((xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= r * r, value)

    def add_polygon(self, points: Sequence[Sequence[float]], value: int = OCCUPIED) -> None:
        """Fill a simple polygon given by its vertices [[x, y], ...], m (even-odd rule)."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 3 or pts.shape[1] != 2:
            raise MapError("a polygon needs at least 3 [x, y] vertices")
        xs, ys = self._cell_centres()
        X, Y = np.meshgrid(xs, ys)
        inside = np.zeros(X.shape, dtype=bool)
        n = len(pts)
        for k in range(n):
            (xa, ya), (xb, yb) = pts[k], pts[(k + 1) % n]
            crosses = (ya > Y) != (yb > Y)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_int = xa + (Y - ya) * (xb - xa) / (yb - ya)
            inside ^= crosses & (X < x_int)
        self._paint(inside, value)

    def add_wall(
        self,
        p0: Sequence[float],
        p1: Sequence[float],
        thickness: float = 0.1,
        value: int = OCCUPIED,
    ) -> None:
        """Fill the segment p0-p1 thickened to ``thickness`` (m); never thinner than one cell."""
        xs, ys = self._cell_centres()
        X, Y = np.meshgrid(xs, ys)
        a = np.asarray(p0, dtype=float)
        b = np.asarray(p1, dtype=float)
        ab = b - a
        denom = float(ab @ ab)
        t = (
            np.zeros_like(X)
            if denom == 0
            else np.clip(((X - a[0]) * ab[0] + (Y - a[1]) * ab[1]) / denom, 0.0, 1.0)
        )
        dist = np.hypot(X - (a[0] + t * ab[0]), Y - (a[1] + t * ab[1]))
        half = max(0.5 * thickness, 0.5 * self.resolution)
        self._paint(dist <= half, value)

    def add_shape(self, spec: dict[str, Any]) -> None:
        """Rasterise one inline-map shape: ``rect``, ``circle``, ``polygon`` or ``wall``."""
        if not isinstance(spec, dict) or len(set(spec) - {"thickness"}) != 1:
            raise MapError(f"an obstacle must be one of rect, circle, polygon, wall, got {spec!r}")
        kind = next(k for k in spec if k != "thickness")
        val = spec[kind]
        try:
            if kind == "rect":
                x0, y0, x1, y1 = (float(v) for v in val)
                self.add_rect(x0, y0, x1, y1)
            elif kind == "circle":
                x, y, r = (float(v) for v in val)
                self.add_circle(x, y, r)
            elif kind == "polygon":
                self.add_polygon(val)
            elif kind == "wall":
                (xa, ya), (xb, yb) = val
                self.add_wall(
                    (float(xa), float(ya)),
                    (float(xb), float(yb)),
                    float(spec.get("thickness", 0.1)),
                )
            else:
                raise MapError(
                    f"unknown obstacle kind {kind!r} (use rect, circle, polygon or wall)"
                )
        except (TypeError, ValueError) as exc:
            if isinstance(exc, MapError):
                raise
            raise MapError(f"malformed {kind} obstacle {val!r}") from None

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


# ---------------------------------------------------------------------- image I/O
def _number(meta: dict[str, Any], key: str, path: Path, default: float | None = None) -> float:
    v = meta.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MapError(f"map YAML {path}: {key!r} must be a number, got {v!r}")
    return float(v)


_PGM_TOKEN = re.compile(rb"(?:\s*(?:#[^\n]*\n)?)*\s*(\S+)")


def read_pgm(path: str | Path) -> tuple[np.ndarray, int]:
    """Read a PGM image (P5 binary or P2 ASCII, 8 or 16 bit). Returns (pixels (H, W), maxval).

    Row 0 of the result is the top of the image.

    Raises
    ------
    MapError
        Missing file, bad magic number or header, or truncated pixel data.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MapError(f"map image not found: {path}") from None
    except OSError as exc:
        raise MapError(f"cannot read map image {path}: {exc.strerror}") from None
    magic = raw[:2]
    if magic not in (b"P5", b"P2"):
        raise MapError(f"{path}: not a PGM image (magic {magic!r}, expected P5 or P2)")
    pos = 2
    header: list[int] = []
    for _ in range(3):
        m = _PGM_TOKEN.match(raw, pos)
        if m is None:
            raise MapError(f"{path}: bad PGM header (expected width, height and maxval)")
        try:
            header.append(int(m.group(1)))
        except ValueError:
            raise MapError(f"{path}: bad PGM header value {m.group(1)[:20]!r}") from None
        pos = m.end()
    width, height, maxval = header
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise MapError(f"{path}: bad PGM header (width={width}, height={height}, maxval={maxval})")
    if magic == b"P5":
        pos += 1  # exactly one whitespace byte before the raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        need = width * height * dtype.itemsize
        body = raw[pos : pos + need]
        if len(body) < need:
            raise MapError(
                f"{path}: truncated PGM data ({len(body)} of {need} bytes for {width}x{height})"
            )
        pixels = np.frombuffer(body, dtype=dtype).reshape(height, width).astype(np.int32)
    else:
        try:
            values = np.array(raw[pos:].split(), dtype=np.int64)
        except ValueError:
            raise MapError(f"{path}: non-numeric pixel in ASCII PGM") from None
        if values.size < width * height:
            raise MapError(f"{path}: truncated PGM data ({values.size} of {width * height} pixels)")
        pixels = values[: width * height].reshape(height, width).astype(np.int32)
    if pixels.max(initial=0) > maxval:
        raise MapError(f"{path}: pixel value above maxval {maxval}")
    return pixels, maxval


def read_image(path: Path) -> tuple[np.ndarray, int]:
    """Read a map image as grey levels (H, W) with its maxval; PGM natively, else via Pillow."""
    if path.suffix.lower() in (".pgm", ".pnm") or not path.exists():
        return read_pgm(path)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow comes with matplotlib
        raise MapError(f"{path}: only PGM maps can be read without Pillow") from None
    try:
        with Image.open(path) as im:
            arr = np.asarray(im.convert("RGBA") if im.mode not in ("L", "I;16") else im)
    except OSError as exc:
        raise MapError(f"cannot read map image {path}: {exc}") from None
    if arr.ndim == 3:  # map_server averages the colour channels; alpha 0 means unknown
        grey = arr[..., :3].mean(axis=2)
        grey = np.where(arr[..., 3] == 0, 205, grey)
        return np.rint(grey).astype(np.int32), 255
    return arr.astype(np.int32), 65535 if arr.dtype == np.uint16 else 255


def pixels_to_occupancy(
    pixels: np.ndarray, maxval: int, negate: bool, occ: float, free: float, mode: str
) -> np.ndarray:
    """map_server's pixel -> occupancy rule (rows unchanged). Returns int8 (H, W)."""
    if mode == "raw":
        return (
            np.clip(pixels, -1, 100).astype(np.int8)
            if pixels.max() <= 100
            else (np.where(pixels > 100, UNKNOWN, pixels).astype(np.int8))
        )
    v = pixels.astype(np.float64)
    p = v / maxval if negate else (maxval - v) / maxval
    out = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    out[p > occ] = OCCUPIED
    out[p < free] = FREE
    if mode == "scale":
        mid = (p >= free) & (p <= occ)
        out[mid] = np.rint(99.0 * (p[mid] - free) / (occ - free)).astype(np.int8)
    return out


def write_pgm(path: str | Path, pixels: np.ndarray) -> None:
    """Write an 8-bit binary PGM (P5); row 0 of ``pixels`` is the top of the image."""
    pixels = np.asarray(pixels, dtype=np.uint8)
    h, w = pixels.shape
    Path(path).write_bytes(b"P5\n%d %d\n255\n" % (w, h) + pixels.tobytes())
