"""A simulated run -> rosbag2 (mcap) -> rosbags reads its topics and types -> replay reproduces
the run's commands."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rldwa.cli import main
from rldwa.eval.runner import run_episode
from rldwa.ros2.core import FrameNames
from rldwa.ros2.export import TYPES, RunBagWriter, bag_name, step_writer
from rldwa.ros2.node import make_follower
from rldwa.ros2.replay import read_bag, replay_bag
from rldwa.world.registry import load_scenario

SECONDS = 8.0


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, np.ndarray, object]:
    sc = dataclasses.replace(load_scenario("s1-u-path"), duration=SECONDS)
    path = tmp_path_factory.mktemp("export") / bag_name(sc.name, "omni-p", 3)
    live: list = []
    with RunBagWriter(path, sc.grid) as writer:
        write = step_writer(writer)

        def on_step(obs, out, sim) -> None:
            live.append(out.command)
            write(obs, out, sim)

        run_episode(sc, "omni-p", 3, on_step=on_step)
    return path, np.array(live, dtype=float), sc


def test_bag_topics_types_and_frames(exported) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability

    path, live, _ = exported
    assert path.name == "s1-u-path_omni-p_seed3" and (path / "metadata.yaml").exists()
    assert [p.suffix for p in path.iterdir() if p.name != "metadata.yaml"] == [".mcap"]
    with AnyReader([path]) as r:  # the bag carries its own type definitions
        types = {c.topic: c.msgtype for c in r.connections}
        counts = {c.topic: c.msgcount for c in r.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
        first = {}
        for conn, _, raw in r.messages():
            first.setdefault(conn.topic, r.deserialize(raw, conn.msgtype))
    assert types == TYPES
    n = len(live)
    assert n == round(SECONDS / 0.05)
    assert counts["/scan"] == counts["/odom"] == counts["/cmd_vel"] == counts["/tf"] == n
    assert counts["/map"] == counts["/tf_static"] == counts["/camera_fov"] == 1
    assert 0 < counts["/person"] <= n and counts["/plan"] > 0.5 * n
    assert qos["/map"][0].durability == QosDurability.TRANSIENT_LOCAL
    m = first["/map"]
    assert (m.info.width, m.info.height) == exported[2].grid.shape[::-1]
    assert m.header.frame_id == "map" and first["/scan"].header.frame_id == "base_link"
    (st,) = first["/tf_static"].transforms
    (tf,) = first["/tf"].transforms
    assert (st.header.frame_id, st.child_frame_id) == ("map", "odom")
    assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
    assert first["/plan"].header.frame_id == "map" and len(first["/plan"].poses) > 1
    assert first["/camera_fov"].header.frame_id == "base_link"


def test_replaying_the_exported_run_reproduces_its_commands(exported) -> None:
    path, live, sc = exported
    follower = make_follower(sc.grid, "omni-p")
    records = replay_bag(path, follower=follower, frames=FrameNames("map"))
    c = np.array([[r.vx, r.vy, r.omega] for r in records])
    assert len(c) == len(live)
    diff = np.abs(c - live).mean()
    # only float32 ranges and ns stamps differ; one tick off would be further
    assert diff < 0.01
    assert diff < np.abs(c[1:] - live[:-1]).mean() and diff < np.abs(c[:-1] - live[1:]).mean()
    assert np.abs(live).max() > 0.2


def test_cli_bag_out_refuses_to_overwrite(exported, capsys) -> None:
    path, _, _ = exported
    code = main(["evaluate", "--scenario", "s1-u-path", "--controller", "omni-p", "--runs", "1",
                 "--seed", "3", "--bag-out", str(path.parent), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists already" in err


def test_cli_replay_of_the_exported_run_uses_its_map(exported, tmp_path, capsys) -> None:
    import csv

    path, _, sc = exported
    out = tmp_path / "cmds.csv"
    assert main(["replay", str(path), "--controller", "omni-p", "--out", str(out)]) == 0
    assert "planning on the bag's /map" in capsys.readouterr().out
    rows = list(csv.DictReader(out.open()))
    c = np.array([[float(r["vx"]), float(r["vy"]), float(r["omega"])] for r in rows])
    grid = read_bag(path).grid  # the map travels in the bag, cell for cell
    np.testing.assert_array_equal(grid.data, sc.grid.data)
    assert (grid.resolution, grid.origin) == (sc.grid.resolution, sc.grid.origin)
    direct = replay_bag(path, follower=make_follower(sc.grid, "omni-p"), frames=FrameNames("map"))
    np.testing.assert_array_equal(c, [[r.vx, r.vy, r.omega] for r in direct])
