"""The ``rldwa replay`` and ``rldwa ros2`` subcommands: their parsers and their commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rldwa.cli_args import check_output_file, pose_arg
from rldwa.errors import RldwaError

__all__ = ["ALL_STOPPED", "add_ros2_parsers", "cmd_replay", "cmd_ros2"]

ALL_STOPPED = 3  # rldwa replay: every tick stopped (output still written)


def cmd_replay(args: argparse.Namespace) -> int:
    """``rldwa replay``: a recording through the follower, open loop; exit 3 if all stopped."""
    import time

    from rldwa.control.controllers import check_controller
    from rldwa.geometry import Pose2D
    from rldwa.ros2.core import FrameNames
    from rldwa.ros2.node import extent_grid, load_map, make_follower
    from rldwa.ros2.replay import (
        MAP_MARGIN,
        OPEN_LOOP,
        check_frames,
        parse_remap,
        read_bag,
        records_to_csv,
        replay_messages,
        stamp_hint,
        summarise,
        write_records,
    )

    check_output_file(args.out, "--out", (".csv", ".json"))
    check_controller(args.controller)
    remap = parse_remap(args.remap)
    grid = load_map(args.map)
    if args.camera:  # the person from the colour + aligned depth topics, not /person
        from rldwa.ros2.camera import make_camera_path
        from rldwa.ros2.camera_replay import read_camera_bag

        if len(args.bag) != 1 or remap:
            raise RldwaError("--camera reads one bag and takes no --remap (its topics are "
                             "realsense-ros' /camera/color/image_raw, "
                             "/camera/aligned_depth_to_color/image_raw, "
                             "/camera/color/camera_info)")
        camera = make_camera_path(args.pose_backend, str(args.camera_file)
                                  if args.camera_file else None)
        messages = read_camera_bag(args.bag[0], camera_path=camera, restamp=args.restamp)
    else:
        messages = read_bag(args.bag, restamp=args.restamp, remap=remap)
    notes: list[str] = []
    if grid is None and messages.grid is not None:
        grid = messages.grid
        notes.append("planning on the bag's /map (frame map)")
    world = args.world_frame or ("map" if grid is not None else "odom")
    frames = FrameNames(world, args.odom_frame or "", args.base_frame or "")
    pose = Pose2D(*args.initial_pose) if args.initial_pose else None
    check_frames(messages, frames, pose)
    if grid is None:
        grid = extent_grid(messages.positions(), margin=MAP_MARGIN)
    follower = make_follower(grid, args.controller, args.policy, args.params)
    if messages.counts["person"] == 0:
        notes.append("the camera never located the person" if args.camera else
                     "the bag has no person topic (/person): the person is never seen")
    if messages.counts["odom"] == 0:
        notes.append("the bag has no odometry (/odom): the robot stands still at the odom origin")
    t0 = time.perf_counter()
    records = replay_messages(messages, follower, frames=frames, initial_pose=pose, notices=notes)
    wall = time.perf_counter() - t0
    hint = stamp_hint(messages, args.restamp)
    if args.out is None:
        sys.stdout.write(records_to_csv(records))
    else:
        meta = {"bag": [str(b) for b in args.bag], "controller": args.controller, "rate_hz": 20.0,
                "map": str(args.map) if args.map else None, "restamp": bool(args.restamp),
                "remap": remap, "messages": messages.counts,
                "camera": args.pose_backend if args.camera else None}
        write_records(records, args.out, meta)
    log = sys.stdout if args.out is not None else sys.stderr
    modes = {m: sum(r.mode == m for r in records) for m in ("follow", "search", "stop")}
    print(f"replayed {len(records)} ticks ({messages.end - messages.start:.1f} s of bag, "
          f"{messages.counts}) in {wall:.2f} s ({len(records) / max(wall, 1e-9):.0f} ticks/s): "
          + ", ".join(f"{m} {n}" for m, n in modes.items()), file=log)
    for mode, why, n in summarise(records)[:8]:
        print(f"  {mode}: {why or '(ok)'} ({n} ticks)", file=log)
    for note in [*notes, hint, OPEN_LOOP]:
        if note:
            print(f"  note: {note}", file=log)
    if args.out is not None:
        print(f"wrote {args.out}", file=log)
    if records and modes["stop"] == len(records):
        top = summarise(records)[0][1]
        sys.stderr.write(f"rldwa: warning: every one of the {len(records)} ticks stopped "
                         f"({top}){'; ' + hint if hint else ''} (exit code {ALL_STOPPED})\n")
        return ALL_STOPPED
    return 0


def cmd_ros2(args: argparse.Namespace) -> int:
    """``rldwa ros2``: the follower as a ROS 2 node (the params file is checked before rclpy)."""
    from rldwa.ros2.node import import_rclpy, run_node

    if args.params is not None:  # check the file before needing ROS
        from rldwa.ros2.params import load_ros_params, node_settings

        node_settings(load_ros_params(args.params))
    import_rclpy()  # fail first, in one line, without ROS
    ros_args = ["--ros-args", *args.ros_args] if args.ros_args else []
    return run_node(args.map, args.controller, args.policy, args.config, ros_args,
                    params=args.params)


def add_ros2_parsers(sub: Any) -> None:
    """Add ``replay`` and ``ros2`` to the ``rldwa`` subparsers ``sub``."""
    p = sub.add_parser("replay", help="replay a rosbag2 through the follower (commands out)",
                       description="Replay a recording through the follower (open loop). Exit "
                       "code 0; 2 on bad input; 3 when every tick stopped (the output is "
                       "still written).")
    p.add_argument("bag", type=Path, nargs="+", help="rosbag2 folder or file (sqlite3 or mcap) "
                   "or ROS 1 .bag with /scan and optionally /odom, /person, /tf, /tf_static; "
                   "several are merged (a recording plus a person track)")
    p.add_argument("--map", type=Path, help="map_server YAML (default: the bag's /map if any, "
                   "else free space around the odometry; the DWA avoids the scan's obstacles)")
    p.add_argument("--controller", default="omni-rl", help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--params", type=Path, help="rldwa parameter YAML (config overrides)")
    p.add_argument("--out", type=Path, help="write the commands here (.csv or .json); "
                   "default: CSV on stdout")
    p.add_argument("--restamp", action="store_true",
                   help="use the recording times as stamps (headers on another clock)")
    p.add_argument("--remap", nargs="+", action="extend", default=[], metavar="OLD:=NEW",
                   help="read bag topic OLD as NEW, as ros2 bag play does (/right_scan:=/scan)")
    p.add_argument("--initial-pose", type=pose_arg, metavar="X,Y,THETA",
                   help="with --map: the robot's pose in the map at the start (instead of "
                   "map -> odom from /tf)")
    p.add_argument("--world-frame", help="frame to plan in (default: map with --map, else odom)")
    p.add_argument("--odom-frame", help="odometry frame (default: from /odom)")
    p.add_argument("--base-frame", help="robot base frame (default: /odom's child frame)")
    p.add_argument("--camera", action="store_true",
                   help="locate the person from the bag's camera topics (colour, aligned "
                   "depth, camera_info: pose keypoints -> SORT -> C -> depth) instead of /person")
    p.add_argument("--pose-backend", default="mediapipe",
                   help="with --camera: pose estimator (default mediapipe, the 'pose' extra)")
    p.add_argument("--camera-file", type=Path,
                   help="with --camera: camera YAML (range and mount; default the D435 mount)")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("ros2", help="run the follower as a ROS 2 node (needs rclpy)")
    p.add_argument("--map", type=Path, help="map_server YAML (default: free space)")
    p.add_argument("--controller", default="omni-rl", help="omni-rl, omni-p, omni-dwa, diff")
    p.add_argument("--policy", type=Path, help="SAC policy .npz (default: the shipped one)")
    p.add_argument("--params", type=Path, help="ros__parameters YAML (Nav2 style: node "
                   "parameters and config groups; ros/rldwa_ros/config/follower.yaml)")
    p.add_argument("--config", type=Path, help="rldwa parameter YAML (config overrides)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="everything after it goes to rclpy (-p name:=value, -r from:=to)")
    p.set_defaults(func=cmd_ros2)
