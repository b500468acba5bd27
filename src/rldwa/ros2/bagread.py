"""Reading a recording for replay: topics, remapping, TF, stamp checks (``rosbags``, no ROS).

:func:`read_bag` reads a rosbag2 (sqlite3 or mcap) or a ROS 1 ``.bag`` with ``rosbags``'
``AnyReader`` and converts, in recording order:

- ``/scan`` (``sensor_msgs/msg/LaserScan``, required), ``/odom`` (``nav_msgs/msg/Odometry``;
  without it the robot is taken to stand still, as a fixed sensor does), ``/person``
  (``geometry_msgs/msg/PointStamped``, any frame; without it the person is never seen);
- ``/tf`` and ``/tf_static`` (``tf2_msgs/msg/TFMessage``), and the first ``/map``
  (``nav_msgs/msg/OccupancyGrid``) if there is one (a run exported with ``--bag-out``).

``remap`` renames bag topics the way ``ros2 bag play --remap OLD:=NEW`` does: ``{"/right_scan":
"/scan"}`` reads the bag's ``/right_scan`` as ``/scan``. Two bag topics that would both play as
one of those names are an error.

Stamps: the replay clock is the recording time of the messages; their header stamps must be on
the same clock (a robot recording its own topics). :func:`stamp_hint` says in one line when they
are not: simulation time (a Gazebo bag recorded against the wall clock), another clock, or stamps
ahead of the recording ("future" stamps). ``restamp=True`` replaces every stamp (headers and TF)
by the recording time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rldwa.errors import RldwaError
from rldwa.ros2.convert import laserscan_to_scan, odometry_to_odom, point_to_person
from rldwa.ros2.tf import StampedTransform, strip_frame, tf_message_transforms

SAME_CLOCK = 0.5       # |recording - stamp| below this: one clock, s
FUTURE = 0.05          # a stamp this far ahead of its recording time is in the future, s
SIM_TIME_MAX = 1.0e9   # stamps below this (before 2001) while the bag clock is above: sim time


class Topics(NamedTuple):
    """Topic names read from the bag (after remapping)."""

    scan: str = "/scan"
    odom: str = "/odom"
    person: str = "/person"


DEFAULT_TOPICS = Topics()
TF_TOPICS = {"/tf": "tf", "/tf_static": "tf_static", "/map": "map"}

MSGTYPES = {
    "scan": ("sensor_msgs/msg/LaserScan",),
    "odom": ("nav_msgs/msg/Odometry",),
    "person": ("geometry_msgs/msg/PointStamped",),
    "tf": ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"),
    "tf_static": ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"),
    "map": ("nav_msgs/msg/OccupancyGrid",),
}


class BagMessages(NamedTuple):
    """The converted messages of a bag, in recording order.

    Attributes
    ----------
    events : list of (float, str, tuple)
        ``(recording time s, kind, payload)``: ``scan`` -> ``(LaserScan, frame)``, ``odom`` ->
        ``(Odometry, frame, child)``, ``person`` -> ``(PersonMeasurement, frame)``, ``tf`` /
        ``tf_static`` -> ``(list of StampedTransform,)``.
    counts : dict of str to int
        Messages per kind.
    stamp_lag : float
        Median of (recording time - header stamp) over the odometry (else the scans), s, before
        any restamping: a few milliseconds when both are on one clock.
    stamp_median : float
        Median header stamp of those messages, s.
    future : int
        Messages stamped more than ``FUTURE`` s after their recording time.
    topics : dict of str to str
        Bag topic -> the name it was read as.
    """

    events: list[tuple[float, str, tuple]]
    counts: dict[str, int]
    stamp_lag: float
    stamp_median: float = math.nan
    future: int = 0
    topics: dict[str, str] = {}  # noqa: RUF012 - a NamedTuple default, never mutated

    @property
    def start(self) -> float:
        """Recording time of the first message, s."""
        return self.events[0][0]

    @property
    def end(self) -> float:
        """Recording time of the last message, s."""
        return self.events[-1][0]

    def positions(self) -> np.ndarray:
        """Odometry positions and odom-frame person positions, shape (N, 2), m."""
        pts = [(e[2][0].x, e[2][0].y) for e in self.events if e[1] == "odom"]
        pts += [(e[2][0].x, e[2][0].y) for e in self.events
                if e[1] == "person" and strip_frame(e[2][1]) in ("", "odom")]
        if not pts:
            pts = [(0.0, 0.0)]
        return np.array(pts, dtype=float).reshape(-1, 2)

    @property
    def grid(self) -> Any:
        """The bag's first ``/map`` (an OccupancyGrid), or None."""
        return next((p[0] for _, k, p in self.events if k == "map"), None)

    def tf_children(self) -> set[str]:
        """Every child frame of ``/tf`` and ``/tf_static``."""
        return {strip_frame(t.child) for _, kind, p in self.events if kind.startswith("tf")
                for t in p[0]}

    def frames_of(self, kind: str) -> set[str]:
        """The header frames of the messages of ``kind``."""
        return {strip_frame(p[1]) for _, k, p in self.events if k == kind}


def parse_remap(items: Sequence[str]) -> dict[str, str]:
    """``["OLD:=NEW", ...]`` as ``{OLD: NEW}`` (names given without ``/`` get one).

    Raises
    ------
    RldwaError
        An item without ``:=`` or with an empty side.
    """
    out: dict[str, str] = {}
    for item in items:
        old, sep, new = str(item).partition(":=")
        if not sep or not old.strip() or not new.strip():
            raise RldwaError(f"--remap expects OLD:=NEW (e.g. /right_scan:=/scan), got {item!r}")
        out["/" + old.strip().lstrip("/")] = "/" + new.strip().lstrip("/")
    return out


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _select(path: Path, connections: Sequence[Any], topics: Topics,
            remap: Mapping[str, str]) -> dict[str, str]:
    """Bag topic -> kind, with the checks of the module docstring."""
    wanted = {getattr(topics, kind): kind for kind in Topics._fields}
    if len(wanted) != len(Topics._fields):
        raise RldwaError(f"scan, odom and person need three different topics, got {tuple(topics)}")
    wanted.update(TF_TOPICS)
    found = {c.topic: c for c in connections}
    for old in remap:
        if old not in found:
            raise RldwaError(f"--remap {old}:={remap[old]}: bag {path} has no topic {old}; its "
                             f"topics: {', '.join(sorted(found)) or 'none'}")
    chosen: dict[str, str] = {}
    played: dict[str, str] = {}
    for topic, conn in found.items():
        name = remap.get(topic, topic)
        if name not in wanted:
            continue
        if name in played and played[name] != topic:
            raise RldwaError(f"bag {path}: topics {played[name]} and {topic} would both play as "
                             f"{name}; remap one away (--remap {topic}:={topic}_unused)")
        played[name] = topic
        kind = wanted[name]
        if conn.msgtype not in MSGTYPES[kind]:
            raise RldwaError(f"bag {path}: topic {topic} is {conn.msgtype}, "
                             f"expected {MSGTYPES[kind][0]}")
        chosen[topic] = kind
    if "scan" not in chosen.values():
        have = ", ".join(f"{t} ({c.msgtype})" for t, c in sorted(found.items())) or "none"
        raise RldwaError(f"bag {path} has no topic {topics.scan} ({MSGTYPES['scan'][0]}); "
                         f"its topics: {have} (use --remap OLD:={topics.scan})")
    return chosen


def grid_from_message(msg: Any) -> Any:
    """A ``nav_msgs/OccupancyGrid`` as :class:`rldwa.world.grid.OccupancyGrid` (an origin yaw
    is resampled away, as :mod:`rldwa.world.mapio` does for map_server files)."""
    from rldwa.ros2.convert import quaternion_to_yaw
    from rldwa.world.grid import OccupancyGrid
    from rldwa.world.mapio import rotate_to_map_frame

    info = msg.info
    data = np.asarray(msg.data, dtype=np.int8).reshape(int(info.height), int(info.width))
    o, q = info.origin.position, info.origin.orientation
    res = float(f"{float(info.resolution):.7g}")  # float32 on the wire: 0.05 stays 0.05
    yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
    m = rotate_to_map_frame(data, res, (float(o.x), float(o.y)), yaw if math.isfinite(yaw) else 0.0)
    return OccupancyGrid(m.data, m.resolution, m.origin)


def _convert(kind: str, msg: Any) -> tuple:
    if kind in ("tf", "tf_static"):
        return (list(tf_message_transforms(msg)),)
    if kind == "map":
        return (grid_from_message(msg), str(msg.header.frame_id))
    frame = str(msg.header.frame_id)
    if kind == "scan":
        return (laserscan_to_scan(msg), frame)
    if kind == "odom":
        return (odometry_to_odom(msg), frame, str(msg.child_frame_id))
    return (point_to_person(msg), frame)


def read_bag(
    path: str | Path | Sequence[str | Path],
    topics: Topics = DEFAULT_TOPICS,
    restamp: bool = False,
    remap: Mapping[str, str] | None = None,
) -> BagMessages:
    """Read and convert the topics of a rosbag2 (sqlite3, mcap) or ROS 1 bag.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        The bag directory (with ``metadata.yaml``), a ``.mcap`` / ``.db3`` file or a ``.bag``;
        several bags (all rosbag2 or all ROS 1) are read as one, merged by recording time (a
        recording plus a person track written separately).
    topics : Topics
        The names read (after ``remap``).
    restamp : bool
        Replace every header stamp (and ``/tf`` stamp) by the message's recording time.
    remap : mapping, optional
        Bag topic -> name (``--remap``).

    Raises
    ------
    RldwaError
        rosbags missing, the path missing or not a readable bag, no scan topic, a topic of the
        wrong type, a message that cannot be decoded, a bad remap.
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise RldwaError("rosbags is not installed: pip install 'rldwa[ros]'") from None
    paths = [Path(p) for p in ([path] if isinstance(path, str | Path) else path)]
    remap = dict(remap or {})
    for p in paths:
        if not p.exists():
            raise RldwaError(f"bag not found: {p}")
    path = paths[0] if len(paths) == 1 else Path(", ".join(map(str, paths)))
    events: list[tuple[float, str, tuple]] = []
    lags: dict[str, list[float]] = {"odom": [], "scan": [], "person": []}
    stamps: dict[str, list[float]] = {"odom": [], "scan": [], "person": []}
    readers = []
    try:
        for p in paths:  # one reader per bag: each with its own (or the default) types
            try:
                reader = AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
                reader.open()
            except Exception as exc:
                raise RldwaError(f"cannot read {p} as a rosbag: {_first_line(exc)}") from None
            readers.append(reader)
        chosen = _select(path, [c for r in readers for c in r.connections], topics, remap)
        for reader in readers:
            conns = [c for c in reader.connections if c.topic in chosen]
            for conn, t_ns, raw in reader.messages(connections=conns):
                kind = chosen[conn.topic]
                t = t_ns * 1e-9
                try:
                    payload = _convert(kind, reader.deserialize(raw, conn.msgtype))
                except Exception as exc:
                    raise RldwaError(
                        f"bag {path}: cannot decode a {conn.msgtype} on {conn.topic} at "
                        f"{t:.3f} s: {_first_line(exc)}"
                    ) from None
                if kind in lags:
                    lags[kind].append(t - payload[0].stamp)
                    stamps[kind].append(payload[0].stamp)
                    if restamp:
                        payload = (payload[0]._replace(stamp=t), *payload[1:])
                elif kind == "map" and any(e[1] == "map" for e in events):
                    continue  # the first map is the one used
                elif restamp and kind == "tf":
                    payload = ([StampedTransform(a.parent, a.child, t, a.pose)
                                for a in payload[0]],)
                events.append((t, kind, payload))
    except RldwaError:
        raise
    except Exception as exc:
        raise RldwaError(f"cannot read bag {path}: {_first_line(exc)}") from None
    finally:
        for reader in readers:
            reader.close()
    if not events:
        raise RldwaError(f"bag {path} has no messages on {', '.join(chosen)}")
    events.sort(key=lambda e: e[0])  # stable: recording order within equal times
    counts = {kind: sum(1 for e in events if e[1] == kind) for kind in MSGTYPES}
    ref = "odom" if lags["odom"] else "scan"
    lag = float(np.median(lags[ref])) if lags[ref] else math.nan
    med = float(np.median(stamps[ref])) if stamps[ref] else math.nan
    future = sum(int(v < -FUTURE) for k in lags for v in lags[k])
    return BagMessages(events, counts, lag, med, future,
                       {t: remap.get(t, t) for t in chosen})


def stamp_hint(messages: BagMessages, restamp: bool) -> str:
    """One line on the header stamps versus the bag clock, or "" when they agree."""
    lag, med = messages.stamp_lag, messages.stamp_median
    if restamp or not math.isfinite(lag):
        return ""
    clock = messages.start
    if lag > SAME_CLOCK:
        if med < SIM_TIME_MAX <= clock:
            return (f"header stamps are simulation time (~{med:.1f} s) while the bag was recorded "
                    f"on the wall clock ({lag:.3g} s later): every tick is stale; use --restamp")
        return (f"header stamps lag the bag clock by {lag:.2f} s (another clock): the inputs look "
                f"stale; use --restamp")
    n = messages.future
    if lag < -FUTURE or n:
        total = sum(messages.counts[k] for k in ("scan", "odom", "person"))
        return (f"{n} of {total} header stamps are ahead of their recording time (median "
                f"{-lag:.2f} s: future stamps, a publisher clock ahead of the recorder's); "
                f"use --restamp if the recording time is right")
    return ""
