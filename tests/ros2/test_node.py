"""The ROS 2 node without ROS: FollowerCore's tick logic, the missing-rclpy error, and
FollowerNode wired to a minimal stand-in of the rclpy API (topics, parameters, timer, stop)."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
import types
from types import SimpleNamespace as NS
from typing import ClassVar

import numpy as np
import pytest

import rldwa.ros2.node as node_mod
from rldwa.cli import main
from rldwa.control.follower import FollowerOutput
from rldwa.errors import RldwaError
from rldwa.ros2.node import RCLPY_MISSING, FollowerCore, extent_grid, make_follower
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement

HAVE_RCLPY = importlib.util.find_spec("rclpy") is not None


class StubFollower:
    """Records the inputs it is stepped with."""

    def __init__(self) -> None:
        self.inputs: list = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(self, inp):
        self.inputs.append(inp)
        return FollowerOutput(STOP, "stop", "stub")


def _scan(t: float, r: float = 4.0) -> LaserScan:
    return LaserScan(np.full(360, r), -math.pi, 2 * math.pi / 360, 0.15, 12.0, t)


def test_core_uses_latest_scan_and_odom_and_each_person_once() -> None:
    f = StubFollower()
    core = FollowerCore(f)  # type: ignore[arg-type]
    assert core.period == pytest.approx(0.05)
    core.on_scan(_scan(0.0, 3.0))
    core.on_scan(_scan(0.01, 5.0))
    core.on_odom(Odometry(0.0, 0.0, 0.0, stamp=0.0))
    core.on_odom(Odometry(1.0, 0.0, 0.0, stamp=0.02))
    core.on_person(PersonMeasurement(2.0, 0.0, 0.01))
    core.on_person(PersonMeasurement(2.5, 0.0, 0.03))
    core.tick(0.05)
    core.tick(0.10)
    a, b = f.inputs
    assert a.time == 0.05 and a.scan.ranges[0] == 5.0 and a.odom.x == 1.0
    assert a.person == PersonMeasurement(2.5, 0.0, 0.03)   # the newest since the last tick
    assert b.person is None                                 # consumed
    assert b.scan is a.scan and b.odom is a.odom            # held, however old


def test_core_resets_when_the_clock_jumps_back() -> None:
    f = StubFollower()
    core = FollowerCore(f)  # type: ignore[arg-type]
    core.on_odom(Odometry(0.0, 0.0, 0.0, stamp=99.9))
    core.on_scan(_scan(99.9))
    core.tick(100.0)
    core.tick(99.5)          # small jitter backwards: kept
    assert f.inputs[-1].odom is not None and f.resets == 1
    core.tick(3.0)           # bag looped / simulator reset
    assert f.resets == 2
    assert f.inputs[-1].odom is None and f.inputs[-1].scan is None


@pytest.mark.parametrize("rate", [0.0, -5.0, math.nan, math.inf])
def test_core_rejects_bad_rates(rate: float) -> None:
    with pytest.raises(RldwaError, match="control rate"):
        FollowerCore(StubFollower(), rate)  # type: ignore[arg-type]


def test_core_with_the_real_follower_stops_on_missing_and_stale_inputs() -> None:
    grid = extent_grid(np.zeros((1, 2)), margin=5.0)
    assert not grid.unknown_is_obstacle and not np.asarray(grid.obstacle_mask).any()
    core = FollowerCore(make_follower(grid, "omni-p"))
    out = core.tick(0.0)
    assert out.command == STOP and out.reason == "no odometry"
    core.on_odom(Odometry(0.0, 0.0, 0.0, stamp=0.0))
    core.on_scan(_scan(0.0))
    core.on_person(PersonMeasurement(2.5, 0.5, 0.0))
    out = core.tick(0.05)
    assert out.mode == "follow" and out.command.vx > 0.0 and out.command.omega > 0.0
    out = core.tick(1.0)
    assert out.command == STOP and "stale" in out.reason


def test_make_follower_errors() -> None:
    grid = extent_grid(np.zeros((1, 2)))
    with pytest.raises(RldwaError, match="unknown controller"):
        make_follower(grid, "omni-x")
    with pytest.raises(RldwaError):
        make_follower(grid, "omni-p", config="/nonexistent/params.yaml")
    with pytest.raises(RldwaError, match="no finite robot position"):
        extent_grid(np.array([[math.nan, 0.0]]))


def test_importing_the_package_needs_neither_rclpy_nor_rosbags() -> None:
    code = ("import sys, rldwa.ros2, rldwa.ros2.convert, rldwa.ros2.node, rldwa.ros2.replay; "
            "assert 'rclpy' not in sys.modules and 'rosbags' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.skipif(HAVE_RCLPY, reason="rclpy is installed")
def test_cli_ros2_without_rclpy(capsys) -> None:
    assert main(["ros2", "--controller", "omni-p"]) == 2
    err = capsys.readouterr().err
    assert err == f"rldwa: error: {RCLPY_MISSING}\n"


# ---------------------------------------------------------------------- a stand-in rclpy
class _Pub:
    def __init__(self) -> None:
        self.sent: list = []

    def publish(self, msg) -> None:
        if hasattr(msg, "linear"):  # a Twist: its six numbers
            self.sent.append((msg.linear.x, msg.linear.y, msg.linear.z,
                              msg.angular.x, msg.angular.y, msg.angular.z))
        else:
            self.sent.append(msg)


class _Node:
    overrides: ClassVar[dict] = {}

    def __init__(self, name: str, **kwargs) -> None:
        assert kwargs.get("automatically_declare_parameters_from_overrides") is True
        self.name = name
        self.params = dict(self.overrides)
        self.subs: dict = {}
        self.pubs: dict = {}
        self.timers: list = []
        self.clock_ns = 0
        self.destroyed = False
        self.logs: list[str] = []

    def declare_parameter(self, name, default):
        self.params.setdefault(name, default)
        return NS(value=self.params[name])

    def has_parameter(self, name) -> bool:
        return name in self.params

    def get_parameter(self, name):
        return NS(value=self.params[name])

    def get_parameters_by_prefix(self, prefix):
        return {k: NS(value=v) for k, v in self.params.items() if k.startswith(prefix)}

    def create_publisher(self, msg_type, topic, qos):
        assert (msg_type.__name__, topic) in {("Twist", "cmd_vel"),
                                              ("PointStamped", "person_estimate")}
        self.pubs[topic] = _Pub()
        return self.pubs[topic]

    def create_subscription(self, msg_type, topic, callback, qos):
        self.subs[topic] = (msg_type.__name__, callback)

    def create_timer(self, period, callback):
        self.timers.append((period, callback))

    def get_clock(self):
        return NS(now=lambda: NS(nanoseconds=self.clock_ns))

    def get_logger(self):
        return NS(info=self.logs.append)

    def destroy_node(self) -> None:
        self.destroyed = True


class Twist:
    def __init__(self) -> None:
        self.linear = NS(x=0.0, y=0.0, z=0.0)
        self.angular = NS(x=0.0, y=0.0, z=0.0)


class PointStamped:
    def __init__(self) -> None:
        self.header = NS(frame_id="", stamp=NS(sec=0, nanosec=0))
        self.point = NS(x=0.0, y=0.0, z=0.0)


def _fake_ros(monkeypatch, spin) -> NS:
    state = NS(init_args=None, shut=False, spin=spin)
    rclpy = types.ModuleType("rclpy")
    rclpy.init = lambda args=None, signal_handler_options=None: setattr(state, "init_args", args)
    rclpy.spin = lambda node: state.spin(node)
    rclpy.ok = lambda: not state.shut
    rclpy.shutdown = lambda: setattr(state, "shut", True)
    mods = {
        "rclpy": rclpy,
        "rclpy.node": NS(Node=_Node),
        "rclpy.qos": NS(qos_profile_sensor_data="sensor_data", QoSProfile=lambda **kw: kw,
                        DurabilityPolicy=NS(TRANSIENT_LOCAL="transient_local")),
        "tf2_msgs": NS(), "tf2_msgs.msg": NS(TFMessage=type("TFMessage", (), {})),
        "rclpy.signals": NS(SignalHandlerOptions=NS(NO="no")),
        "geometry_msgs": NS(), "nav_msgs": NS(), "sensor_msgs": NS(),
        "geometry_msgs.msg": NS(Twist=Twist, PointStamped=PointStamped),
        "nav_msgs.msg": NS(Odometry=type("Odometry", (), {})),
        "sensor_msgs.msg": NS(LaserScan=type("LaserScan", (), {}),
                              Image=type("Image", (), {}), CameraInfo=type("CameraInfo", (), {})),
    }
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    monkeypatch.setattr(node_mod, "_NODE_CLASS", None)
    return state


@pytest.mark.parametrize("controller", ["omni-p", "diff"])
def test_node_follows_stops_when_stale_and_on_shutdown(monkeypatch, controller) -> None:
    pytest.importorskip("rosbags")
    from _rosbag_tools import odom_msg, person_msg, record_run, scan_msg, tf_msg
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    rec = record_run("s1-u-path", seconds=3.0, seed=1)
    seen: dict = {}

    def spin(node) -> None:
        seen["node"] = node
        assert set(node.subs) == {"scan", "odom", "person", "/tf", "/tf_static"}
        assert node.subs["/tf_static"][0] == "TFMessage"
        assert node.subs["scan"][0] == "LaserScan" and node.subs["person"][0] == "PointStamped"
        (period, timer), = node.timers
        assert period == pytest.approx(0.05)
        node.subs["/tf_static"][1](tf_msg(ts, [("base_link", "base_laser", 0.0, (0, 0, 0))]))
        for k, t in enumerate(rec.times):  # sensors stamped on the node's clock
            node.clock_ns = round(t * 1e9)
            node.subs["scan"][1](scan_msg(ts, rec.scans[k]))
            node.subs["odom"][1](odom_msg(ts, rec.odoms[k]))
            if rec.persons[k] is not None:
                node.subs["person"][1](person_msg(ts, rec.persons[k]))
            timer()
        seen["moving"] = len(node.pubs["cmd_vel"].sent)
        node.clock_ns += 2_000_000_000  # sensors went quiet
        timer()
        node.clock_ns += 50_000_000
        timer()
        raise KeyboardInterrupt

    state = _fake_ros(monkeypatch, spin)
    _Node.overrides = {"controller": controller, "follow.truncate_distance": 0.9}
    try:
        assert node_mod.run_node(None, "omni-p", ros_args=["--ros-args", "-p", "x:=1"]) == 0
    finally:
        _Node.overrides = {}
    node = seen["node"]
    assert node.core.follower.drive == ("diff" if controller == "diff" else "omni")
    assert node.core.follower.config.follow.truncate_distance == 0.9  # a config parameter
    sent = np.array(node.pubs["cmd_vel"].sent)
    n = seen["moving"]
    assert n == len(rec.times) and len(sent) == n + 3
    assert np.isfinite(sent).all() and (sent[:, [2, 3, 4]] == 0.0).all()
    assert np.mean(sent[10:n, 0] > 0.0) > 0.9            # drives toward the person
    if controller == "diff":
        assert (sent[:, 1] == 0.0).all()
    assert (sent[n:n + 2] == 0.0).all()                  # stale -> zero
    assert (sent[n + 2] == 0.0).all()                    # shutdown -> zero
    assert sum("stale" in line for line in node.logs) == 1   # logged once, not every tick
    assert node.destroyed and state.shut
    assert state.init_args == ["rldwa", "--ros-args", "-p", "x:=1"]


def test_node_camera_topics_find_the_person_and_drive_to_them(monkeypatch, tmp_path) -> None:
    """``camera_topics:=true``: colour + aligned depth + camera_info in, the person out on
    ``person_estimate`` (base frame, capture stamp) and the follower drives toward them."""
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    import realframes as F
    from rldwa.perception.pose import register_backend

    register_backend("oracle", F.Oracle)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    bag = F.write_camera_bag(tmp_path / "bag", n=20, rate=10.0, t0=100.0)
    seen: dict = {}

    def spin(node) -> None:
        seen["node"] = node
        cam = {"camera/color/image_raw", "camera/aligned_depth_to_color/image_raw",
               "camera/color/camera_info"}
        assert cam <= set(node.subs)
        (_, timer), = node.timers
        next_tick = 100.0
        with Reader(bag) as reader:
            for conn, t_ns, raw in reader.messages():
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                node.clock_ns = t_ns
                while next_tick <= t_ns * 1e-9:
                    timer()
                    next_tick += 0.05
                node.subs[conn.topic.lstrip("/")][1](msg)
        raise KeyboardInterrupt

    _fake_ros(monkeypatch, spin)
    _Node.overrides = {"controller": "omni-p", "camera_topics": True, "pose_backend": "oracle"}
    try:
        assert node_mod.run_node(None, "omni-p") == 0
    finally:
        _Node.overrides = {}
    node = seen["node"]
    est = node.pubs["person_estimate"].sent
    assert len(est) >= 15  # one per colour frame once camera_info and depth have arrived
    ex, ey = F.expected_position(2.0)
    for m in est:
        assert m.header.frame_id == "base_link"
        assert abs(m.point.x - ex) < 0.03 and abs(m.point.y - ey) < 0.08
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in est]
    assert all(abs((s - 100.001) * 10 - round((s - 100.001) * 10)) < 1e-3 for s in stamps)
    sent = np.array(node.pubs["cmd_vel"].sent)
    late = sent[len(sent) // 2:-1]  # the last one is the stop on shutdown
    assert (late[:, 0] > 0.05).all() and (late[:, 5] > 0.0).all()  # forward, turning left
    assert (sent[-1] == 0.0).all()


def test_core_hands_the_raw_odometry_as_the_local_frame_when_planning_in_the_map() -> None:
    from rldwa.geometry import Pose2D
    from rldwa.ros2.core import FrameNames

    f = StubFollower()
    core = FollowerCore(f, frames=FrameNames(world="map"),  # type: ignore[arg-type]
                        initial_pose=Pose2D(5.0, 2.0, math.pi / 2))
    core.on_odom(Odometry(1.0, 0.0, 0.0, stamp=0.0), "odom", "base_link")
    core.on_scan(_scan(0.0))
    core.tick(0.05)
    inp = f.inputs[-1]
    assert (inp.odom.x, inp.odom.y) == pytest.approx((5.0, 2.0))  # placed in the map
    assert inp.local is not None and (inp.local.x, inp.local.y) == (1.0, 0.0)  # as measured
    g = StubFollower()
    plain = FollowerCore(g)  # type: ignore[arg-type]
    plain.on_odom(Odometry(1.0, 0.0, 0.0, stamp=0.0))
    plain.tick(0.05)
    assert g.inputs[-1].local is None  # planning in odom: the odometry is continuous already
