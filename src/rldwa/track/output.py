"""Output of ``rldwa track``: CSV / JSON rows and annotated frames (video or image folder).

One row per detected person per frame, columns :data:`COLUMNS` (``x``, ``y`` are metres in the
camera's robot frame: x forward, y left; NaN without depth). CSV writes NaN as an empty field,
JSON as ``null``. Everything is written atomically: an error leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from rldwa.atomic import atomic_write_text
from rldwa.errors import RldwaError
from rldwa.perception.frames import FrameResult

COLUMNS = ("frame", "track_id", "x1", "y1", "x2", "y2", "cx", "cy", "depth_m", "x", "y",
           "is_target")
#: COCO-17 limbs drawn on annotated frames.
LIMBS = ((5, 6), (5, 7), (7, 9), (6, 8), (8, 10), (5, 11), (6, 12), (11, 12), (11, 13),
         (13, 15), (12, 14), (14, 16), (0, 1), (0, 2), (1, 3), (2, 4))
TARGET_RGB = (0, 220, 0)
OTHER_RGB = (255, 160, 0)
JOINT_RGB = (255, 0, 0)


def result_rows(frame: int, result: FrameResult) -> list[dict[str, Any]]:
    """The rows of one frame: a dict per person with the :data:`COLUMNS` keys."""
    rows = []
    for p in result.people:
        row: dict[str, Any] = {"frame": int(frame)}
        for key in COLUMNS[1:]:
            v = getattr(p, key)
            if key == "is_target":
                row[key] = int(bool(v))
            elif key == "track_id":
                row[key] = int(v)
            else:
                row[key] = float(v) if math.isfinite(v) else None
        rows.append(row)
    return rows


def rows_to_csv(rows: list[dict[str, Any]]) -> str:
    """CSV text with a header; ``None`` as an empty field, floats with 4 decimals."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if r[k] is None else (f"{r[k]:.4f}" if isinstance(r[k], float) else r[k])
                    for k in COLUMNS])
    return buf.getvalue()


def rows_to_json(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """``{"meta": ..., "rows": [...]}`` as JSON text."""
    return json.dumps({"meta": meta, "rows": rows}, indent=1, allow_nan=False) + "\n"


def write_rows(path: Path | None, rows: list[dict[str, Any]], fmt: str, meta: dict[str, Any]
               ) -> str:
    """Write to ``path`` (atomically) or return the text for stdout when ``path`` is None."""
    text = rows_to_json(rows, meta) if fmt == "json" else rows_to_csv(rows)
    if path is not None:
        atomic_write_text(path, text)
    return text


def annotate(rgb: np.ndarray, result: FrameResult, min_score: float = 0.3) -> np.ndarray:
    """A copy of ``rgb`` with every person's box (green: target), skeleton and C."""
    from skimage.draw import disk, line, rectangle_perimeter

    out = rgb.copy()
    h, w = out.shape[:2]
    for kp in result.keypoints:
        ok = kp.detected(min_score)
        for a, b in LIMBS:
            if ok[a] and ok[b]:
                (x0, y0), (x1, y1) = kp.xy[a], kp.xy[b]
                rr, cc = line(int(y0), int(x0), int(y1), int(x1))
                keep = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
                out[rr[keep], cc[keep]] = JOINT_RGB
    for p in result.people:
        colour = TARGET_RGB if p.is_target else OTHER_RGB
        for grow in (0, 1):
            rr, cc = rectangle_perimeter((p.y1 - grow, p.x1 - grow), end=(p.y2 + grow, p.x2 + grow),
                                         shape=(h, w), clip=True)
            out[rr, cc] = colour
        if math.isfinite(p.cx):
            rr, cc = disk((p.cy, p.cx), 4, shape=(h, w))
            out[rr, cc] = colour
    return out


class AnnotationWriter:
    """Annotated frames to a video (``.mp4``/``.avi``, OpenCV) or an image folder (PNG).

    Written to a temporary sibling and moved into place by :meth:`commit`; :meth:`abort` (or an
    exception inside the ``with`` block) removes it.
    """

    def __init__(self, path: Path, fps: float = 30.0) -> None:
        self.path = Path(path)
        self.fps = float(fps)
        self.video = self.path.suffix.lower() in (".mp4", ".avi")
        self._writer: Any = None
        self._count = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.video:
                fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.",
                                           suffix=self.path.suffix)
                os.close(fd)
                self._tmp = Path(tmp)
            else:
                self._tmp = Path(tempfile.mkdtemp(dir=self.path.parent,
                                                  prefix=f".{self.path.name}."))
        except OSError as exc:
            raise RldwaError(f"cannot write annotations {self.path}: {exc.strerror or exc}") \
                from None

    def write(self, rgb: np.ndarray) -> None:
        """Append one annotated frame."""
        if self.video:
            import cv2

            if self._writer is None:
                fourcc = cv2.VideoWriter_fourcc(*("mp4v" if self.path.suffix == ".mp4"
                                                  else "MJPG"))
                self._writer = cv2.VideoWriter(str(self._tmp), fourcc, self.fps,
                                               (rgb.shape[1], rgb.shape[0]))
                if not self._writer.isOpened():
                    raise RldwaError(f"cannot write video {self.path}")
            self._writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))
        else:
            from skimage import io as skio

            skio.imsave(self._tmp / f"{self._count:06d}.png", rgb, check_contrast=False)
        self._count += 1

    def commit(self) -> Path:
        """Move the result into place (replacing an older one)."""
        if self._writer is not None:
            self._writer.release()
        if self.video:
            os.replace(self._tmp, self.path)
        else:
            if self.path.exists():
                shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
            os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Remove the partial output."""
        if self._writer is not None:
            self._writer.release()
        with contextlib.suppress(OSError):
            shutil.rmtree(self._tmp) if self._tmp.is_dir() else self._tmp.unlink()


__all__ = ["COLUMNS", "AnnotationWriter", "annotate", "result_rows", "rows_to_csv",
           "rows_to_json", "write_rows"]
