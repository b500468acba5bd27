"""Replay a recording through the follower: the commands it would have sent.

``replay_bag`` reads a bag with :func:`rldwa.ros2.bagread.read_bag` (rosbag2 sqlite3 / mcap or
ROS 1, topics remappable, TF included) and steps the follower exactly as the ROS 2 node would,
through the same :class:`rldwa.ros2.core.FollowerCore` (frames, REP 117, watchdog):

- the control clock is the bag's clock (the recording time of each message): ticks at
  ``t0 + k / rate`` (20 Hz) from the first message ``t0`` to the last one; a gap of more than
  ``MAX_GAP`` s without messages is skipped (the follower then sees stale inputs and stops), so a
  bag with one message at 2^62 ns or a day-long pause costs no more work than its messages;
- before a tick every message recorded at or before it is delivered in recording order; the tick
  uses the latest scan and odometry and the latest person message received since the previous
  tick (none if there was none);
- "now" of a tick is the tick time: the header stamps must be on the bag's clock
  (:func:`rldwa.ros2.bagread.stamp_hint` says when not; ``restamp=True`` replaces them);
- without odometry the robot stands still at the odom origin (a fixed sensor) with the scan's
  frame as its base; without a person topic the person is never seen (the follower searches).

Replay is **open loop**: the recorded robot did not execute these commands, so the follower sees
the recorded motion, not the motion it asked for; the DWA's window then bounds each command by
the recorded speed plus one acceleration step (a bag of a standing robot never yields more than
``acc_lin / rate`` = 0.075 m/s). It shows what the stack decides on real data, not how it drives.

Without a map, the follower gets an obstacle-free grid covering the odometry and person positions
plus a 5 m border, with unknown cells not obstacles: the global path is then a straight line and
the DWA avoids only the obstacles in the scan. With a map, the world frame is ``map`` and
``map -> odom`` comes from TF or from an initial pose.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

from rldwa.atomic import atomic_write_text
from rldwa.config import Config
from rldwa.control.follower import PersonFollower
from rldwa.errors import RldwaError
from rldwa.geometry import Pose2D
from rldwa.ros2.bagread import (
    DEFAULT_TOPICS,
    MSGTYPES,
    BagMessages,
    Topics,
    parse_remap,
    read_bag,
    stamp_hint,
)
from rldwa.ros2.core import CONTROL_RATE, DEFAULT_FRAMES, FollowerCore, FrameNames
from rldwa.ros2.node import extent_grid, make_follower
from rldwa.types import Odometry
from rldwa.world.grid import OccupancyGrid

__all__ = ["DEFAULT_TOPICS", "MSGTYPES", "BagMessages", "ReplayRecord", "Topics", "parse_remap",
           "read_bag", "replay_bag", "replay_messages", "stamp_hint", "summarise"]

MAP_MARGIN = 5.0
MAX_GAP = 5.0
OPEN_LOOP = ("replay is open loop: the recorded robot did not execute these commands, so each is "
             "bounded by the recorded speed plus one acceleration step")


class ReplayRecord(NamedTuple):
    """One control tick of a replay.

    Attributes
    ----------
    time : float
        Tick time on the bag's clock, s.
    vx, vy, omega : float
        The command the follower would have published, m/s and rad/s (body frame).
    mode : str
        ``follow``, ``search`` or ``stop``.
    reason : str
        Why (empty in normal following).
    """

    time: float
    vx: float
    vy: float
    omega: float
    mode: str
    reason: str


def check_frames(messages: BagMessages, frames: FrameNames, initial_pose: Pose2D | None) -> None:
    """With a map world frame, ``map -> odom`` must come from TF or an initial pose.

    Raises
    ------
    RldwaError
        One line naming the missing transform.
    """
    if frames.world == (frames.odom or "odom") or initial_pose is not None:
        return
    odom_frames = {p[1] for _, k, p in messages.events if k == "odom"} or {"odom"}
    odom = frames.odom or sorted(odom_frames)[0].lstrip("/") or "odom"
    if odom not in messages.tf_children():
        raise RldwaError(f"no transform {frames.world} -> {odom} in the bag's /tf or /tf_static "
                         f"(a map needs localisation): give --initial-pose X,Y,THETA, the "
                         f"robot's pose in the map at the start")


def replay_messages(
    messages: BagMessages,
    follower: PersonFollower,
    rate: float = CONTROL_RATE,
    frames: FrameNames = DEFAULT_FRAMES,
    initial_pose: Pose2D | None = None,
    notices: list[str] | None = None,
) -> list[ReplayRecord]:
    """Step ``follower`` over ``messages`` at ``rate`` Hz on the bag's clock (module docstring).

    ``notices`` (if given) receives one line per thing the user should know (skipped gaps,
    dropped messages, a stationary robot).
    """
    notes = notices if notices is not None else []
    no_odom = messages.counts.get("odom", 0) == 0
    if no_odom and not frames.base:
        scan_frames = sorted(messages.frames_of("scan"))
        frames = frames._replace(base=scan_frames[0] if scan_frames else "base_link")
    core = FollowerCore(follower, rate, frames=frames, initial_pose=initial_pose)
    handlers = {
        "scan": lambda p: core.on_scan(p[0], p[1]),
        "odom": lambda p: core.on_odom(p[0], p[1], p[2]),
        "person": lambda p: core.on_person(p[0], p[1]),
        "tf": lambda p: core.on_tf(p[0]),
        "tf_static": lambda p: core.on_tf(p[0], static=True),
        "map": lambda p: None,
    }
    events = messages.events
    t0, t_end = messages.start, messages.end
    n_ticks = math.floor((t_end - t0) * rate + 1e-9) + 1
    records: list[ReplayRecord] = []
    i, k = 0, 0
    while k < n_ticks:
        now = t0 + k / rate
        while i < len(events) and events[i][0] <= now + 1e-9:
            handlers[events[i][1]](events[i][2])
            i += 1
        if no_odom:
            core.on_odom(Odometry(0.0, 0.0, 0.0, stamp=now), core.odom_frame, core.base_frame)
        out = core.tick(now)
        c = out.command
        records.append(ReplayRecord(now, float(c.vx), float(c.vy), float(c.omega), out.mode,
                                    out.reason))
        k += 1
        if i < len(events) and events[i][0] - now > MAX_GAP:
            k_next = math.floor((events[i][0] - t0) * rate + 1e-9)
            if k_next > k:
                notes.append(f"skipped {events[i][0] - now:.6g} s without messages after "
                             f"t = {now - t0:.2f} s ({k_next - k} ticks)")
                k = k_next
    for what, n in core.dropped.items():
        notes.append(f"{what}: {n} messages dropped")
    return records


def replay_bag(
    path: str | Path | Sequence[str | Path],
    grid: OccupancyGrid | None = None,
    follower: PersonFollower | None = None,
    topics: Topics = DEFAULT_TOPICS,
    *,
    controller: str = "omni-rl",
    policy: str | Path | None = None,
    config: Config | str | Path | None = None,
    rate: float = CONTROL_RATE,
    restamp: bool = False,
    remap: Mapping[str, str] | None = None,
    frames: FrameNames = DEFAULT_FRAMES,
    initial_pose: Pose2D | None = None,
    notices: list[str] | None = None,
) -> list[ReplayRecord]:
    """Replay a bag through a follower and return one record per control tick.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        rosbag2 directory or file (sqlite3 or mcap), or a ROS 1 ``.bag``; several are merged.
    grid : OccupancyGrid, optional
        The map for a follower built here; default: an obstacle-free grid around the bag's
        odometry and person positions (module docstring). Ignored when ``follower`` is given.
    follower : PersonFollower, optional
        The stack to replay through (it is reset first); default: :func:`make_follower` of
        ``controller``, ``policy`` and ``config`` on ``grid``.
    topics : Topics
        Topic names (after ``remap``).
    controller, policy, config
        For the follower built here.
    rate : float
        Control rate, Hz.
    restamp : bool
        Use the recording times as stamps (for bags whose headers are on another clock).
    remap : mapping, optional
        Bag topic -> name, as ``ros2 bag play --remap``.
    frames : FrameNames
        World (``map`` with a map), odom and base frames.
    initial_pose : Pose2D, optional
        The robot's pose in the map at the first odometry (instead of ``map -> odom`` from TF).
    notices : list, optional
        Receives the replay's notices (:func:`replay_messages`).

    Raises
    ------
    RldwaError
        See :func:`read_bag`; bad controller, policy or config; a map without ``map -> odom``.
    """
    messages = read_bag(path, topics, restamp=restamp, remap=remap)
    check_frames(messages, frames, initial_pose)
    if follower is None:
        if grid is None:
            grid = extent_grid(messages.positions(), margin=MAP_MARGIN)
        follower = make_follower(grid, controller, policy, config)
    return replay_messages(messages, follower, rate, frames, initial_pose, notices)


def summarise(records: Sequence[ReplayRecord]) -> list[tuple[str, str, int]]:
    """Ticks per (mode, reason), numbers in the reason masked (``stale (#.## s old)``), most
    frequent first."""
    c = Counter((r.mode, re.sub(r"\d+(\.\d+)?", "#", r.reason)) for r in records)
    return [(m, why, n) for (m, why), n in c.most_common()]


# ---------------------------------------------------------------------- output
FIELDS = ReplayRecord._fields


def records_to_csv(records: Sequence[ReplayRecord]) -> str:
    """CSV text: a header ``time,vx,vy,omega,mode,reason`` and one row per tick."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FIELDS)
    for r in records:
        w.writerow([f"{r.time:.6f}", repr(r.vx), repr(r.vy), repr(r.omega), r.mode, r.reason])
    return buf.getvalue()


def records_to_json(records: Sequence[ReplayRecord], meta: dict | None = None) -> str:
    """JSON text: ``{"meta": {...}, "records": [{time, vx, vy, omega, mode, reason}, ...]}``."""
    return json.dumps({"meta": meta or {}, "records": [r._asdict() for r in records]}, indent=1)


def write_records(
    records: Sequence[ReplayRecord], path: str | Path, meta: dict | None = None
) -> Path:
    """Write the records atomically as CSV (``.csv``) or JSON (``.json``).

    The text goes to a temporary file in the same folder, renamed over ``path`` when complete, so
    a reader never sees half a file.

    Raises
    ------
    RldwaError
        Another suffix, or the folder cannot be written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        text = records_to_csv(records)
    elif suffix == ".json":
        text = records_to_json(records, meta)
    else:
        raise RldwaError(f"--out must end in .csv or .json, got {path}")
    return atomic_write_text(path, text)
