"""Scenario files: loading, validation errors and the four paper scenarios' geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from rldwa.config import PersonConfig, RobotConfig
from rldwa.errors import ScenarioError
from rldwa.world.registry import list_scenarios, load_scenario, save_scenario
from rldwa.world.scenario import Scenario
from rldwa.world.schema import route_segment_problem, scenario_from_dict

PAPER = ("s1-u-path", "s2-narrow", "s3-clutter", "s4-wall")


def _box(**over) -> dict:
    """A valid 6 x 4 m room with a 1 m block in the middle; ``over`` replaces top-level keys."""
    data = {
        "name": "box",
        "map": {
            "size": [6.0, 4.0],
            "resolution": 0.05,
            "obstacles": [
                {"wall": [[0.05, 0.05], [5.95, 0.05]], "thickness": 0.1},
                {"wall": [[5.95, 0.05], [5.95, 3.95]], "thickness": 0.1},
                {"wall": [[5.95, 3.95], [0.05, 3.95]], "thickness": 0.1},
                {"wall": [[0.05, 3.95], [0.05, 0.05]], "thickness": 0.1},
                {"rect": [2.5, 1.5, 3.5, 2.5]},
            ],
        },
        "robot": {"start": [0.8, 0.8, 0.0]},
        "person": {"route": [[1.5, 0.8], [5.0, 0.8], [5.0, 3.2], [1.0, 3.2]], "speed": 0.5,
                   "pauses": [{"at": 2, "seconds": 1.5}]},
        "duration": 40,
    }
    data.update(over)
    return data


def _write(tmp_path: Path, data: dict, name: str = "scen.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _error(tmp_path: Path, data: dict) -> str:
    path = _write(tmp_path, data)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(path) in msg
    return msg


def _walkable(sc: Scenario, radius: float) -> bool:
    return route_segment_problem(sc.grid, sc.person.waypoints, radius) is None


# ---------------------------------------------------------------------- valid files
def test_valid_file_loads_with_its_fields(tmp_path: Path) -> None:
    sc = load_scenario(_write(tmp_path, _box()))
    assert sc.name == "box"
    assert sc.grid.shape == (80, 120)
    assert sc.person.waypoints.shape == (4, 2)
    assert sc.person.pauses[0].at == 2 and sc.person.pauses[0].seconds == 1.5
    assert sc.person.length == pytest.approx(3.5 + 2.4 + 4.0)
    assert sc.robot_start.theta == 0.0
    assert sc.duration == 40.0
    assert sc.source == tmp_path / "scen.yaml"
    assert sc.grid.is_obstacle(np.array([3.0, 2.0]))


def test_from_dict_without_a_file() -> None:
    sc = scenario_from_dict(_box())
    assert sc.source is None and sc.name == "box"
    with pytest.raises(ScenarioError, match=r"^scenario: missing required field name$"):
        scenario_from_dict({k: v for k, v in _box().items() if k != "name"})


def test_unknown_is_obstacle_override(tmp_path: Path) -> None:
    path = _write(tmp_path, _box(unknown_is_obstacle=True))
    assert load_scenario(path).grid.unknown_is_obstacle
    assert not load_scenario(path, unknown_is_obstacle=False).grid.unknown_is_obstacle


def test_save_load_round_trip(tmp_path: Path) -> None:
    sc = load_scenario("s2-narrow")
    out = save_scenario(sc, tmp_path / "sub" / "copy.yaml")
    back = load_scenario(out)
    assert np.array_equal(back.grid.data, sc.grid.data)
    assert np.allclose(back.person.waypoints, sc.person.waypoints)
    assert back.person.pauses == sc.person.pauses
    assert back.robot_start.x == pytest.approx(sc.robot_start.x)
    assert back.duration == sc.duration


def test_map_server_map_scenario(tmp_path: Path, shared_dir: Path) -> None:
    maps = shared_dir / "maps" / "small_house.yaml"
    if not maps.exists():
        pytest.skip("small_house map is absent")
    # find two free points in the real map with enough clearance and a clear segment
    from rldwa.world.grid import OccupancyGrid

    grid = OccupancyGrid.from_yaml(maps)
    edt = grid.distance_field()
    rows, cols = np.nonzero(edt > 0.8)
    pts = grid.cell_to_world(rows, cols)
    a = pts[len(pts) // 2]
    d = np.hypot(*(pts - a).T)
    near = pts[(d > 1.0) & (d < 1.6)]
    b = next(p for p in near if grid.line_of_sight(a, p) and grid.clearance(
        a + np.linspace(0, 1, 50)[:, None] * (p - a)).min() > 0.3)
    folder = tmp_path / "scenarios"
    folder.mkdir()
    # the scenario sits in tmp/scenarios and names ../shared/maps/small_house.yaml
    (tmp_path / "shared").symlink_to(shared_dir)
    rel = Path("..") / "shared" / "maps" / "small_house.yaml"
    path = _write(folder, {
        "name": "house",
        "map": str(rel),
        "robot": {"start": [float(a[0]), float(a[1]), 0.0]},
        "person": {"route": [a.tolist(), b.tolist()]},
        "duration": 20,
    })
    sc = load_scenario(path)
    assert sc.grid.shape == (500, 500)
    assert sc.grid.origin == (-12.5, -12.5)


def test_map_server_map_relative_to_the_file(tmp_path: Path, box_world) -> None:
    (tmp_path / "maps").mkdir()
    box_world.to_yaml(tmp_path / "maps" / "box.yaml")
    folder = tmp_path / "scenarios"
    folder.mkdir()
    data = _box(map="../maps/box.yaml")
    sc = load_scenario(_write(folder, data))
    assert np.array_equal(sc.grid.data, box_world.data)


# ---------------------------------------------------------------------- malformed files
def test_unknown_key_suggests_nearest(tmp_path: Path) -> None:
    msg = _error(tmp_path, {**_box(), "persn": {}})
    assert "unknown key 'persn'" in msg and "did you mean 'person'" in msg


def test_unknown_nested_key_suggests_nearest(tmp_path: Path) -> None:
    data = _box()
    data["person"]["sped"] = 0.5
    msg = _error(tmp_path, data)
    assert "'sped'" in msg and "person" in msg and "did you mean 'speed'" in msg


def test_unknown_obstacle_kind(tmp_path: Path) -> None:
    data = _box()
    data["map"]["obstacles"].append({"rectangle": [0, 0, 1, 1]})
    msg = _error(tmp_path, data)
    assert "map.obstacles[5]" in msg and "did you mean 'rect'" in msg


def test_missing_required_field(tmp_path: Path) -> None:
    data = _box()
    del data["robot"]
    assert "missing required field robot" in _error(tmp_path, data)
    data = _box()
    del data["person"]["route"]
    assert "missing required field person.route" in _error(tmp_path, data)


def test_wrong_types(tmp_path: Path) -> None:
    assert "robot.start must be [x, y, theta]" in _error(
        tmp_path, _box(robot={"start": [1.0, 1.0]}))
    data = _box()
    data["person"]["speed"] = "fast"
    assert "person.speed must be a number" in _error(tmp_path, data)
    assert "duration must be a number" in _error(tmp_path, _box(duration=[1]))


def test_route_through_wall(tmp_path: Path) -> None:
    data = _box()
    data["person"]["route"] = [[1.5, 2.0], [4.5, 2.0]]  # straight through the block
    data["person"]["pauses"] = []
    msg = _error(tmp_path, data)
    assert "person.route segment 0 ([1.50, 2.00] -> [4.50, 2.00]) passes through an obstacle" \
        in msg


def test_route_grazing_a_wall_is_too_close(tmp_path: Path) -> None:
    data = _box()
    # 0.1 m above the block's top edge: the centre line is free, the person's disc is not
    data["person"]["route"] = [[1.5, 2.6], [4.5, 2.6]]
    data["person"]["pauses"] = []
    msg = _error(tmp_path, data)
    assert "segment 0" in msg and "closer than the person radius" in msg


def test_route_point_inside_obstacle(tmp_path: Path) -> None:
    data = _box()
    data["person"]["route"][1] = [3.0, 2.0]
    assert "person.route[1] [3.00, 2.00] is inside an obstacle" in _error(tmp_path, data)


def test_start_inside_obstacle(tmp_path: Path) -> None:
    msg = _error(tmp_path, _box(robot={"start": [3.0, 2.0, 0.0]}))
    assert "robot.start [3.00, 2.00] is inside an obstacle" in msg


def test_start_closer_than_robot_radius(tmp_path: Path) -> None:
    r = RobotConfig().radius
    msg = _error(tmp_path, _box(robot={"start": [2.5 - 0.5 * r, 2.0, 0.0]}))
    assert "closer than the robot radius 0.22 m" in msg


def test_missing_map_file(tmp_path: Path) -> None:
    msg = _error(tmp_path, _box(map="nowhere/map.yaml"))
    assert "map file not found" in msg and "nowhere" in msg


def test_bad_pause_index(tmp_path: Path) -> None:
    data = _box()
    data["person"]["pauses"] = [{"at": 7, "seconds": 1.0}]
    assert "person.pauses[0].at = 7 is out of range" in _error(tmp_path, data)


@pytest.mark.parametrize(("field", "value"), [("speed", -0.5), ("speed", 0.0)])
def test_non_positive_speed(tmp_path: Path, field: str, value: float) -> None:
    data = _box()
    data["person"][field] = value
    assert f"person.{field} must be positive" in _error(tmp_path, data)


def test_non_positive_duration(tmp_path: Path) -> None:
    assert "duration must be positive" in _error(tmp_path, _box(duration=0))


def test_not_yaml_and_not_a_mapping(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="must be a mapping"):
        load_scenario(p)


def test_unknown_name_lists_valid_names() -> None:
    with pytest.raises(ScenarioError) as exc:
        load_scenario("s1-upath")
    msg = str(exc.value)
    assert "did you mean 's1-u-path'" in msg
    for name in (*PAPER, "random"):
        assert name in msg


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.yaml")


# ---------------------------------------------------------------------- paper scenarios
def test_the_four_paper_scenarios_are_listed() -> None:
    assert set(PAPER) <= set(list_scenarios())


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenario_is_valid(name: str) -> None:
    sc = load_scenario(name)
    assert sc.name == name and sc.description
    w, h = sc.grid.size_m
    assert 8.0 <= w <= 14.0 and 6.0 <= h <= 10.0
    assert sc.grid.resolution == 0.05
    # walkable by the person, and with room for the following robot (>= 0.45 m clearance)
    assert _walkable(sc, PersonConfig().radius)
    assert _walkable(sc, 0.45)
    assert 30.0 <= sc.person.walk_time <= 90.0
    assert sc.duration >= sc.person.walk_time
    start = np.array([sc.robot_start.x, sc.robot_start.y])
    assert float(sc.grid.clearance(start)) >= 0.4
    # ~1.5 m behind the person, facing them, in sight
    p0 = sc.person.waypoints[0]
    assert 1.2 <= float(np.hypot(*(p0 - start))) <= 2.0
    bearing = math.atan2(p0[1] - start[1], p0[0] - start[0])
    assert abs(math.remainder(bearing - sc.robot_start.theta, 2 * math.pi)) < 0.2
    assert sc.grid.line_of_sight(start, p0)


def _route_samples(sc: Scenario, step: float = 0.1) -> np.ndarray:
    wp = sc.person.waypoints
    out = [wp[0]]
    for k in range(len(wp) - 1):
        a, b = wp[k], wp[k + 1]
        n = max(1, math.ceil(np.hypot(*(b - a)) / step))
        out.extend(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.asarray(out)


def test_s4_wall_hides_the_person_from_the_start_area() -> None:
    sc = load_scenario("s4-wall")
    pts = _route_samples(sc)
    s = sc.robot_start
    area = np.array([[s.x, s.y]]) + 0.3 * np.array(
        [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], dtype=float)
    seen = np.array([[bool(sc.grid.line_of_sight(a, p)) for p in pts] for a in area])
    assert seen[:, 0].all()  # the route starts in view
    hidden = ~seen.any(axis=0)  # hidden from the whole start area
    assert hidden.sum() * 0.1 >= 5.0  # several metres of the route are behind the wall
    # and the wall itself is what hides it: without the L the whole route is visible
    from rldwa.world.grid import OccupancyGrid

    open_grid = OccupancyGrid.empty(sc.grid.size_m, sc.grid.resolution)
    assert all(open_grid.line_of_sight(area[0], p) for p in pts[hidden])


def test_s2_narrow_has_passages_about_one_metre_wide() -> None:
    sc = load_scenario("s2-narrow")
    clear = sc.grid.clearance(_route_samples(sc, 0.05))
    # the route threads gaps where obstacles lie ~0.5 m on both sides
    assert 0.4 <= clear.min() <= 0.55
