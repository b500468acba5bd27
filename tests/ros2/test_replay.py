"""Replaying synthetic rosbag2 bags (sqlite3 and mcap) of a simulator run through the follower."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from _rosbag_tools import Recording, record_run, write_bag

from cli_errors import one_line_error
from rldwa.cli import main
from rldwa.config import Config
from rldwa.errors import RldwaError
from rldwa.geometry import Pose2D
from rldwa.ros2.node import make_follower
from rldwa.ros2.replay import (
    ReplayRecord,
    parse_remap,
    read_bag,
    replay_bag,
    stamp_hint,
    write_records,
)
from rldwa.world.registry import load_scenario

GAP = (3.0, 5.0)


@pytest.fixture(scope="module")
def rec() -> Recording:
    return record_run("s1-u-path", seconds=10.0, seed=0)


@pytest.fixture(scope="module")
def bags(rec: Recording, tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bags")
    return {
        "sqlite3": write_bag(d / "run_sqlite3", rec, "sqlite3"),
        "mcap": write_bag(d / "run_mcap", rec, "mcap"),
        "gap": write_bag(d / "run_gap", rec, "mcap", odom_gap=GAP),
        "every": write_bag(d / "run_every", rec, "sqlite3", scan_every=1),
    }


def _cmds(records: list[ReplayRecord]) -> np.ndarray:
    return np.array([[r.vx, r.vy, r.omega] for r in records])


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_replay_commands_finite_within_limits_and_toward_person(storage, bags, rec) -> None:
    records = replay_bag(bags[storage], controller="omni-p")
    # 20 Hz over the recording: one tick per simulator step
    assert len(records) == len(rec.times)
    times = np.array([r.time for r in records])
    np.testing.assert_allclose(np.diff(times), 0.05, atol=1e-9)
    c = _cmds(records)
    assert np.isfinite(c).all()
    r = Config().robot
    assert (np.abs(c[:, 0]) <= r.max_vx + 1e-9).all() and (np.abs(c[:, 1]) <= r.max_vy + 1e-9).all()
    assert (np.abs(c[:, 2]) <= r.max_omega + 1e-9).all()
    # the person walks ahead of the robot (west, the robot faces west): it drives forward
    ahead = []
    for k, o in enumerate(rec.odoms):
        px, py = Pose2D(o.x, o.y, o.theta).to_local(rec.person_true[k])[0]
        if px > 1.5 and abs(math.atan2(py, px)) < math.radians(30):
            ahead.append(k)
    assert len(ahead) > 100
    follow = [k for k in ahead if records[k].mode == "follow"]
    assert len(follow) > 0.9 * len(ahead)
    assert np.mean(c[follow, 0] > 0.0) > 0.95
    assert np.mean(c[follow, 0]) > 0.2


def test_sqlite3_and_mcap_replays_agree(bags) -> None:
    a = replay_bag(bags["sqlite3"], controller="omni-p")
    b = replay_bag(bags["mcap"], controller="omni-p")
    assert a == b


def test_replay_reproduces_the_live_commands(bags, rec) -> None:
    # same map, one scan per tick: only float32 ranges and ns stamps differ from the live run
    follower = make_follower(load_scenario("s1-u-path").grid, "omni-p")
    c = _cmds(replay_bag(bags["every"], follower=follower))
    live = rec.commands
    aligned = np.abs(c - live).mean()
    assert aligned < 0.01
    # one tick early or late would be further off
    assert aligned < np.abs(c[1:] - live[:-1]).mean()
    assert aligned < np.abs(c[:-1] - live[1:]).mean()


def test_stale_odometry_gap_stops_with_a_reason(bags) -> None:
    records = replay_bag(bags["gap"], controller="omni-p")
    stale = Config().follow.stale_timeout
    t0 = records[0].time
    inside = [r for r in records if GAP[0] + stale + 0.01 < r.time - t0 < GAP[1] - 0.01]
    assert len(inside) >= 25
    for r in inside:
        assert (r.vx, r.vy, r.omega) == (0.0, 0.0, 0.0)
        assert r.mode == "stop" and "stale" in r.reason
    before = [r for r in records if r.time - t0 < GAP[0] - 0.01]
    after = [r for r in records if r.time - t0 > GAP[1] + 0.5]
    assert all(r.mode == "follow" for r in before[5:])
    assert sum(r.mode == "follow" for r in after) > 0.9 * len(after)


def test_headers_on_another_clock_stop_unless_restamped(rec, tmp_path) -> None:
    bag = write_bag(tmp_path / "simtime", rec, "mcap", clock_offset=1000.0)
    msgs = read_bag(bag)
    assert msgs.stamp_lag == pytest.approx(1000.002, abs=1e-6)
    plain = replay_bag(bag, controller="omni-p")
    assert all(r.mode == "stop" and "stale" in r.reason for r in plain)
    fixed = replay_bag(bag, controller="omni-p", restamp=True)
    assert sum(r.mode == "follow" for r in fixed) > 0.9 * len(fixed)


def test_missing_person_runs_unseen_and_wrong_type(rec, tmp_path) -> None:
    bag = write_bag(tmp_path / "noperson", rec, "sqlite3", topics=("/scan", "/odom"))
    assert read_bag(bag).counts["person"] == 0
    records = replay_bag(bag, controller="omni-p")
    assert all(r.mode == "search" and r.reason == "person never seen" for r in records[1:])
    with pytest.raises(RldwaError, match="no topic /scan"):
        read_bag(write_bag(tmp_path / "noscan", rec, "sqlite3", topics=("/odom",)))
    from rldwa.ros2.replay import Topics

    wrong = r"topic /(odom is nav_msgs/msg/Odometry|scan is sensor_msgs/msg/LaserScan), expected"
    with pytest.raises(RldwaError, match=wrong):
        read_bag(bag, Topics(scan="/odom", odom="/scan", person="/person"))
    with pytest.raises(RldwaError, match="three different topics"):
        read_bag(bag, Topics(scan="/scan", odom="/scan", person="/person"))


def test_cli_replay_writes_csv_and_json(bags, tmp_path, capsys) -> None:
    out = tmp_path / "o" / "cmds.csv"
    assert main(["replay", str(bags["gap"]), "--controller", "omni-p", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "ticks/s" in printed and "stop: odometry is stale" in printed
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["time", "vx", "vy", "omega", "mode", "reason"]
    assert len(rows) == 200
    direct = replay_bag(bags["gap"], controller="omni-p")
    assert [float(r["vx"]) for r in rows] == [r.vx for r in direct]
    assert [r["reason"] for r in rows] == [r.reason for r in direct]
    js = tmp_path / "cmds.json"
    assert main(["replay", str(bags["mcap"]), "--controller", "diff", "--out", str(js)]) == 0
    data = json.loads(js.read_text())
    assert data["meta"]["controller"] == "diff" and len(data["records"]) == 200
    assert all(r["vy"] == 0.0 for r in data["records"])
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["cmds.csv", "cmds.json", "o"]




def test_cli_replay_bad_paths(tmp_path, capsys, rng) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    assert str(junk) in one_line_error(capsys, ["replay", str(junk)])
    folder = tmp_path / "notabag"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: [\n")
    assert str(folder) in one_line_error(capsys, ["replay", str(folder)])
    assert "not found" in one_line_error(capsys, ["replay", str(tmp_path / "missing")])


def test_cli_replay_bad_out_suffix_and_controller(bags, tmp_path, capsys) -> None:
    err = one_line_error(capsys, ["replay", str(bags["mcap"]), "--controller", "omni-p",
                                   "--out", str(tmp_path / "x.txt")])
    assert ".csv or .json" in err
    assert "unknown controller" in one_line_error(
        capsys, ["replay", str(bags["mcap"]), "--controller", "omni-x"])


def test_write_records_is_atomic_on_failure(tmp_path) -> None:
    target = tmp_path / "keep.csv"
    target.write_text("old\n")
    with pytest.raises(RldwaError):
        write_records([ReplayRecord(0.0, 0.0, 0.0, 0.0, "stop", "")], tmp_path / "keep.yaml")
    assert target.read_text() == "old\n"
    write_records([ReplayRecord(1.0, 0.1, 0.0, 0.2, "follow", "")], target)
    assert target.read_text().splitlines()[1].startswith("1.000000,0.1,0.0,0.2,follow")


def test_remap_reads_other_topic_names(rec, tmp_path) -> None:
    std = write_bag(tmp_path / "std", rec, "mcap")
    odd = write_bag(tmp_path / "odd", rec, "mcap",
                    names={"/scan": "/right_scan", "/odom": "/odometry/filtered",
                           "/person": "/people"})
    with pytest.raises(RldwaError, match="no topic /scan"):
        read_bag(odd)
    remap = parse_remap(["/right_scan:=/scan", "odometry/filtered:=/odom", "/people:=/person"])
    assert replay_bag(odd, controller="omni-p", remap=remap) == replay_bag(std,
                                                                          controller="omni-p")
    with pytest.raises(RldwaError, match="OLD:=NEW"):
        parse_remap(["/scan=/x"])


def test_long_gap_is_skipped_with_bounded_work(rec, tmp_path) -> None:
    bag = write_bag(tmp_path / "gap", rec, "mcap", late_odom=1.0e5)
    notes: list[str] = []
    records = replay_bag(bag, controller="omni-p", notices=notes)
    assert len(records) < len(rec.times) + 200
    assert any("skipped" in n for n in notes)
    far = write_bag(tmp_path / "far", rec, "mcap", late_odom=2.0**62 * 1e-9 - float(rec.times[-1]))
    assert len(replay_bag(far, controller="omni-p")) < len(rec.times) + 200


def test_future_stamps_get_a_hint(rec, tmp_path) -> None:
    bag = write_bag(tmp_path / "ahead", rec, "mcap", t_offset=10.0, clock_offset=-0.6)
    hint = stamp_hint(read_bag(bag), restamp=False)
    assert "ahead of their recording time" in hint and "simulation" not in hint
    assert stamp_hint(read_bag(bag), restamp=True) == ""
