"""A simulated run as a rosbag2 (mcap) that Foxglove and RViz open as it is (``--bag-out``).

One bag per run, written with ``rosbags`` (no ROS needed), every message stamped with the
simulation time and recorded at that time (one clock, so ``rldwa replay`` needs no
``--restamp``):

- ``/map`` (nav_msgs/msg/OccupancyGrid): the scenario map, once, transient local;
- ``/tf_static`` (tf2_msgs/msg/TFMessage): ``map -> odom``, the identity (the simulator's
  odometry is exact), once; ``/tf``: ``odom -> base_link`` each step;
- ``/scan`` (sensor_msgs/msg/LaserScan, frame ``base_link``), ``/odom`` (nav_msgs/msg/Odometry,
  ``odom`` -> ``base_link``, body twist), ``/cmd_vel`` (geometry_msgs/msg/Twist);
- ``/person`` (geometry_msgs/msg/PointStamped, ``odom``): the perception's measurement when there
  is one, i.e. what the follower is given (the replay input); ``/person/estimate``: the
  follower's estimate; ``/person/true``: the true person (both ``map``);
- ``/plan`` (nav_msgs/msg/Path, ``map``): the truncated global path;
- ``/camera_fov`` (visualization_msgs/msg/Marker, ``base_link``): the camera's field of view.

The bag is written into a temporary folder beside ``path`` and renamed when complete, so a
reader never sees half a bag.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.config import Config
from rldwa.errors import RldwaError
from rldwa.ros2.convert import command_to_twist_fields, seconds_to_stamp, yaw_to_quaternion
from rldwa.types import Command, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

TYPES = {
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/person": "geometry_msgs/msg/PointStamped",
    "/person/estimate": "geometry_msgs/msg/PointStamped",
    "/person/true": "geometry_msgs/msg/PointStamped",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/plan": "nav_msgs/msg/Path",
    "/camera_fov": "visualization_msgs/msg/Marker",
}
LATCHED = ("/map", "/tf_static")


def _qos(latched: bool) -> Any:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    never = QosTime(2**31 - 1, 2**31 - 1)
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               never, never, QosLiveliness.AUTOMATIC, never, False)


class RunBagWriter:
    """Write one simulated run, step by step (module docstring); use as a context manager.

    Parameters
    ----------
    path : str or Path
        The bag folder to create (must not exist yet).
    grid : OccupancyGrid
        The map (frame ``map``).
    config : Config
        For the camera's field of view.
    """

    def __init__(self, path: str | Path, grid: OccupancyGrid, config: Config | None = None
                 ) -> None:
        try:
            from rosbags.rosbag2 import StoragePlugin, Writer
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise RldwaError("rosbags is not installed: pip install 'rldwa[ros]'") from None
        self.path = Path(path)
        if self.path.exists():
            raise RldwaError(f"--bag-out: {self.path} exists already")
        self.grid = grid
        self.config = config or Config()
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}."))
        except OSError as exc:
            raise RldwaError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._tmp / "bag", version=8, storage_plugin=StoragePlugin.MCAP)
        self._conns: dict[str, Any] = {}
        self._started = False

    # ------------------------------------------------------------------ messages
    def _t(self, name: str) -> Any:
        return self.ts.types[name]

    def _header(self, t: float, frame: str) -> Any:
        sec, nsec = seconds_to_stamp(t)
        return self._t("std_msgs/msg/Header")(
            stamp=self._t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec), frame_id=frame)

    def _pose(self, x: float, y: float, yaw: float) -> Any:
        qx, qy, qz, qw = yaw_to_quaternion(yaw)
        return self._t("geometry_msgs/msg/Pose")(
            position=self._t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0),
            orientation=self._t("geometry_msgs/msg/Quaternion")(x=qx, y=qy, z=qz, w=qw))

    def _vec(self, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
        return self._t("geometry_msgs/msg/Vector3")(x=float(x), y=float(y), z=float(z))

    def _point(self, t: float, frame: str, x: float, y: float) -> Any:
        return self._t("geometry_msgs/msg/PointStamped")(
            header=self._header(t, frame),
            point=self._t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0))

    def _tf(self, t: float, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
        qx, qy, qz, qw = yaw_to_quaternion(yaw)
        return self._t("geometry_msgs/msg/TransformStamped")(
            header=self._header(t, parent), child_frame_id=child,
            transform=self._t("geometry_msgs/msg/Transform")(
                translation=self._vec(x, y),
                rotation=self._t("geometry_msgs/msg/Quaternion")(x=qx, y=qy, z=qz, w=qw)))

    def _map(self, t: float) -> Any:
        g = self.grid
        h, w = g.shape
        info = self._t("nav_msgs/msg/MapMetaData")(
            map_load_time=self._header(t, "").stamp, resolution=g.resolution, width=w, height=h,
            origin=self._pose(g.origin[0], g.origin[1], 0.0))
        data = np.asarray(g.data, dtype=np.int8).reshape(-1)  # row 0 at the bottom, as ROS
        return self._t("nav_msgs/msg/OccupancyGrid")(header=self._header(t, "map"), info=info,
                                                       data=data)

    def _fov(self, t: float) -> Any:
        cam = self.config.camera
        half = math.atan2(0.5 * cam.width, cam.fx)
        P = self._t("geometry_msgs/msg/Point")
        r = cam.range_max
        pts = [P(x=0.0, y=0.0, z=0.0)]
        pts += [P(x=r * math.cos(a), y=r * math.sin(a), z=0.0)
                for a in np.linspace(-half, half, 9)]
        pts.append(P(x=0.0, y=0.0, z=0.0))
        return self._t("visualization_msgs/msg/Marker")(
            header=self._header(t, "base_link"), ns="camera_fov", id=0, type=4, action=0,
            pose=self._pose(0.0, 0.0, 0.0), scale=self._vec(0.03, 0.0, 0.0),
            color=self._t("std_msgs/msg/ColorRGBA")(r=0.2, g=0.6, b=1.0, a=0.8),
            lifetime=self._t("builtin_interfaces/msg/Duration")(sec=0, nanosec=0),
            frame_locked=True, points=pts, colors=[], texture_resource="",
            texture=self._t("sensor_msgs/msg/CompressedImage")(
                header=self._header(t, ""), format="", data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=self._t("visualization_msgs/msg/MeshFile")(
                filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False)

    def _write(self, topic: str, t: float, msg: Any) -> None:
        conn = self._conns.get(topic)
        if conn is None:
            conn = self._conns[topic] = self._writer.add_connection(
                topic, TYPES[topic], typestore=self.ts,
                offered_qos_profiles=[_qos(topic in LATCHED)])
        self._writer.write(conn, round(t * 1e9), self.ts.serialize_cdr(msg, TYPES[topic]))

    # ------------------------------------------------------------------ steps
    def write_step(self, t: float, odom: Odometry, scan: LaserScan,
                   person: PersonMeasurement | None, command: Command,
                   estimate: tuple[float, float] | None, person_true: tuple[float, float],
                   path: np.ndarray | None) -> None:
        """Write one control step at simulation time ``t`` (s); see the module docstring."""
        if not self._started:
            self._write("/map", t, self._map(t))
            tf = self._t("tf2_msgs/msg/TFMessage")
            self._write("/tf_static", t, tf(transforms=[self._tf(t, "map", "odom", 0, 0, 0)]))
            self._write("/camera_fov", t, self._fov(t))
            self._started = True
        T = self._t
        tf = T("tf2_msgs/msg/TFMessage")(transforms=[
            self._tf(odom.stamp, "odom", "base_link", odom.x, odom.y, odom.theta)])
        self._write("/tf", t, tf)
        n = len(scan.ranges)
        self._write("/scan", t, T("sensor_msgs/msg/LaserScan")(
            header=self._header(scan.stamp, "base_link"), angle_min=scan.angle_min,
            angle_max=scan.angle_min + (n - 1) * scan.angle_increment,
            angle_increment=scan.angle_increment, time_increment=0.0, scan_time=0.0,
            range_min=scan.range_min, range_max=scan.range_max,
            ranges=np.asarray(scan.ranges, dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32)))
        cov = np.zeros(36)
        self._write("/odom", t, T("nav_msgs/msg/Odometry")(
            header=self._header(odom.stamp, "odom"), child_frame_id="base_link",
            pose=T("geometry_msgs/msg/PoseWithCovariance")(
                pose=self._pose(odom.x, odom.y, odom.theta), covariance=cov),
            twist=T("geometry_msgs/msg/TwistWithCovariance")(
                twist=T("geometry_msgs/msg/Twist")(linear=self._vec(odom.vx, odom.vy),
                                                   angular=self._vec(0.0, 0.0, odom.omega)),
                covariance=cov)))
        if person is not None:
            self._write("/person", t, self._point(person.stamp, "odom", person.x, person.y))
        if estimate is not None:
            self._write("/person/estimate", t, self._point(t, "map", *estimate))
        self._write("/person/true", t, self._point(t, "map", *person_true))
        f = command_to_twist_fields(command)
        self._write("/cmd_vel", t, T("geometry_msgs/msg/Twist")(
            linear=self._vec(f["linear.x"], f["linear.y"]),
            angular=self._vec(0.0, 0.0, f["angular.z"])))
        if path is not None and len(path):
            poses = [T("geometry_msgs/msg/PoseStamped")(
                header=self._header(t, "map"),
                pose=self._pose(p[0], p[1], p[2] if len(p) > 2 else 0.0)) for p in path]
            self._write("/plan", t, T("nav_msgs/msg/Path")(header=self._header(t, "map"),
                                                           poses=poses))

    # ------------------------------------------------------------------ context
    def __enter__(self) -> RunBagWriter:
        self._writer.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        try:
            self._writer.close()
            if exc_type is None:
                (self._tmp / "bag").rename(self.path)
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)


def bag_name(scenario: str, controller: str, seed: int) -> str:
    """The folder name of a run's bag: ``SCENARIO_CONTROLLER_seedN`` (filesystem-safe)."""
    safe = "".join(ch if ch.isalnum() or ch in "-._" else "-" for ch in f"{scenario}_{controller}")
    return f"{safe}_seed{seed}"


def step_writer(writer: RunBagWriter) -> Any:
    """An ``on_step(obs, out, sim)`` callback of :func:`rldwa.eval.runner.run_episode`."""

    def on_step(obs: Any, out: Any, sim: Any) -> None:
        est = (out.target.x, out.target.y) if out.target is not None else None
        path = out.nav.path if out.nav is not None else None
        truth = (float(sim.person_state[0]), float(sim.person_state[1]))
        writer.write_step(obs.time, obs.odom, obs.scan, obs.person, out.command, est, truth,
                          path)

    return on_step


def check_bag_out(folder: str | Path, scenarios: Any, controllers: Any, runs: int, seed: int
                  ) -> None:
    """Fail before the runs: rosbags missing, or a run's bag folder already there.

    Raises
    ------
    RldwaError
        One line naming the problem.
    """
    from rldwa.world.registry import load_scenario

    try:
        import rosbags.rosbag2  # noqa: F401
    except ImportError:
        raise RldwaError("--bag-out needs rosbags: pip install 'rldwa[ros]'") from None
    for s in scenarios:
        name = load_scenario(s).name
        for c in controllers:
            for k in range(runs):
                p = Path(folder) / bag_name(name, c, seed + k)
                if p.exists():
                    raise RldwaError(f"--bag-out: {p} exists already (remove it or pick another "
                                     f"folder)")
