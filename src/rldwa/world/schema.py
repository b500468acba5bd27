"""Scenario mappings: the YAML schema, its reader and the physical checks.

:func:`scenario_from_dict` turns a parsed scenario mapping (DESIGN.md section 4) into a
:class:`~rldwa.world.scenario.Scenario` and :func:`validate_scenario` checks that it is
physically possible: every problem is a :class:`~rldwa.errors.ScenarioError` whose one-line
message names the file and the field. Inline-map obstacles are checked by
:func:`rldwa.world.shapes.parse_shape` (the same parser :meth:`OccupancyGrid.add_shape` uses).

Physical checks (radii default to :class:`~rldwa.config.RobotConfig` and
:class:`~rldwa.config.PersonConfig`'s): the robot's start disc (radius 0.22 m) must be free;
every route point must be free; every route segment must be clear for the person's disc (radius
0.25 m), i.e. the straight segment crosses no obstacle cell (ray cast) and the clearance sampled
every half cell along it is at least the person radius (the swept disc touches nothing).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.config import PersonConfig, RobotConfig, suggest
from rldwa.errors import MapError, ScenarioError
from rldwa.geometry import Pose2D
from rldwa.safeio import short
from rldwa.world.grid import OccupancyGrid
from rldwa.world.mapio import MAX_COORDINATE, check_grid_size
from rldwa.world.scenario import Pause, PersonRoute, Scenario
from rldwa.world.shapes import parse_shape

_TOP_KEYS = ("name", "map", "unknown_is_obstacle", "robot", "person", "duration", "description",
             "others")
_ROBOT_KEYS = ("start",)
_PERSON_KEYS = ("route", "speed", "pauses", "start_delay")
_PAUSE_KEYS = ("at", "seconds")
_MAP_KEYS = ("size", "resolution", "origin", "obstacles")

# Limits on what a scenario file can ask for (assumptions; the paper's runs are 90 s, routes
# of ~10 points, inline maps of ~20 obstacles): checked before any work, each message names
# the field and the limit.
MAX_DURATION = 3600.0
"""Longest scenario ``duration`` (and pause / start delay), s: 72,000 steps at 20 Hz."""
MAX_ROUTE_POINTS = 10_000
MAX_PAUSES = 10_000
MAX_OBSTACLES = 2_000
MAX_SPEED = 10.0
"""Fastest person ``speed``, m/s."""
MAX_OTHERS = 50
"""Most other walkers (``others``) in one scenario."""
MAX_RASTER_WORK = 4e9
"""Inline obstacles are rasterised over every cell: (vertices + 1) x cells summed over the
obstacles must stay below this (a few seconds of NumPy)."""
MAX_NAME = 200

ROBOT_RADIUS: float = RobotConfig().radius
"""Robot footprint radius used by the start check, m."""
PERSON_RADIUS: float = PersonConfig().radius
"""Person disc radius used by the route checks, m."""


def _where(source: str | Path | None) -> str:
    return f"{source}: " if source is not None else "scenario: "


class _Reader:
    """Type checks with messages naming the field and the file."""

    def __init__(self, source: str | Path | None) -> None:
        self.prefix = _where(source)

    def fail(self, msg: str) -> ScenarioError:
        return ScenarioError(self.prefix + msg)

    def keys(self, data: Any, valid: tuple[str, ...], where: str) -> Mapping[str, Any]:
        if not isinstance(data, Mapping):
            raise self.fail(f"{where} must be a mapping, got {_short(data)}")
        for key in data:
            if key not in valid:
                at = f" in {where}" if where != "scenario" else ""
                raise self.fail(f"unknown key {key!r}{at}{suggest(str(key), valid)}; "
                                f"valid keys: {', '.join(valid)}")
        return data

    def required(self, data: Mapping[str, Any], key: str, where: str) -> Any:
        if key not in data or data[key] is None:
            raise self.fail(f"missing required field {where}")
        return data[key]

    def number(self, value: Any, where: str, *, positive: bool = False,
               nonnegative: bool = False, limit: float = MAX_COORDINATE) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.fail(f"{where} must be a number, got {_short(value)}")
        if abs(value) > limit:
            raise self.fail(f"{where} = {value:.6g} exceeds the limit of {limit:g}")
        if positive and value <= 0:
            raise self.fail(f"{where} must be positive, got {value}")
        if nonnegative and value < 0:
            raise self.fail(f"{where} must be non-negative, got {value}")
        return float(value)

    def integer(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise self.fail(f"{where} must be an integer, got {_short(value)}")
        return value

    def vector(self, value: Any, n: int, where: str, what: str) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.fail(f"{where} must be {what}, got {_short(value)}")
        return np.array([self.number(v, where) for v in value], dtype=float)

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(f"{where} must be true or false, got {_short(value)}")
        return value

    def sequence(self, value: Any, where: str, what: str, limit: int,
                 unit: str = "entries") -> list[Any]:
        """``value`` (None: empty) as a list of at most ``limit`` items, else a one-line error."""
        value = [] if value is None else value
        if not isinstance(value, list):
            raise self.fail(f"{where} must be a list{what}, got {_short(value)}")
        if len(value) > limit:
            raise self.fail(f"{where} has {len(value)} {unit}, more than the limit of {limit}")
        return value

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{where} must be a non-empty string, got {_short(value)}")
        return value


def _short(value: Any, limit: int = 60) -> str:
    return short(value, limit)


def _fmt(p: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.2f}" for v in p) + "]"


# ---------------------------------------------------------------------- maps
def _inline_map(spec: Any, unknown_is_obstacle: bool, r: _Reader) -> OccupancyGrid:
    m = r.keys(spec, _MAP_KEYS, "map")
    size = r.vector(r.required(m, "size", "map.size"), 2, "map.size", "[width, height] in m")
    if (size <= 0).any():
        raise r.fail(f"map.size must be positive, got {size.tolist()}")
    res = r.number(m.get("resolution", 0.05), "map.resolution", positive=True)
    origin = r.vector(m.get("origin", [0.0, 0.0]), 2, "map.origin", "[x, y] in m")
    obstacles = r.sequence(m.get("obstacles") or None, "map.obstacles", "", MAX_OBSTACLES)
    try:
        rows, cols = check_grid_size(float(size[0]), float(size[1]), res, "map")
    except MapError as exc:
        raise r.fail(f"map.size/map.resolution: {exc}") from None
    parsed = []
    for i, spec in enumerate(obstacles):
        try:
            parsed.append(parse_shape(spec))
        except MapError as exc:
            raise r.fail(f"map.obstacles[{i}]: {exc}") from None
    work = sum(len(getattr(p, "points", ())) + 1 for p in parsed) * rows * cols
    if work > MAX_RASTER_WORK:
        raise r.fail(f"map.obstacles: {len(parsed)} obstacles on {rows * cols} cells exceed the "
                     f"rasterisation limit ((vertices + 1) x cells = {work:.3g} > "
                     f"{MAX_RASTER_WORK:g})")
    grid = OccupancyGrid.empty((float(size[0]), float(size[1])), res,
                               (float(origin[0]), float(origin[1])),
                               unknown_is_obstacle=unknown_is_obstacle)
    for shape in parsed:
        grid.paint(shape)
    return grid


def _load_map(spec: Any, base_dir: Path | None, unknown_is_obstacle: bool,
              r: _Reader) -> OccupancyGrid:
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.exists():
            raise r.fail(f"map file not found: {path}")
        try:
            return OccupancyGrid.from_yaml(path, unknown_is_obstacle=unknown_is_obstacle)
        except MapError as exc:
            raise r.fail(f"map: {exc}") from None
    if isinstance(spec, Mapping):
        return _inline_map(spec, unknown_is_obstacle, r)
    raise r.fail(f"map must be a map_server YAML path or an inline mapping, got {_short(spec)}")


# ---------------------------------------------------------------------- building
def scenario_from_dict(
    data: Any,
    base_dir: str | Path | None = None,
    source: str | Path | None = None,
    unknown_is_obstacle: bool | None = None,
) -> Scenario:
    """Build and validate a :class:`Scenario` from a parsed scenario mapping.

    Parameters
    ----------
    data : mapping
        The YAML content (keys of DESIGN.md section 4).
    base_dir : path, optional
        Folder that relative ``map`` paths are resolved against (the scenario file's folder).
    source : path or str, optional
        Where the data came from; named in error messages and kept in :attr:`Scenario.source`.
    unknown_is_obstacle : bool, optional
        Overrides the file's ``unknown_is_obstacle`` (default true).

    Raises
    ------
    ScenarioError
        Unknown key (with the nearest valid one), missing field, wrong type, missing map file or
        a physically impossible scenario (see :func:`validate_scenario`).
    """
    r = _Reader(source)
    top = r.keys(data, _TOP_KEYS, "scenario")
    name = r.string(r.required(top, "name", "name"), "name")
    if len(name) > MAX_NAME:
        raise r.fail(f"name has {len(name)} characters, more than the limit of {MAX_NAME}")
    uio = r.boolean(top.get("unknown_is_obstacle", True), "unknown_is_obstacle")
    if unknown_is_obstacle is not None:
        uio = bool(unknown_is_obstacle)
    grid = _load_map(r.required(top, "map", "map"), Path(base_dir) if base_dir else None, uio, r)

    robot = r.keys(r.required(top, "robot", "robot"), _ROBOT_KEYS, "robot")
    start = r.vector(r.required(robot, "start", "robot.start"), 3, "robot.start",
                     "[x, y, theta] (m, m, rad)")

    person = parse_route(r, r.required(top, "person", "person"), "person")
    raw_others = r.sequence(top.get("others") or None, "others", " of {route, speed, ...}",
                            MAX_OTHERS)
    others = tuple(parse_route(r, o, f"others[{i}]") for i, o in enumerate(raw_others))

    duration = r.number(top.get("duration", 90.0), "duration", positive=True,
                        limit=MAX_DURATION)
    description = top.get("description", "") or ""
    if not isinstance(description, str):
        raise r.fail(f"description must be a string, got {_short(description)}")

    scenario = Scenario(
        name=name,
        grid=grid,
        robot_start=Pose2D(float(start[0]), float(start[1]), float(start[2])),
        person=person,
        duration=duration,
        source=Path(source) if source is not None else None,
        description=" ".join(description.split()),
        others=others,
    )
    validate_scenario(scenario, source)
    return scenario


def parse_route(r: _Reader, data: Any, where: str) -> PersonRoute:
    """A walker's route block (``person`` or ``others[i]``): route, speed, pauses, start delay."""
    block = r.keys(data, _PERSON_KEYS, where)
    route = r.required(block, "route", f"{where}.route")
    if not isinstance(route, list) or len(route) < 1:
        raise r.fail(f"{where}.route must be a non-empty list of [x, y], got {_short(route)}")
    if len(route) > MAX_ROUTE_POINTS:
        raise r.fail(f"{where}.route has {len(route)} points, more than the limit of "
                     f"{MAX_ROUTE_POINTS}")
    waypoints = np.array([r.vector(p, 2, f"{where}.route[{i}]", "[x, y] in m")
                          for i, p in enumerate(route)], dtype=float).reshape(-1, 2)
    speed = r.number(block.get("speed", PersonConfig().speed), f"{where}.speed", positive=True,
                     limit=MAX_SPEED)
    delay = r.number(block.get("start_delay", 0.0), f"{where}.start_delay", nonnegative=True,
                     limit=MAX_DURATION)
    raw_pauses = r.sequence(block.get("pauses") or None, f"{where}.pauses",
                            " of {at, seconds}", MAX_PAUSES)
    pauses = []
    for i, p in enumerate(raw_pauses):
        at_where = f"{where}.pauses[{i}]"
        p = r.keys(p, _PAUSE_KEYS, at_where)
        at = r.integer(r.required(p, "at", f"{at_where}.at"), f"{at_where}.at")
        sec = r.number(r.required(p, "seconds", f"{at_where}.seconds"), f"{at_where}.seconds",
                       nonnegative=True, limit=MAX_DURATION)
        pauses.append(Pause(at, sec))
    return PersonRoute(waypoints, speed, tuple(pauses), delay)


def validate_scenario(
    scenario: Scenario,
    source: str | Path | None = None,
    robot_radius: float = ROBOT_RADIUS,
    person_radius: float = PERSON_RADIUS,
) -> None:
    """Check that a scenario is physically possible; raise :class:`ScenarioError` if not.

    Checks: positive speed and duration; pause indices inside the route; the robot start inside
    the map and at least ``robot_radius`` (m) from every obstacle; every route point inside the
    map and free; every route segment free of obstacle cells and with clearance at least
    ``person_radius`` (m) sampled every half cell along it (the swept person disc is clear).
    """
    r = _Reader(source if source is not None else scenario.source)
    if not 0 < scenario.duration <= MAX_DURATION:
        raise r.fail(f"duration must lie in (0, {MAX_DURATION:g}] s, got {scenario.duration:.6g}")
    grid = scenario.grid
    x0, x1, y0, y1 = grid.extent
    s = scenario.robot_start
    xy = np.array([s.x, s.y])
    if not (x0 <= s.x < x1 and y0 <= s.y < y1):
        raise r.fail(f"robot.start {_fmt(xy)} is outside the map "
                     f"(x in [{x0:.2f}, {x1:.2f}], y in [{y0:.2f}, {y1:.2f}])")
    if bool(grid.is_obstacle(xy)):
        raise r.fail(f"robot.start {_fmt(xy)} is inside an obstacle")
    c = float(grid.clearance(xy))
    if c < robot_radius:
        raise r.fail(f"robot.start {_fmt(xy)} is {c:.2f} m from an obstacle, closer than the "
                     f"robot radius {robot_radius:.2f} m")
    validate_route(r, grid, scenario.person, "person", person_radius)
    for i, other in enumerate(scenario.others):
        validate_route(r, grid, other, f"others[{i}]", person_radius)


def validate_route(r: _Reader, grid: OccupancyGrid, route: PersonRoute, where: str,
                   person_radius: float = PERSON_RADIUS) -> None:
    """Check one walker's route (``where``: ``person`` or ``others[i]``); raise if impossible."""
    wp = np.asarray(route.waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) == 0 or not np.isfinite(wp).all():
        raise r.fail(f"{where}.route must be a non-empty list of finite [x, y]")
    if not route.speed > 0:
        raise r.fail(f"{where}.speed must be positive, got {route.speed}")
    for i, p in enumerate(route.pauses):
        if not 0 <= p.at < len(wp):
            raise r.fail(f"{where}.pauses[{i}].at = {p.at} is out of range: the route has "
                         f"{len(wp)} points (valid 0..{len(wp) - 1})")
        if p.seconds < 0:
            raise r.fail(f"{where}.pauses[{i}].seconds must be non-negative, got {p.seconds}")
    x0, x1, y0, y1 = grid.extent
    for i, p in enumerate(wp):
        if not (x0 <= p[0] < x1 and y0 <= p[1] < y1):
            raise r.fail(f"{where}.route[{i}] {_fmt(p)} is outside the map")
        if bool(grid.is_obstacle(p)):
            raise r.fail(f"{where}.route[{i}] {_fmt(p)} is inside an obstacle")
    bad = route_segment_problem(grid, wp, person_radius, where)
    if bad is not None:
        raise r.fail(bad)


def route_segment_problem(
    grid: OccupancyGrid, waypoints: np.ndarray, radius: float = PERSON_RADIUS,
    where: str = "person",
) -> str | None:
    """The first route segment a disc of ``radius`` (m) cannot walk, as a message, or None.

    A segment fails when its centre line crosses an obstacle cell (``grid.line_of_sight``), or
    when the clearance sampled every half cell along it drops below ``radius``.
    """
    wp = np.asarray(waypoints, dtype=float)
    if len(wp) < 2:
        return None
    a, b = wp[:-1], wp[1:]
    sight = np.atleast_1d(grid.line_of_sight(a, b))
    step = 0.5 * grid.resolution
    for k in range(len(a)):
        seg = f"{where}.route segment {k} ({_fmt(a[k])} -> {_fmt(b[k])})"
        if not sight[k]:
            return f"{seg} passes through an obstacle"
        n = max(2, math.ceil(float(np.hypot(*(b[k] - a[k]))) / step) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = a[k] + t * (b[k] - a[k])
        clear = grid.clearance(pts)
        j = int(np.argmin(clear))
        if clear[j] < radius:
            return (f"{seg} passes {clear[j]:.2f} m from an obstacle at {_fmt(pts[j])}, "
                    f"closer than the person radius {radius:.2f} m")
    return None


def scenario_to_dict(scenario: Scenario, map_ref: str | Mapping[str, Any]) -> dict[str, Any]:
    """The YAML mapping of ``scenario`` with ``map`` set to ``map_ref`` (a path or inline map)."""
    s = scenario.robot_start
    person: dict[str, Any] = {
        "route": [[round(float(x), 4), round(float(y), 4)] for x, y in scenario.person.waypoints],
        "speed": float(scenario.person.speed),
    }
    if scenario.person.pauses:
        person["pauses"] = [{"at": int(p.at), "seconds": float(p.seconds)}
                            for p in scenario.person.pauses]
    if scenario.person.start_delay:
        person["start_delay"] = float(scenario.person.start_delay)
    others = [route_to_dict(o) for o in scenario.others]
    data: dict[str, Any] = {
        "name": scenario.name,
        "description": scenario.description,
        "map": map_ref if isinstance(map_ref, str) else dict(map_ref),
        "unknown_is_obstacle": bool(scenario.grid.unknown_is_obstacle),
        "robot": {"start": [round(float(s.x), 4), round(float(s.y), 4),
                            round(float(s.theta), 6)]},
        "person": person,
        "duration": float(scenario.duration),
    }
    if not data["description"]:
        del data["description"]
    if others:
        data["others"] = others
    return data


def route_to_dict(route: PersonRoute) -> dict[str, Any]:
    """The YAML mapping of one walker's route."""
    out: dict[str, Any] = {
        "route": [[round(float(x), 4), round(float(y), 4)] for x, y in route.waypoints],
        "speed": float(route.speed),
    }
    if route.pauses:
        out["pauses"] = [{"at": int(p.at), "seconds": float(p.seconds)} for p in route.pauses]
    if route.start_delay:
        out["start_delay"] = float(route.start_delay)
    return out
