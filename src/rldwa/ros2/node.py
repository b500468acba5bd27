"""The ROS 2 host of the follower: ``FollowerNode`` (rclpy) around a ROS-free ``FollowerCore``.

Topics (DESIGN.md section 5; relative names, so they resolve to these in the root namespace and
follow ``--ros-args -r`` remappings and namespaces):

- subscribes ``/scan`` (``sensor_msgs/msg/LaserScan``, any frame TF connects to the base),
  ``/odom`` (``nav_msgs/msg/Odometry``) and ``/person`` (``geometry_msgs/msg/PointStamped``, any
  frame: placed in the world frame at its stamp) with the sensor-data QoS (best effort, which
  also matches reliable publishers), and ``/tf``, ``/tf_static`` (``tf2_msgs/msg/TFMessage``,
  the latter transient local as tf2 publishes it);
- publishes ``/cmd_vel`` (``geometry_msgs/msg/Twist``) from a timer at ``rate`` (20 Hz).

Parameters: the fields of :class:`rldwa.ros2.params.NodeSettings` (``map``, ``controller``,
``policy``, ``config``, ``rate``, ``free_size``, ``world_frame``, ``odom_frame``, ``base_frame``,
``initial_pose``, ``tf_wait``) and any rldwa config group as ``group.field``
(``follow.truncate_distance``); ``rldwa ros2 --params FILE`` reads a ``ros__parameters`` YAML
(:mod:`rldwa.ros2.params`). Frames and the per-tick logic: :mod:`rldwa.ros2.core`.

Clock: each tick asks the node's clock for "now" and hands it to the follower, whose watchdog
compares it with the message stamps (``stale_timeout``, 0.5 s). The node clock is ROS time, so with
``use_sim_time:=true`` it is the ``/clock`` of a simulator, the clock Gazebo stamps its sensors
with; on a robot it is the system clock the drivers stamp with. A clock mismatch therefore shows
as a standing stop ("odometry is stale"), never as motion on old data. The node publishes a zero
twist when the follower stops and once more on shutdown.

The per-tick logic lives in :class:`FollowerCore`, shared with :mod:`rldwa.ros2.replay`, so it is
tested without ROS. rclpy is imported only when :class:`FollowerNode` is first used.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.config import Config, load_config
from rldwa.control import controllers
from rldwa.control.follower import PersonFollower
from rldwa.errors import RldwaError
from rldwa.ros2.core import CONTROL_RATE, FollowerCore, FrameNames
from rldwa.ros2.params import (
    CONFIG_GROUPS,
    DEFAULT_SETTINGS,
    NODE_KEYS,
    NODE_NAME,
    NodeSettings,
    load_ros_params,
    node_settings,
)
from rldwa.types import STOP, Command
from rldwa.world.grid import OccupancyGrid

__all__ = ["CONTROL_RATE", "FollowerCore", "FrameNames", "extent_grid", "load_map",
           "make_follower", "run_node"]

RCLPY_MISSING = (
    "rclpy is not available: source a ROS 2 installation (e.g. /opt/ros/humble/setup.bash)"
)


# ---------------------------------------------------------------------- building the stack
def extent_grid(
    points: np.ndarray, margin: float = 5.0, resolution: float = 0.05
) -> OccupancyGrid:
    """An obstacle-free grid covering ``points`` plus ``margin``, unknown cells not obstacles.

    Used when no map is given: the global planner then plans straight through free space and the
    DWA avoids only the obstacles in the scan.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Positions to cover, m (non-finite rows are ignored).
    margin : float
        Free border around their bounding box, m.
    resolution : float
        Cell size, m.

    Raises
    ------
    RldwaError
        No finite point.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        raise RldwaError("no finite robot position to build a map around (give --map)")
    lo = pts.min(axis=0) - margin
    hi = pts.max(axis=0) + margin
    return OccupancyGrid.empty(
        (float(hi[0] - lo[0]), float(hi[1] - lo[1])), resolution, (float(lo[0]), float(lo[1])),
        unknown_is_obstacle=False,
    )


def load_map(path: str | Path | None) -> OccupancyGrid | None:
    """A map_server map, or ``None`` for an empty path."""
    if path is None or str(path) == "":
        return None
    return OccupancyGrid.from_yaml(path)


def make_follower(
    grid: OccupancyGrid,
    controller: str = "omni-rl",
    policy: str | Path | None = None,
    config: Config | str | Path | None = None,
) -> PersonFollower:
    """The :class:`PersonFollower` of a named controller (``omni-rl``, ``omni-p``, ``omni-dwa``,
    ``diff``).

    Raises
    ------
    RldwaError
        Unknown controller, bad policy or config file.
    """
    cfg = config if isinstance(config, Config) else load_config(
        None if config is None or str(config) == "" else config
    )
    return controllers.make_follower(controller, grid, cfg, policy or None)


# ---------------------------------------------------------------------- rclpy
def import_rclpy() -> Any:
    """Import and return ``rclpy``, or raise the one-line :data:`RCLPY_MISSING` error."""
    try:
        import rclpy
    except ImportError:
        raise RldwaError(RCLPY_MISSING) from None
    return rclpy


def build_core(settings: NodeSettings, config: Config) -> FollowerCore:
    """The :class:`FollowerCore` of the node's settings (map, controller, frames, ...)."""
    grid = load_map(settings.map)
    if grid is None:
        grid = extent_grid(np.zeros((1, 2)), margin=0.5 * settings.free_size)
    follower = make_follower(grid, settings.controller, settings.policy or None, config)
    return FollowerCore(follower, settings.rate, frames=settings.frames,
                        initial_pose=settings.pose, tf_wait=settings.tf_wait)


_NODE_CLASS: type | None = None


def _node_class() -> type:
    """Build :class:`FollowerNode` on first use (it subclasses ``rclpy.node.Node``)."""
    global _NODE_CLASS
    if _NODE_CLASS is not None:
        return _NODE_CLASS
    import_rclpy()
    from geometry_msgs.msg import PointStamped, Twist
    from nav_msgs.msg import Odometry as OdometryMsg
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan as LaserScanMsg
    from tf2_msgs.msg import TFMessage

    from rldwa.ros2 import convert
    from rldwa.ros2.tf import tf_message_transforms

    class FollowerNode(Node):
        """rclpy node: ``/scan``, ``/odom``, ``/person``, TF -> :class:`FollowerCore` ->
        ``/cmd_vel``.

        ``settings`` are the parameters' defaults; ROS parameter overrides (``-p name:=value``,
        ``--params-file``, a launch file's ``parameters``) win.
        """

        def __init__(self, settings: NodeSettings = DEFAULT_SETTINGS,
                     node_name: str = NODE_NAME) -> None:
            super().__init__(node_name, allow_undeclared_parameters=True,
                             automatically_declare_parameters_from_overrides=True)
            settings, config = node_settings(self._read_parameters(settings), settings)
            self.settings = settings
            self.core = build_core(settings, config)
            self._twist_type = Twist
            self._mode = ""
            self.cmd_pub = self.create_publisher(Twist, "cmd_vel", 10)
            self._subscribe_sensors(qos_profile_sensor_data)
            self._subscribe_tf()
            self.timer = self.create_timer(self.core.period, self._on_timer)
            self.get_logger().info(
                f"following with {settings.controller} at {settings.rate:g} Hz in frame "
                f"{settings.world_frame}, map {settings.map or '(none: free)'}"
            )

        def _read_parameters(self, settings: NodeSettings) -> dict[str, Any]:
            """Declared node parameters (defaults from ``settings``) and config overrides."""
            values: dict[str, Any] = {}
            for name in NODE_KEYS:
                default = getattr(settings, name)
                if isinstance(default, tuple):  # a ROS array cannot be empty: NaN = unset
                    if not self.has_parameter(name):
                        self.declare_parameter(name, list(default) or [math.nan] * 3)
                    v = [float(e) for e in self.get_parameter(name).value]
                    values[name] = v if all(math.isfinite(e) for e in v) else []
                    continue
                if not self.has_parameter(name):
                    self.declare_parameter(name, default)
                values[name] = self.get_parameter(name).value
            for name, param in self.get_parameters_by_prefix("").items():
                if name.split(".")[0] in CONFIG_GROUPS:
                    values[name] = param.value
            return values

        def _subscribe_sensors(self, qos: Any) -> None:
            """``scan``, ``odom`` and ``person``: one place to add more (camera topics)."""
            core = self.core
            self.create_subscription(LaserScanMsg, "scan", lambda m: core.on_scan(
                convert.laserscan_to_scan(m), m.header.frame_id), qos)
            self.create_subscription(OdometryMsg, "odom", lambda m: core.on_odom(
                convert.odometry_to_odom(m), m.header.frame_id, m.child_frame_id), qos)
            self.create_subscription(PointStamped, "person", lambda m: core.on_person(
                convert.point_to_person(m), m.header.frame_id), qos)

        def _subscribe_tf(self) -> None:
            """``/tf`` (volatile) and ``/tf_static`` (transient local, depth 100: tf2's QoS)."""
            from rclpy.qos import DurabilityPolicy, QoSProfile

            core = self.core
            self.create_subscription(TFMessage, "/tf", lambda m: core.on_tf(
                tf_message_transforms(m)), 100)
            static_qos = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(TFMessage, "/tf_static", lambda m: core.on_tf(
                tf_message_transforms(m), static=True), static_qos)

        def now_seconds(self) -> float:
            """The node clock (ROS time: ``/clock`` under ``use_sim_time``), s."""
            return self.get_clock().now().nanoseconds * 1e-9

        def publish(self, cmd: Command) -> None:
            """Publish ``cmd`` on ``/cmd_vel`` (non-finite -> zero)."""
            self.cmd_pub.publish(convert.fill_twist(self._twist_type(), cmd))

        def publish_stop(self) -> None:
            """Publish a zero twist."""
            self.publish(STOP)

        def _on_timer(self) -> None:
            try:
                out = self.core.tick(self.now_seconds())
            except Exception:
                self.publish_stop()
                raise
            self.publish(out.command)
            text = f"{out.mode}: {out.reason}" if out.reason else out.mode
            key = re.sub(r"[-+]?\d+(\.\d+)?", "#", text)  # "stale (0.55 s old)": log once
            if key != self._mode:
                self._mode = key
                self.get_logger().info(text)

    _NODE_CLASS = FollowerNode
    return FollowerNode


def __getattr__(name: str) -> Any:
    if name == "FollowerNode":
        return _node_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run_node(
    map_path: str | Path | None = None,
    controller: str = "omni-rl",
    policy: str | Path | None = None,
    config: str | Path | None = None,
    ros_args: Sequence[str] = (),
    params: str | Path | None = None,
) -> int:
    """Spin a :class:`FollowerNode` until Ctrl-C; a zero twist is published before exiting.

    ``params`` is a ``ros__parameters`` YAML (:func:`rldwa.ros2.params.load_ros_params`): it is
    checked here (one-line error) and handed to rclpy as ``--params-file``, so ``-p`` overrides
    still win. ``rclpy`` is initialised without its SIGINT handler (where supported) so the
    context is still valid when the final stop is published.
    """
    base = NodeSettings(map=str(map_path or ""), controller=controller,
                        policy=str(policy or ""), config=str(config or ""))
    args = list(ros_args)
    if params is not None:
        node_settings(load_ros_params(params), base)  # fail now, in one line
        if "--ros-args" not in args:
            args = ["--ros-args", *args]
        args += ["--params-file", str(params)]
    rclpy = import_rclpy()
    argv = ["rldwa", *args]
    try:
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except (ImportError, TypeError):  # older rclpy
        rclpy.init(args=argv)
    node = None
    try:
        node = _node_class()(base)
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            try:
                node.publish_stop()
            finally:
                node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
