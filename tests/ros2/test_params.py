"""The ros__parameters YAML, the launch file and package.xml of the ROS 2 package."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from rldwa.cli import main
from rldwa.errors import ConfigError
from rldwa.ros2.params import NODE_NAME, NodeSettings, flatten, load_ros_params, node_settings

PKG = Path(__file__).resolve().parents[2] / "ros" / "rldwa_ros"


def test_shipped_params_file_parses_into_settings_and_config() -> None:
    params = load_ros_params(PKG / "config" / "follower.yaml")
    assert params["controller"] == "omni-rl" and params["follow.truncate_distance"] == 1.0
    settings, cfg = node_settings(params)
    assert settings.world_frame == "odom" and settings.rate == 20.0 and settings.pose is None
    assert cfg.robot.max_vx == 0.6 and cfg.dwa.vy_samples == 5


def test_params_override_and_errors(tmp_path) -> None:
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    controller: diff\n    initial_pose: [1.0, 2.0, 0.5]"
                 "\n    follow: {truncate_distance: 0.7}\n")
    settings, cfg = node_settings(load_ros_params(f))
    assert settings.controller == "diff" and settings.pose == (1.0, 2.0, 0.5)
    assert cfg.follow.truncate_distance == 0.7
    assert flatten({"a": {"b": {"c": 1}}, "d": 2}) == {"a.b.c": 1, "d": 2}
    with pytest.raises(ConfigError, match="unknown parameter 'colour'"):
        node_settings({"colour": "red"})
    with pytest.raises(ConfigError, match="initial_pose must be"):
        node_settings({"initial_pose": [1.0, 2.0]})
    with pytest.raises(ConfigError, match="rate must be a positive"):
        node_settings({"rate": -1.0})
    with pytest.raises(ConfigError):
        node_settings({"follow.no_such_field": 1.0})
    f.write_text("other_node:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match=f"no '{NODE_NAME}: ros__parameters:'"):
        load_ros_params(f)
    assert node_settings({"use_sim_time": True})[0] == NodeSettings()


def test_cli_ros2_checks_the_params_file_first(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"{NODE_NAME}:\n  ros__parameters:\n    controler: omni-p\n")
    assert main(["ros2", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown parameter 'controler'" in err


def test_package_xml_and_setup_fit_a_colcon_workspace() -> None:
    root = ET.parse(PKG / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "rldwa_ros"
    assert root.find("export").findtext("build_type") == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "geometry_msgs", "nav_msgs", "sensor_msgs", "tf2_msgs"} <= deps
    assert (PKG / "resource" / "rldwa_ros").exists()
    setup = (PKG / "setup.py").read_text()
    assert "follower = {PACKAGE}.follower:main" in setup and 'PACKAGE = "rldwa_ros"' in setup
    ast.parse(setup)


def test_launch_file_declares_the_node() -> None:
    tree = ast.parse((PKG / "launch" / "follower.launch.py").read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    calls = {n.func.id: n for n in ast.walk(tree)
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    node = calls["Node"]
    kw = {k.arg: k.value for k in node.keywords}
    assert ast.literal_eval(kw["package"]) == "rldwa_ros"
    assert ast.literal_eval(kw["executable"]) == "follower"
    assert ast.literal_eval(kw["name"]) == NODE_NAME
