"""Replaying the two real recordings in ../shared/bags with a person topic the test writes.

- ``turtlebot3_walker``: a Gazebo TurtleBot3 rosbag2 (scan in ``base_scan``, 0.064 m behind
  ``base_link``; ``odom -> base_footprint`` on /tf; simulation-time stamps);
- ``leg_tracker_demo_stationary.bag``: a real Hokuyo in a ROS 1 bag (REP 117 +inf and NaN).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rldwa.cli import main
from rldwa.geometry import Pose2D
from rldwa.ros2.bagread import read_bag, stamp_hint
from rldwa.ros2.convert import seconds_to_stamp
from rldwa.ros2.core import FollowerCore
from rldwa.ros2.node import extent_grid, make_follower
from rldwa.ros2.replay import replay_bag


@pytest.fixture
def bags(shared_dir: Path) -> Path:
    d = shared_dir / "bags"
    if not (d / "turtlebot3_walker").is_dir():
        pytest.skip("../shared/bags is absent")
    return d


def _raw_tf(path: Path) -> tuple[list[tuple[int, object]], dict]:
    """(recording ns, odom -> base_footprint pose) of /tf and the /tf_static edges, raw."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from rldwa.ros2.convert import quaternion_to_yaw

    dyn, static = [], {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        conns = [c for c in r.connections if c.topic in ("/tf", "/tf_static")]
        for conn, t, raw in r.messages(connections=conns):
            for tf in r.deserialize(raw, conn.msgtype).transforms:
                tr, q = tf.transform.translation, tf.transform.rotation
                pose = Pose2D(tr.x, tr.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
                if conn.topic == "/tf_static":
                    static[tf.child_frame_id] = (tf.header.frame_id, pose)
                elif tf.child_frame_id == "base_footprint":
                    dyn.append((t, pose))
    return dyn, static


def _person_bag(path: Path, items: list[tuple[int, float, float, str]], ros1: bool = False
                ) -> Path:
    """A bag with /person (PointStamped) at recording ns = header stamp."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = ts.types
    if ros1:
        from rosbags.rosbag1 import Writer

        writer, ser = Writer(path), ts.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer, ser = Writer(path, version=8, storage_plugin=StoragePlugin.MCAP), ts.serialize_cdr
    typ = "geometry_msgs/msg/PointStamped"
    with writer as w:
        c = w.add_connection("/person", typ, typestore=ts)
        for t_ns, x, y, frame in items:
            sec, nsec = seconds_to_stamp(t_ns * 1e-9)
            hdr = {"stamp": T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                   "frame_id": frame}
            if ros1:
                hdr["seq"] = 0
            msg = T[typ](header=T["std_msgs/msg/Header"](**hdr),
                         point=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0))
            w.write(c, t_ns, ser(msg, typ))
    return path


def test_turtlebot_scan_points_land_where_tf_says(bags) -> None:
    src = bags / "turtlebot3_walker"
    msgs = read_bag(src, restamp=True)
    assert msgs.counts["scan"] == 102 and msgs.counts["person"] == 0
    _, static = _raw_tf(src)
    assert static["base_scan"][0] == "base_link" and static["base_link"][0] == "base_footprint"
    laser = static["base_link"][1].compose(static["base_scan"][1])  # base_scan in base_footprint
    assert laser.x == pytest.approx(-0.064)
    core = FollowerCore(make_follower(extent_grid(msgs.positions()), "omni-p"))
    checked = 0
    for _, kind, p in msgs.events:
        if kind == "tf_static":
            core.on_tf(p[0], static=True)
        elif kind == "odom":
            core.on_odom(*p)
        elif kind == "scan" and checked < 10:
            core.on_scan(*p)
            core.tick(p[0].stamp)
            if core.scan is None:  # the first scan is recorded before /tf_static
                continue
            assert core.scan.stamp == p[0].stamp
            got = core.scan.points()
            want = laser.transform_points(p[0].points())
            naive = p[0].points()  # the scanner taken at the base centre
            half = math.pi / len(core.scan.ranges)  # half a virtual beam, rad
            # every virtual point is a true return, moved by at most half a beam of bearing
            d = np.array([np.hypot(*(want - q).T).min() for q in got])
            assert np.all(d <= np.hypot(got[:, 0], got[:, 1]) * half + 1e-6), d.max()
            # and nearly every return is kept (a bin keeps its nearest of ~1)
            assert len(got) >= 0.9 * len(want)
            dn = np.array([np.hypot(*(naive - q).T).min() for q in got])
            assert np.median(dn) > 0.03 > 10 * d.max()  # without TF the points are cm off
            checked += 1
    assert checked == 10


def _odom_and_base_link_persons(src: Path) -> tuple[list, list]:
    """A person standing 2 m ahead of the robot's start, as odom and as base_link points,
    stamped at the /tf samples of odom -> base_footprint (exact transforms)."""
    dyn, static = _raw_tf(src)
    foot_link = static["base_link"][1]  # base_link in base_footprint
    goal = dyn[0][1].compose(Pose2D(2.0, 0.3, 0.0))
    in_odom, in_base = [], []
    for t_ns, pose in dyn[::3]:
        base_link = pose.compose(foot_link)
        local = base_link.to_local([[goal.x, goal.y]])[0]
        in_odom.append((t_ns, goal.x, goal.y, "odom"))
        in_base.append((t_ns, float(local[0]), float(local[1]), "base_link"))
    return in_odom, in_base


def test_turtlebot_person_in_base_link_gives_the_odom_commands(bags, tmp_path) -> None:
    src = bags / "turtlebot3_walker"
    in_odom, in_base = _odom_and_base_link_persons(src)
    a = _person_bag(tmp_path / "p_odom", in_odom)
    b = _person_bag(tmp_path / "p_base", in_base)
    ra = replay_bag([src, a], controller="omni-p", restamp=True)
    rb = replay_bag([src, b], controller="omni-p", restamp=True)
    ca = np.array([[r.vx, r.vy, r.omega] for r in ra])
    cb = np.array([[r.vx, r.vy, r.omega] for r in rb])
    assert len(ra) == len(rb) > 500
    assert sum(r.mode == "follow" for r in ra) > 0.8 * len(ra)
    assert np.abs(ca).max() > 0.05  # it moves
    # the person estimate is the same (to rounding): so are the heading commands and modes
    np.testing.assert_allclose(cb[:, 2], ca[:, 2], atol=1e-9)
    assert [r.mode for r in ra] == [r.mode for r in rb]
    # (vx, vy): the DWA's choice flips between near-tied samples on 1e-15 m differences of
    # the goal (measured: 62 % of ticks identical, mean |difference| 0.005 m/s)
    assert np.abs(cb[:, :2] - ca[:, :2]).mean() < 0.01
    # the same points read as odom coordinates are a different person: other commands
    wrong = [(t, x, y, "odom") for t, x, y, _ in in_base]
    rc = replay_bag([src, _person_bag(tmp_path / "p_wrong", wrong)], controller="omni-p",
                    restamp=True)
    assert np.abs(np.array([r.omega for r in rc]) - ca[:, 2]).max() > 0.1


def test_turtlebot_simulation_time_is_detected_and_exits_3(bags, capsys) -> None:
    src = bags / "turtlebot3_walker"
    hint = stamp_hint(read_bag(src), restamp=False)
    assert "simulation time" in hint and "--restamp" in hint
    assert main(["replay", str(src), "--controller", "omni-p"]) == 3
    err = capsys.readouterr().err
    assert "every one of the" in err and "--restamp" in err and "Traceback" not in err
    assert main(["replay", str(src), "--controller", "omni-p", "--restamp"]) == 0
    err = capsys.readouterr().err
    assert "no person topic" in err and "open loop" in err and "search: person never seen" in err


def test_turtlebot_with_a_map_needs_map_to_odom(bags, tmp_path, capsys) -> None:
    src = bags / "turtlebot3_walker"
    yaml_path = tmp_path / "m.yaml"
    (tmp_path / "m.pgm").write_bytes(b"P5\n100 100\n255\n" + bytes([254]) * 10000)
    yaml_path.write_text("image: m.pgm\nresolution: 0.1\norigin: [-5.0, -5.0, 0.0]\n"
                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert main(["replay", str(src), "--map", str(yaml_path), "--restamp"]) == 2
    err = capsys.readouterr().err
    assert "no transform map -> odom" in err and "--initial-pose" in err
    code = main(["replay", str(src), "--map", str(yaml_path), "--restamp", "--controller",
                 "omni-p", "--initial-pose", "0,0,0", "--out", str(tmp_path / "c.csv")])
    assert code == 0
    assert "start_blocked" not in (tmp_path / "c.csv").read_text()


def test_hokuyo_ros1_bag_rep117_and_a_person(bags, tmp_path) -> None:
    src = bags / "leg_tracker_demo_stationary.bag"
    msgs = read_bag(src)
    assert msgs.counts["scan"] == 1265 and msgs.counts["odom"] == 0
    ranges = np.concatenate([p[0].ranges for _, k, p in msgs.events if k == "scan"])
    assert np.isposinf(ranges).mean() > 0.5 and np.isnan(ranges).sum() > 1000
    t0 = msgs.events[0][0]
    person = [(round((t0 + 0.1 * k) * 1e9), 2.0, 1.0, "laser") for k in range(1, 300)]
    pb = _person_bag(tmp_path / "person.bag", person, ros1=True)
    recs = replay_bag([src, pb], controller="omni-p")
    modes = [r.mode for r in recs]
    assert modes.count("stop") < 0.05 * len(recs)
    assert not any("no_scan" in r.reason or "no usable" in r.reason for r in recs)
    follow = [r for r in recs[10:550] if r.mode == "follow"]
    assert len(follow) > 400
    assert np.mean([r.omega > 0 for r in follow]) > 0.9  # turns toward the person, left


def test_remap_and_the_two_name_error(bags, tmp_path, capsys) -> None:
    src = bags / "turtlebot3_walker"
    # /imu is not a scan: remapped onto /scan the type check names it
    assert main(["replay", str(src), "--remap", "/scan:=/scan_raw", "/imu:=/scan"]) == 2
    assert "/imu is sensor_msgs/msg/Imu" in capsys.readouterr().err
    assert main(["replay", str(src), "--remap", "/nothing:=/scan"]) == 2
    assert "no topic /nothing" in capsys.readouterr().err
