"""The ``rldwa track`` subcommand (parser and handler, registered by :mod:`rldwa.cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def _positive_int(value: str) -> int:
    n = int(value)
    if n < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return n


def cmd_track(args: argparse.Namespace) -> int:
    """Run :func:`rldwa.track.run_track` from the parsed arguments."""
    from rldwa.perception.depth import load_camera_yaml
    from rldwa.ros2.camera import CameraTopics
    from rldwa.track import run_track

    camera = load_camera_yaml(args.camera) if args.camera else None
    topics = CameraTopics(args.image_topic, args.depth_topic, args.info_topic)
    options: dict[str, Any] = {"max_people": args.max_people} if args.pose == "mediapipe" else {}
    summary = run_track(args.input, out=args.out, fmt=args.format, annotate_path=args.annotate,
                        max_frames=args.max_frames, camera=camera, backend=args.pose,
                        backend_options=options, topics=topics, fps=args.fps,
                        progress=not args.quiet)
    if args.out is None:
        sys.stdout.write(summary.text)
        return 0
    people = len(summary.rows)
    print(f"tracked {summary.frames} frames ({summary.kind}): {people} person rows, target "
          f"located in {summary.target_frames} frames; wrote {args.out}"
          + (f" and {args.annotate}" if args.annotate else ""))
    return 0


def add_track_parser(sub: Any) -> None:
    """Add ``track`` to the subparsers ``sub`` of the ``rldwa`` command."""
    from rldwa.ros2.camera import DEFAULT_CAMERA_TOPICS as T

    p = sub.add_parser("track", help="run the perception pipeline on a video, image folder, "
                       "RealSense recording or rosbag2; one row per person per frame")
    p.add_argument("input", type=Path, help="video file, image folder, RealSense .bag/.db3, or "
                   "rosbag2 (folder, .db3, .mcap) with image, depth and camera_info topics")
    p.add_argument("--out", type=Path, help="CSV or JSON file (default: CSV on stdout)")
    p.add_argument("--format", choices=("csv", "json"), help="default: from --out's extension")
    p.add_argument("--annotate", type=Path, help="annotated frames: a .mp4/.avi video or a "
                   "folder of PNGs")
    p.add_argument("--max-frames", type=_positive_int, help="stop after N frames")
    p.add_argument("--camera", type=Path, help="camera YAML (ROS camera_info file or rldwa "
                   "camera: section, optional mount:); a stream's own intrinsics take precedence")
    p.add_argument("--pose", default="mediapipe", help="pose backend (default mediapipe)")
    p.add_argument("--max-people", type=_positive_int, default=4, help="people per frame")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of an image folder")
    p.add_argument("--image-topic", default=T.image, help="rosbag2 colour topic")
    p.add_argument("--depth-topic", default=T.depth, help="rosbag2 aligned depth topic")
    p.add_argument("--info-topic", default=T.info, help="rosbag2 camera_info topic")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_track)


__all__ = ["add_track_parser", "cmd_track"]
