"""The ROS 2 host of the follower: ``FollowerNode`` (rclpy) around a ROS-free ``FollowerCore``.

Topics (DESIGN.md section 5; relative names, so they resolve to these in the root namespace and
follow ``--ros-args -r`` remappings and namespaces):

- subscribes ``/scan`` (``sensor_msgs/msg/LaserScan``), ``/odom`` (``nav_msgs/msg/Odometry``) and
  ``/person`` (``geometry_msgs/msg/PointStamped``, odom frame), with the sensor-data QoS (best
  effort, which also matches reliable publishers);
- publishes ``/cmd_vel`` (``geometry_msgs/msg/Twist``) from a timer at ``rate`` (20 Hz).

Parameters: ``map`` (map_server YAML; empty: an obstacle-free grid of ``free_size`` metres around
the odom origin with unknown cells free, so the DWA avoids only what the LiDAR sees), ``controller``
(``omni-rl``, ``omni-p``, ``omni-dwa``, ``diff``), ``policy`` (SAC policy file; empty: the
shipped one),
``config`` (rldwa parameter YAML, :func:`rldwa.config.load_config`), ``rate`` (Hz), ``free_size``.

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
from rldwa.control.follower import FollowerInput, FollowerOutput, PersonFollower
from rldwa.errors import RldwaError
from rldwa.types import STOP, Command, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

RCLPY_MISSING = (
    "rclpy is not available: source a ROS 2 installation (e.g. /opt/ros/humble/setup.bash)"
)
CONTROL_RATE = 20.0
FREE_SIZE = 40.0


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


# ---------------------------------------------------------------------- the per-tick logic
class FollowerCore:
    """Latest-message buffering and the control tick, free of ROS.

    Callbacks store the newest scan and odometry (each tick uses the latest of each, however old:
    the follower's watchdog judges their age) and the newest person measurement received since
    the previous tick (``None`` if there was none; when several arrive within one period only the
    last is used). :meth:`tick` runs one :meth:`PersonFollower.step` at time ``now``.

    If the clock jumps back by more than ``jump_back`` seconds (a bag played again, a simulator
    reset) the follower is reset and the buffered messages are dropped, so no estimate built on
    the old timeline is used.

    Parameters
    ----------
    follower : PersonFollower
        The stack to step.
    rate : float
        Control rate, Hz.
    jump_back : float
        Backward clock jump that resets the follower, s.
    """

    def __init__(
        self, follower: PersonFollower, rate: float = CONTROL_RATE, jump_back: float = 1.0
    ) -> None:
        if not (rate > 0 and math.isfinite(rate)):
            raise RldwaError(f"control rate must be a positive number of Hz, got {rate}")
        self.follower = follower
        self.rate = float(rate)
        self.jump_back = float(jump_back)
        self.reset()

    @property
    def period(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate

    def reset(self) -> None:
        """Forget the buffered messages and restart the follower."""
        self.follower.reset()
        self.scan: LaserScan | None = None
        self.odom: Odometry | None = None
        self.person: PersonMeasurement | None = None
        self.last_time: float | None = None
        self.last_output = FollowerOutput(STOP, "stop", "not started")

    def on_scan(self, scan: LaserScan) -> None:
        """Store the newest scan."""
        self.scan = scan

    def on_odom(self, odom: Odometry) -> None:
        """Store the newest odometry."""
        self.odom = odom

    def on_person(self, person: PersonMeasurement) -> None:
        """Store the newest person measurement (consumed by the next tick)."""
        self.person = person

    def tick(self, now: float) -> FollowerOutput:
        """One control step at time ``now`` (s, the clock of the message stamps)."""
        if self.last_time is not None and now < self.last_time - self.jump_back:
            self.reset()
        person, self.person = self.person, None
        out = self.follower.step(FollowerInput(float(now), self.odom, self.scan, person))
        self.last_time = float(now)
        self.last_output = out
        return out


# ---------------------------------------------------------------------- rclpy
def import_rclpy() -> Any:
    """Import and return ``rclpy``, or raise the one-line :data:`RCLPY_MISSING` error."""
    try:
        import rclpy
    except ImportError:
        raise RldwaError(RCLPY_MISSING) from None
    return rclpy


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

    from rldwa.ros2.convert import (
        fill_twist,
        laserscan_to_scan,
        odometry_to_odom,
        point_to_person,
    )

    class FollowerNode(Node):
        """rclpy node: ``/scan``, ``/odom``, ``/person`` -> :class:`FollowerCore` -> ``/cmd_vel``.

        Keyword arguments are the parameters' defaults; ``--ros-args -p name:=value`` overrides.
        """

        def __init__(
            self,
            *,
            map_path: str = "",
            controller: str = "omni-rl",
            policy: str = "",
            config: str = "",
            rate: float = CONTROL_RATE,
            free_size: float = FREE_SIZE,
            node_name: str = "rldwa_follower",
        ) -> None:
            super().__init__(node_name)
            map_path = str(self.declare_parameter("map", str(map_path)).value)
            controller = str(self.declare_parameter("controller", controller).value)
            policy = str(self.declare_parameter("policy", str(policy)).value)
            config = str(self.declare_parameter("config", str(config)).value)
            rate = float(self.declare_parameter("rate", float(rate)).value)
            free_size = float(self.declare_parameter("free_size", float(free_size)).value)
            grid = load_map(map_path)
            if grid is None:
                grid = extent_grid(np.zeros((1, 2)), margin=0.5 * free_size)
            self.core = FollowerCore(make_follower(grid, controller, policy, config), rate)
            self._twist_type = Twist
            self._mode = ""
            self.cmd_pub = self.create_publisher(Twist, "cmd_vel", 10)
            qos = qos_profile_sensor_data
            self.create_subscription(
                LaserScanMsg, "scan", lambda m: self.core.on_scan(laserscan_to_scan(m)), qos
            )
            self.create_subscription(
                OdometryMsg, "odom", lambda m: self.core.on_odom(odometry_to_odom(m)), qos
            )
            self.create_subscription(
                PointStamped, "person", lambda m: self.core.on_person(point_to_person(m)), qos
            )
            self._fill = fill_twist
            self.timer = self.create_timer(self.core.period, self._on_timer)
            self.get_logger().info(
                f"following with {controller} at {rate:g} Hz, map {map_path or '(none: free)'}"
            )

        def now_seconds(self) -> float:
            """The node clock (ROS time: ``/clock`` under ``use_sim_time``), s."""
            return self.get_clock().now().nanoseconds * 1e-9

        def publish(self, cmd: Command) -> None:
            """Publish ``cmd`` on ``/cmd_vel`` (non-finite -> zero)."""
            self.cmd_pub.publish(self._fill(self._twist_type(), cmd))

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
) -> int:
    """Spin a :class:`FollowerNode` until Ctrl-C; a zero twist is published before exiting.

    ``rclpy`` is initialised without its SIGINT handler (where supported) so the context is still
    valid when the final stop is published.
    """
    rclpy = import_rclpy()
    args = ["rldwa", *ros_args]
    try:
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (ImportError, TypeError):  # older rclpy
        rclpy.init(args=args)
    node = None
    try:
        node = _node_class()(
            map_path=str(map_path or ""), controller=controller, policy=str(policy or ""),
            config=str(config or ""),
        )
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
