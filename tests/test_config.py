"""Config: defaults, YAML merging, validation with clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rldwa.config import Config, config_to_dict, load_config, merge_config
from rldwa.errors import ConfigError


def test_defaults_follow_design() -> None:
    c = Config()
    assert (c.robot.radius, c.robot.max_vx, c.robot.max_omega) == (0.22, 0.6, 1.5)
    assert (c.lidar.beams, c.lidar.range_min, c.lidar.range_max) == (360, 0.15, 12.0)
    assert math.degrees(c.camera.hfov) == pytest.approx(54.98, abs=0.1)
    assert c.follow.truncate_distance == 1.0 and c.follow.detection_timeout == 2.0
    assert (c.dwa.vx_samples, c.dwa.vy_samples, c.dwa.vtheta_samples) == (20, 5, 20)
    assert c.sim.dt == 0.05


def test_yaml_merge_keeps_other_defaults(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("robot:\n  max_vx: 0.4\ndwa:\n  sim_time: 2\n")
    c = load_config(p)
    assert c.robot.max_vx == 0.4 and c.robot.max_vy == 0.6
    assert c.dwa.sim_time == 2.0 and isinstance(c.dwa.sim_time, float)
    assert config_to_dict(c)["robot"]["max_vx"] == 0.4


def test_unknown_key_names_it_and_suggests() -> None:
    with pytest.raises(
        ConfigError, match=r"unknown key 'robot.max_omgea' \(did you mean 'max_omega'\?\)"
    ):
        merge_config(Config(), {"robot": {"max_omgea": 1.0}})
    with pytest.raises(ConfigError, match=r"unknown key 'lidr'.*'lidar'"):
        merge_config(Config(), {"lidr": {}})


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ({"robot": {"radius": -1}}, "robot.radius must be a positive number"),
        ({"robot": {"radius": "big"}}, "robot.radius must be a number"),
        ({"lidar": {"beams": 2.5}}, "lidar.beams must be an integer"),
        ({"lidar": {"range_min": 20}}, "range_min must be below"),
        ({"sim": {"perception": "magic"}}, "sim.perception"),
        ({"robot": 3}, "robot must be a mapping"),
        ({"camera": {"min_pose_score": 1.5}}, r"camera.min_pose_score must lie in \[0, 1\]"),
    ],
)
def test_bad_values(override: dict, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        merge_config(Config(), override)


def test_missing_and_broken_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path / "nope.yaml")
    (tmp_path / "bad.yaml").write_text("robot: [unclosed\n")
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "bad.yaml")


def test_target_and_navigation_groups_reach_the_stack() -> None:
    from rldwa.control.follower import PersonFollower
    from rldwa.world.grid import OccupancyGrid

    cfg = load_config({"target": {"alpha": 0.3, "gate": 2.0},
                       "navigation": {"replan_goal_shift": 0.25, "settle_time": 1.0}})
    f = PersonFollower(OccupancyGrid.empty((3.0, 3.0), 0.1), cfg)
    assert (f.target.alpha, f.target.beta, f.target.gate) == (0.3, 0.1, 2.0)
    assert f.navigator.config.navigation.replan_goal_shift == 0.25
    with pytest.raises(ConfigError, match="did you mean 'rotate_gain'"):
        load_config({"navigation": {"rotate_gian": 2.0}})
    with pytest.raises(ConfigError, match=r"target\.alpha"):
        load_config({"target": {"alpha": 1.5}})


def test_settle_time_ends_the_run() -> None:
    """The end-of-run settling comes from ``navigation``: a longer wait, a longer run."""
    from rldwa.geometry import Pose2D
    from rldwa.sim.simulator import Simulator
    from rldwa.types import Command
    from rldwa.world.grid import OccupancyGrid
    from rldwa.world.scenario import PersonRoute, Scenario

    grid = OccupancyGrid.empty((6.0, 4.0), 0.05)
    sc = Scenario("still", grid, Pose2D(1.0, 2.0, 0.0),
                  PersonRoute(np.array([[3.0, 2.0], [3.5, 2.0]]), 0.5), duration=30.0)
    steps = []
    for settle in (0.5, 1.5):
        sim = Simulator(sc, merge_config(Config(), {"navigation": {"settle_time": settle},
                                                    "sim": {"perception": "ideal"}}),
                        rng=np.random.default_rng(0))
        n = 0
        while not sim.done:
            sim.step(Command())
            n += 1
        steps.append(n)
    assert steps[1] - steps[0] == 20  # 1 s more at 20 Hz
