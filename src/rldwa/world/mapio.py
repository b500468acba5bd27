"""Map files: ROS map_server YAML + image (PGM P2/P5, or any image Pillow reads) <-> cell arrays.

Only arrays cross this module's boundary (:class:`MapData`: cell values, resolution, origin);
:class:`rldwa.world.grid.OccupancyGrid` builds on it (``from_yaml`` / ``to_yaml`` delegate here).

Cell values follow ``nav_msgs/OccupancyGrid``: ``0`` free, ``100`` occupied, ``-1`` unknown,
1..99 for the ``scale`` mode's partial occupancy; ``data[row, col]`` with row 0 at the bottom.
A map whose ``origin`` has a non-zero yaw is resampled on load into an axis-aligned grid of the
map frame (nearest cell; what the rotated image does not cover is unknown).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from rldwa.atomic import atomic_open, atomic_write_text
from rldwa.errors import MapError

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

_YAW_EPS = 1e-9


class MapData(NamedTuple):
    """A map as arrays.

    Attributes
    ----------
    data : ndarray of int8, shape (H, W)
        Cell values, row 0 at the bottom (``y = origin[1]``).
    resolution : float
        Cell side, m.
    origin : tuple of float
        Map-frame (x, y) of the lower-left corner of cell (0, 0), m (axis-aligned: yaw 0).
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float]


def _number(meta: dict[str, Any], key: str, path: Path, default: float | None = None) -> float:
    v = meta.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MapError(f"map YAML {path}: {key!r} must be a number, got {v!r}")
    return float(v)


def read_map_yaml(path: str | Path) -> MapData:
    """Load a ROS map_server map (YAML + image) with map_server's semantics.

    ``mode`` trinary (default), scale or raw; ``negate``; ``occupied_thresh``; ``free_thresh``;
    ``origin`` ``[x, y, yaw]`` (the pose of the image's lower-left pixel in the map frame; with a
    yaw, see :func:`rotate_to_map_frame`). The image is a PGM (P2/P5, 8 or 16 bit) or any format
    Pillow reads. Pixel occupancy ``p = (255 - v) / 255`` (``v / 255`` when negated): ``p >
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
        or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in origin
        )
    ):
        raise MapError(f"map YAML {path}: 'origin' must be [x, y, yaw], got {origin!r}")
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
    pixels, maxval = read_image(path.parent / str(meta["image"]))
    data = np.flipud(pixels_to_occupancy(pixels, maxval, bool(negate), occ, free, mode))
    yaw = float(origin[2]) if len(origin) == 3 else 0.0
    return rotate_to_map_frame(data, resolution, (float(origin[0]), float(origin[1])), yaw)


def rotate_to_map_frame(
    data: np.ndarray, resolution: float, origin: tuple[float, float], yaw: float
) -> MapData:
    """Resample a grid whose cell (0, 0) corner sits at ``origin`` rotated by ``yaw`` (rad).

    Source cell (row j, col i) covers the square with corners ``origin + R(yaw) (i r, j r)`` and
    ``origin + R(yaw) ((i+1) r, (j+1) r)``. The result is the axis-aligned grid of the same
    resolution covering the rotated footprint: each cell takes the value of the source cell
    under its centre, ``UNKNOWN`` where there is none. ``yaw`` = 0 returns the input unchanged;
    multiples of pi/2 are exact rotations of the array.

    Returns
    -------
    MapData
        Axis-aligned cell values (H', W'), the resolution and the new lower-left corner, m.
    """
    data = np.asarray(data)
    if abs(math.remainder(yaw, 2.0 * math.pi)) < _YAW_EPS:
        return MapData(data, float(resolution), (float(origin[0]), float(origin[1])))
    h, w = data.shape
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]) * resolution
    world = corners @ np.array([[c, s], [-s, c]]) + np.asarray(origin, dtype=float)
    lo = world.min(axis=0)
    size = world.max(axis=0) - lo
    w2, h2 = (max(1, math.ceil(float(v) / resolution - 1e-6)) for v in size)
    xs = lo[0] + (np.arange(w2) + 0.5) * resolution - origin[0]
    ys = lo[1] + (np.arange(h2) + 0.5) * resolution - origin[1]
    X, Y = np.meshgrid(xs, ys)
    # the source frame's coordinates of each new cell centre: R(-yaw) (p - origin)
    col = np.floor((c * X + s * Y) / resolution).astype(np.int64)
    row = np.floor((-s * X + c * Y) / resolution).astype(np.int64)
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    out = np.full((h2, w2), UNKNOWN, dtype=np.int8)
    out[inside] = data[row[inside], col[inside]]
    return MapData(out, float(resolution), (float(lo[0]), float(lo[1])))


def write_map_yaml(
    path: str | Path, data: np.ndarray, resolution: float, origin: tuple[float, float]
) -> Path:
    """Save cell values as a map_server trinary map: ``path`` (YAML) and a PGM beside it.

    Occupied cells are written 0, free 254 and unknown 205 (map_saver's values); partial
    occupancy is thresholded at 65 / 25, as map_saver does; free_thresh 0.196 keeps 205
    unknown. Both files are written atomically. Returns the YAML path.
    """
    path = Path(path)
    pgm = path.with_suffix(".pgm")
    img = np.full(data.shape, 205, dtype=np.uint8)
    img[(data >= 0) & (data <= 25)] = 254
    img[data >= 65] = 0
    write_pgm(pgm, np.flipud(img))
    meta = {
        "image": pgm.name,
        "mode": "trinary",
        "resolution": float(resolution),
        "origin": [float(origin[0]), float(origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    return atomic_write_text(path, yaml.safe_dump(meta, sort_keys=False))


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


def write_pgm(path: str | Path, pixels: np.ndarray) -> Path:
    """Write an 8-bit binary PGM (P5) atomically; row 0 of ``pixels`` is the top of the image."""
    pixels = np.asarray(pixels, dtype=np.uint8)
    h, w = pixels.shape
    with atomic_open(path, "wb", what="map image") as fh:
        fh.write(b"P5\n%d %d\n255\n" % (w, h) + pixels.tobytes())
    return Path(path)
