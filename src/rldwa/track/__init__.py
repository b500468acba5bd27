"""``rldwa track INPUT``: the perception pipeline on a recording, one row per person per frame.

:func:`run_track` opens the input (:mod:`rldwa.track.sources`), runs
:class:`~rldwa.perception.frames.FramePerception` on every frame (pose -> box -> SORT + gating +
appearance -> C -> depth -> position in the camera's robot frame, robot pose zero) and writes the
rows and the optional annotated frames (:mod:`rldwa.track.output`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

from rldwa.config import CameraConfig
from rldwa.errors import RldwaError
from rldwa.perception.depth import with_intrinsics
from rldwa.perception.frames import FramePerception
from rldwa.perception.pose import make_estimator
from rldwa.ros2.camera import DEFAULT_CAMERA_TOPICS, CameraTopics
from rldwa.track.output import AnnotationWriter, annotate, result_rows, write_rows
from rldwa.track.sources import open_source


class TrackSummary(NamedTuple):
    """What a run produced."""

    kind: str
    frames: int
    rows: list[dict[str, Any]]
    text: str
    target_frames: int


def run_track(
    input_path: str | Path,
    out: str | Path | None = None,
    fmt: str | None = None,
    annotate_path: str | Path | None = None,
    max_frames: int | None = None,
    camera: CameraConfig | None = None,
    backend: str = "mediapipe",
    backend_options: dict[str, Any] | None = None,
    topics: CameraTopics = DEFAULT_CAMERA_TOPICS,
    fps: float = 30.0,
    progress: bool = True,
) -> TrackSummary:
    """Track the people of a recording.

    Parameters
    ----------
    input_path : str or Path
        Video, image folder, RealSense recording or rosbag2.
    out : str or Path, optional
        CSV or JSON file (``None``: the text is returned, the command prints it).
    fmt : {"csv", "json"}, optional
        Default: from ``out``'s extension, else CSV.
    annotate_path : str or Path, optional
        ``.mp4``/``.avi`` video or a folder of PNGs with the boxes, skeletons and C drawn.
    max_frames : int, optional
        Stop after this many frames.
    camera : CameraConfig, optional
        Camera model (a ``--camera`` YAML); a stream's own intrinsics take precedence, its mount
        and range come from here. Default: the D435 colour stream of DESIGN.md.
    backend, backend_options
        Pose backend name and options (:func:`~rldwa.perception.pose.make_estimator`).
    topics : CameraTopics
        rosbag2 topic names.
    fps : float
        Frame rate of an image folder, Hz.
    progress : bool
        Show a tqdm progress bar on stderr.
    """
    if fmt is None:
        fmt = "json" if out is not None and Path(out).suffix.lower() == ".json" else "csv"
    if fmt not in ("csv", "json"):
        raise RldwaError(f"unknown output format {fmt!r} (csv, json)")
    if max_frames is not None and max_frames < 1:
        raise RldwaError(f"--max-frames must be >= 1, got {max_frames}")
    kind, frames = open_source(input_path, topics=topics, fps=fps)
    base = camera or CameraConfig()
    options = {"mode": "video", **(backend_options or {})}
    estimator = make_estimator(backend, **options)
    perception = FramePerception(estimator, base)
    writer = AnnotationWriter(Path(annotate_path), fps) if annotate_path is not None else None
    rows: list[dict[str, Any]] = []
    n = targets = 0
    bar = None
    try:
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=max_frames, unit="frame", desc=f"track {kind}", leave=False)
        for frame in frames:
            if max_frames is not None and n >= max_frames:
                break
            cam = base
            if frame.camera is not None:
                cam = with_intrinsics(frame.camera, base)
            elif (frame.rgb.shape[1], frame.rgb.shape[0]) != (base.width, base.height) \
                    and camera is None:
                cam = _scaled(base, frame.rgb.shape[1], frame.rgb.shape[0])
            result = perception.process(frame.rgb, frame.depth, frame.stamp, camera=cam)
            rows.extend(result_rows(frame.index, result))
            targets += result.target is not None
            if writer is not None:
                writer.write(annotate(frame.rgb, result))
            n += 1
            if bar is not None:
                bar.update(1)
        if n == 0:
            raise RldwaError(f"{input_path}: no frame to track")
        meta = {"input": str(input_path), "kind": kind, "frames": n, "backend": backend,
                "columns_units": "px for boxes and C, m for depth_m, x (forward), y (left)"}
        text = write_rows(Path(out) if out is not None else None, rows, fmt, meta)
        if writer is not None:
            writer.commit()
            writer = None
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.abort()
        perception.close()
    return TrackSummary(kind, n, rows, text, targets)


def _scaled(base: CameraConfig, width: int, height: int) -> CameraConfig:
    """The default camera's field of view at another image size (no --camera given)."""
    import dataclasses

    sx, sy = width / base.width, height / base.height
    return dataclasses.replace(base, width=width, height=height, fx=base.fx * sx,
                               fy=base.fy * sy, cx=base.cx * sx, cy=base.cy * sy)


__all__ = ["TrackSummary", "run_track"]
