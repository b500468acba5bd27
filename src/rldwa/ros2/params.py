"""Node parameters: a Nav2-style ``ros__parameters`` YAML for ``rldwa ros2 --params``.

The file has the layout ``ros2 run ... --params-file`` and a launch file's ``parameters=[...]``
read (``ros/rldwa_ros/config/follower.yaml`` is the shipped example)::

    rldwa_follower:            # the node name, or /** for every node
      ros__parameters:
        controller: omni-rl
        map: ""                # map_server YAML; empty: free space, the LiDAR's obstacles only
        world_frame: odom      # map with a map (then map -> odom from TF or initial_pose)
        follow:                # any rldwa config group (rldwa.config), as nested parameters
          truncate_distance: 1.0

Nested keys are ROS parameter names with dots (``follow.truncate_distance``), as rclpy sees
them. :func:`node_settings` splits them into the node's own settings and an rldwa
:class:`~rldwa.config.Config`; an unknown name is an error naming it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from rldwa.config import Config, load_config
from rldwa.errors import ConfigError
from rldwa.geometry import Pose2D
from rldwa.ros2.core import CONTROL_RATE, TF_WAIT, FrameNames

NODE_NAME = "rldwa_follower"
FREE_SIZE = 40.0
CONFIG_GROUPS = tuple(f.name for f in dataclasses.fields(Config))


@dataclasses.dataclass(frozen=True)
class NodeSettings:
    """What the node is built from (every field a ROS parameter of the same name).

    Attributes
    ----------
    map : str
        map_server YAML ("" for free space of ``free_size`` m around the odom origin).
    controller : str
        ``omni-rl``, ``omni-p``, ``omni-dwa`` or ``diff``.
    policy : str
        SAC policy file ("" for the shipped one).
    config : str
        An rldwa parameter YAML merged under the nested groups ("" for none).
    rate : float
        Control rate, Hz.
    free_size : float
        Side of the free map without ``map``, m.
    world_frame, odom_frame, base_frame : str
        :class:`rldwa.ros2.core.FrameNames` (empty odom/base: from the odometry messages).
    initial_pose : tuple of float
        ``[x, y, theta]`` of the robot in the map at the first odometry (m, rad), fixing
        ``map -> odom``; empty: from TF.
    tf_wait : float
        How long a message waits for its transform, s.
    """

    map: str = ""
    controller: str = "omni-rl"
    policy: str = ""
    config: str = ""
    rate: float = CONTROL_RATE
    free_size: float = FREE_SIZE
    world_frame: str = "odom"
    odom_frame: str = ""
    base_frame: str = ""
    initial_pose: tuple[float, ...] = ()
    tf_wait: float = TF_WAIT

    @property
    def frames(self) -> FrameNames:
        """The frame names."""
        return FrameNames(self.world_frame, self.odom_frame, self.base_frame)

    @property
    def pose(self) -> Pose2D | None:
        """The initial pose, or None."""
        return Pose2D(*self.initial_pose) if self.initial_pose else None


NODE_KEYS = tuple(f.name for f in dataclasses.fields(NodeSettings))
DEFAULT_SETTINGS = NodeSettings()


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as dotted ROS parameter names: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def load_ros_params(path: str | Path, node_name: str = NODE_NAME) -> dict[str, Any]:
    """The flat parameters of ``node_name`` (and of ``/**``) in a ``ros__parameters`` YAML.

    Raises
    ------
    ConfigError
        Missing or unreadable file, no ``ros__parameters`` for the node.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read parameter file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        line = str(exc).replace("\n", " ")
        raise ConfigError(f"parameter file {path} is not valid YAML: {line}") from None
    if not isinstance(doc, Mapping):
        raise ConfigError(f"parameter file {path}: expected '{node_name}: {{ros__parameters: "
                          f"...}}' at the top")
    out: dict[str, Any] = {}
    found = False
    for key in ("/**", node_name, f"/{node_name}"):
        block = doc.get(key)
        if isinstance(block, Mapping) and isinstance(block.get("ros__parameters"), Mapping):
            out.update(flatten(block["ros__parameters"]))
            found = True
    if not found:
        raise ConfigError(f"parameter file {path} has no '{node_name}: ros__parameters:' (or "
                          f"'/**:') block; top-level keys: {', '.join(map(str, doc)) or 'none'}")
    return out


def node_settings(params: Mapping[str, Any], base: NodeSettings = DEFAULT_SETTINGS
                  ) -> tuple[NodeSettings, Config]:
    """Split flat parameters into :class:`NodeSettings` and a :class:`Config`.

    Keys of rclpy itself (``use_sim_time``, ``qos_overrides.*``) are ignored.

    Raises
    ------
    ConfigError
        An unknown parameter, a value of the wrong type, a bad config value.
    """
    node: dict[str, Any] = {}
    groups: dict[str, dict[str, Any]] = {}
    for name, value in params.items():
        if name == "use_sim_time" or name.startswith("qos_overrides."):
            continue
        head, _, rest = name.partition(".")
        if rest and head in CONFIG_GROUPS:
            groups.setdefault(head, {})[rest] = value
        elif name in NODE_KEYS:
            node[name] = value
        else:
            raise ConfigError(f"unknown parameter {name!r}; node parameters: "
                              f"{', '.join(NODE_KEYS)}; or a config group "
                              f"({', '.join(CONFIG_GROUPS)}) as group.field")
    settings = _node(node, base)
    cfg = load_config(settings.config or None)
    if groups:
        cfg = load_config(groups, base=cfg)
    return settings, cfg


def _node(values: Mapping[str, Any], base: NodeSettings) -> NodeSettings:
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(NodeSettings):
        if f.name not in values:
            continue
        v = values[f.name]
        default = getattr(base, f.name)
        if isinstance(default, tuple):
            if v is None or v == "" or v == []:
                v = ()
            elif not (isinstance(v, list | tuple) and len(v) == 3
                      and all(isinstance(e, int | float) and math.isfinite(e) for e in v)):
                raise ConfigError(f"parameter {f.name} must be [x, y, theta] (m, rad), got {v!r}")
            changes[f.name] = tuple(float(e) for e in v)
        elif isinstance(default, float):
            bad = isinstance(v, bool) or not isinstance(v, int | float)
            if bad or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"parameter {f.name} must be a positive number, got {v!r}")
            changes[f.name] = float(v)
        else:
            if not isinstance(v, str):
                raise ConfigError(f"parameter {f.name} must be a string, got {v!r}")
            changes[f.name] = v
    return dataclasses.replace(base, **changes)
