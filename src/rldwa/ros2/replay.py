"""Replay a rosbag2 through the follower: the commands it would have sent.

``replay_bag`` reads ``/scan`` (``sensor_msgs/msg/LaserScan``), ``/odom``
(``nav_msgs/msg/Odometry``) and ``/person`` (``geometry_msgs/msg/PointStamped``) with ``rosbags``
(``AnyReader``: sqlite3 and mcap storage, no ROS installation needed) and steps the follower
exactly as the ROS 2 node would, through the same :class:`rldwa.ros2.node.FollowerCore`:

- the control clock is the bag's clock (the recording time of each message): ticks at
  ``t0 + k / rate`` (20 Hz) from the first message ``t0`` to the last one;
- before a tick every message recorded at or before it is delivered in recording order; the tick
  uses the latest scan and odometry and the latest person message received since the previous
  tick (none if there was none);
- "now" of a tick is the tick time. The message stamps (their headers) must be on the same clock,
  as they are when a robot records its own topics; a bag recorded against the wall clock from a
  simulator stamping with simulation time is not, and every tick would stop as stale: replay it
  with ``restamp=True`` (``--restamp``), which replaces each stamp by its recording time.

Without a map, the follower gets an obstacle-free grid covering the odometry and person positions
plus a 5 m border, with unknown cells not obstacles: the global path is then a straight line and
the DWA avoids only the obstacles in the scan.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rldwa.atomic import atomic_write_text
from rldwa.config import Config
from rldwa.control.follower import PersonFollower
from rldwa.errors import RldwaError
from rldwa.ros2.convert import laserscan_to_scan, odometry_to_odom, point_to_person
from rldwa.ros2.node import CONTROL_RATE, FollowerCore, extent_grid, make_follower
from rldwa.world.grid import OccupancyGrid

MAP_MARGIN = 5.0


class Topics(NamedTuple):
    """Topic names read from the bag."""

    scan: str = "/scan"
    odom: str = "/odom"
    person: str = "/person"


DEFAULT_TOPICS = Topics()


MSGTYPES = {
    "scan": "sensor_msgs/msg/LaserScan",
    "odom": "nav_msgs/msg/Odometry",
    "person": "geometry_msgs/msg/PointStamped",
}
_CONVERT = {"scan": laserscan_to_scan, "odom": odometry_to_odom, "person": point_to_person}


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


class BagMessages(NamedTuple):
    """The converted messages of a bag, in recording order.

    Attributes
    ----------
    events : list of (float, str, record)
        ``(recording time s, kind, record)`` with kind ``scan`` / ``odom`` / ``person`` and the
        record a LaserScan / Odometry / PersonMeasurement.
    counts : dict of str to int
        Messages per kind.
    stamp_lag : float
        Median of (recording time - header stamp) over the odometry, s (before any restamping):
        a few milliseconds when both are on one clock.
    """

    events: list[tuple[float, str, Any]]
    counts: dict[str, int]
    stamp_lag: float

    @property
    def start(self) -> float:
        """Recording time of the first message, s."""
        return self.events[0][0]

    @property
    def end(self) -> float:
        """Recording time of the last message, s."""
        return self.events[-1][0]

    def positions(self) -> np.ndarray:
        """Odometry and person positions, shape (N, 2), m."""
        pts = [(r.x, r.y) for _, kind, r in self.events if kind in ("odom", "person")]
        return np.array(pts, dtype=float).reshape(-1, 2)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def read_bag(
    path: str | Path, topics: Topics = DEFAULT_TOPICS, restamp: bool = False
) -> BagMessages:
    """Read and convert the three topics of a rosbag2 (sqlite3 or mcap).

    Parameters
    ----------
    path : str or Path
        The bag directory (with ``metadata.yaml``) or a single ``.mcap`` / ``.db3`` file.
    topics : Topics
        Topic names (``person=""``: no person topic, for the camera path of
        :func:`rldwa.ros2.camera_replay.read_camera_bag`).
    restamp : bool
        Replace every header stamp by the message's recording time.

    Raises
    ------
    RldwaError
        rosbags missing, the path missing or not a readable bag, a topic missing, of the wrong
        type or with a message that cannot be decoded.
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise RldwaError("rosbags is not installed: pip install 'rldwa[ros]'") from None
    path = Path(path)
    if not path.exists():
        raise RldwaError(f"bag not found: {path}")
    kinds = [kind for kind in MSGTYPES if getattr(topics, kind)]  # person "": camera path
    wanted = {getattr(topics, kind): kind for kind in kinds}
    if len(wanted) != len(kinds):
        raise RldwaError(f"scan, odom and person need three different topics, got {tuple(topics)}")
    events: list[tuple[float, str, Any]] = []
    lags: list[float] = []
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:
        raise RldwaError(f"cannot read {path} as a rosbag2: {_first_line(exc)}") from None
    try:
        found = {c.topic: c for c in reader.connections}
        for topic, kind in wanted.items():
            if topic not in found:
                have = ", ".join(sorted(found)) or "none"
                raise RldwaError(
                    f"bag {path} has no topic {topic} ({MSGTYPES[kind]}); its topics: {have}"
                )
            if found[topic].msgtype != MSGTYPES[kind]:
                raise RldwaError(f"bag {path}: topic {topic} is {found[topic].msgtype}, "
                                 f"expected {MSGTYPES[kind]}")
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, t_ns, raw in reader.messages(connections=conns):
            kind = wanted[conn.topic]
            try:
                rec = _CONVERT[kind](reader.deserialize(raw, conn.msgtype))
            except Exception as exc:
                raise RldwaError(
                    f"bag {path}: cannot decode a {conn.msgtype} on {conn.topic} at "
                    f"{t_ns * 1e-9:.3f} s: {_first_line(exc)}"
                ) from None
            t = t_ns * 1e-9
            if kind == "odom":
                lags.append(t - rec.stamp)
            if restamp:
                rec = rec._replace(stamp=t)
            events.append((t, kind, rec))
    except RldwaError:
        raise
    except Exception as exc:
        raise RldwaError(f"cannot read bag {path}: {_first_line(exc)}") from None
    finally:
        reader.close()
    if not events:
        raise RldwaError(f"bag {path} has no messages on {', '.join(wanted)}")
    events.sort(key=lambda e: e[0])  # stable: recording order within equal times
    counts = {kind: sum(1 for e in events if e[1] == kind) for kind in kinds}
    lag = float(np.median(lags)) if lags else math.nan
    return BagMessages(events, counts, lag)


def replay_messages(
    messages: BagMessages, follower: PersonFollower, rate: float = CONTROL_RATE
) -> list[ReplayRecord]:
    """Step ``follower`` over ``messages`` at ``rate`` Hz on the bag's clock (module docstring)."""
    core = FollowerCore(follower, rate)
    events = messages.events
    t0, t_end = messages.start, messages.end
    n_ticks = math.floor((t_end - t0) * rate + 1e-9) + 1
    handlers = {"scan": core.on_scan, "odom": core.on_odom, "person": core.on_person}
    records: list[ReplayRecord] = []
    i = 0
    for k in range(n_ticks):
        now = t0 + k / rate
        while i < len(events) and events[i][0] <= now + 1e-9:
            _, kind, rec = events[i]
            handlers[kind](rec)
            i += 1
        out = core.tick(now)
        c = out.command
        records.append(ReplayRecord(now, float(c.vx), float(c.vy), float(c.omega), out.mode,
                                    out.reason))
    return records


def replay_bag(
    path: str | Path,
    grid: OccupancyGrid | None = None,
    follower: PersonFollower | None = None,
    topics: Topics = DEFAULT_TOPICS,
    *,
    controller: str = "omni-rl",
    policy: str | Path | None = None,
    config: Config | str | Path | None = None,
    rate: float = CONTROL_RATE,
    restamp: bool = False,
) -> list[ReplayRecord]:
    """Replay a bag through a follower and return one record per control tick.

    Parameters
    ----------
    path : str or Path
        rosbag2 directory or file (sqlite3 or mcap).
    grid : OccupancyGrid, optional
        The map for a follower built here; default: an obstacle-free grid around the bag's
        odometry and person positions (module docstring). Ignored when ``follower`` is given.
    follower : PersonFollower, optional
        The stack to replay through (it is reset first); default: :func:`make_follower` of
        ``controller``, ``policy`` and ``config`` on ``grid``.
    topics : Topics
        Topic names.
    controller, policy, config
        For the follower built here.
    rate : float
        Control rate, Hz.
    restamp : bool
        Use the recording times as stamps (for bags whose headers are on another clock).

    Raises
    ------
    RldwaError
        See :func:`read_bag`; bad controller, policy or config.
    """
    messages = read_bag(path, topics, restamp=restamp)
    if follower is None:
        if grid is None:
            grid = extent_grid(messages.positions(), margin=MAP_MARGIN)
        follower = make_follower(grid, controller, policy, config)
    return replay_messages(messages, follower, rate)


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
