"""Config: defaults, YAML merging, validation with clear errors."""

from __future__ import annotations

import math
from pathlib import Path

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
