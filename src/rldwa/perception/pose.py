"""Pose estimators: an RGB frame -> one :class:`~rldwa.perception.keypoints.Keypoints` per person.

Every backend implements :class:`PoseEstimator` (``estimate(rgb) -> list[Keypoints]``, COCO-17
order, pixel coordinates of the frame, scores in [0, 1]) and is built by name with
:func:`make_estimator`, so callers (``rldwa track``, the ROS 2 camera path, the benchmarks) never
import a backend. A new backend is one :func:`register_backend` call, or, from another package,
an entry point in the group ``rldwa.pose_backends`` whose object is the factory.

Backends shipped here:

- ``mediapipe`` (the optional ``pose`` extra, ``mediapipe==0.10.21``, the last release whose wheel
  ships the pose models, so nothing is downloaded at run time): BlazePose, "full" model
  (``model_complexity=1``). Its 33 landmarks are mapped to COCO-17 with
  :data:`MEDIAPIPE_TO_COCO`; a joint's score is MediaPipe's ``visibility``. The legacy
  ``solutions.pose`` graph finds one person per frame; so the wheel's two models (person
  detector + landmark model) are packed in memory (:func:`mediapipe_bundle`) into the bundle the
  MediaPipe Tasks ``PoseLandmarker`` reads, which finds up to ``max_people`` people per frame.
  ``mode="video"`` uses its tracking between frames (faster; frames must come in time order),
  ``mode="image"`` treats each frame on its own.
"""

from __future__ import annotations

import functools
import io
import zipfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rldwa.errors import RldwaError
from rldwa.perception.keypoints import NUM_KEYPOINTS, Keypoints

#: For each COCO-17 joint, the index of the MediaPipe/BlazePose landmark (of 33) it is:
#: nose 0, eyes 2/5 (centre of each eye), ears 7/8, shoulders 11/12, elbows 13/14, wrists 15/16,
#: hips 23/24, knees 25/26, ankles 27/28 (MediaPipe's left/right are the person's, as COCO's).
MEDIAPIPE_TO_COCO: tuple[int, ...] = (0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)
#: Entry-point group searched for third-party backends.
ENTRY_POINT_GROUP = "rldwa.pose_backends"
POSE_MISSING = ("the mediapipe pose backend needs the 'pose' extra: "
                "pip install 'rldwa[pose]' (mediapipe==0.10.21, numpy<2)")


class PoseError(RldwaError):
    """A pose backend is unknown, not installed, or got an invalid frame."""


@runtime_checkable
class PoseEstimator(Protocol):
    """What every pose backend provides."""

    name: str

    def estimate(self, rgb: np.ndarray) -> list[Keypoints]:
        """People in an RGB frame.

        Parameters
        ----------
        rgb : numpy.ndarray
            (H, W, 3) uint8, RGB order.

        Returns
        -------
        list of Keypoints
            One per detected person: (17, 2) pixel coordinates ``(u, v)`` of the frame and (17,)
            scores in [0, 1] (0 and NaN pixels for joints not found).
        """
        ...

    def close(self) -> None:
        """Release the backend's resources."""
        ...


PoseFactory = Callable[..., PoseEstimator]
_BACKENDS: dict[str, PoseFactory] = {}


def register_backend(name: str, factory: PoseFactory) -> None:
    """Make ``make_estimator(name, **options)`` call ``factory(**options)``."""
    _BACKENDS[str(name)] = factory


def _entry_points() -> dict[str, Any]:
    try:
        return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    except Exception:  # broken metadata of an unrelated package: no plugins
        return {}


def available_backends() -> tuple[str, ...]:
    """Names :func:`make_estimator` accepts (registered here or as entry points)."""
    return tuple(sorted(set(_BACKENDS) | set(_entry_points())))


def make_estimator(name: str = "mediapipe", **options: Any) -> PoseEstimator:
    """Build the pose backend ``name`` with its ``options``.

    Raises
    ------
    PoseError
        Unknown name (the message lists the known ones) or the backend's package is missing.
    """
    factory = _BACKENDS.get(name)
    if factory is None:
        ep = _entry_points().get(name)
        if ep is None:
            raise PoseError(f"unknown pose backend {name!r}; known: "
                            f"{', '.join(available_backends())}")
        factory = ep.load()
    return factory(**options)


def check_frame(rgb: Any) -> np.ndarray:
    """The frame as a C-contiguous (H, W, 3) uint8 array, or :class:`PoseError` naming the fault."""
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1 or a.shape[1] < 1:
        raise PoseError(f"an RGB frame must be (H, W, 3), got shape {a.shape}")
    if a.dtype != np.uint8:
        raise PoseError(f"an RGB frame must be uint8, got {a.dtype}")
    return np.ascontiguousarray(a)


def landmarks_to_keypoints(landmarks: np.ndarray, width: int, height: int) -> Keypoints:
    """33 MediaPipe landmarks -> COCO-17 :class:`Keypoints` in pixels.

    Parameters
    ----------
    landmarks : numpy.ndarray
        (33, 3) rows ``(x, y, visibility)``: x, y normalised to [0, 1] by the image width and
        height (may lie outside for joints beyond the border), visibility in [0, 1].
    width, height : int
        Image size, px.
    """
    lm = np.asarray(landmarks, dtype=float).reshape(33, -1)[list(MEDIAPIPE_TO_COCO)]
    xy = lm[:, :2] * np.array([width, height], dtype=float)
    score = np.clip(np.nan_to_num(lm[:, 2], nan=0.0), 0.0, 1.0)
    xy[score <= 0.0] = np.nan
    assert xy.shape == (NUM_KEYPOINTS, 2)
    return Keypoints(xy, score)


# ---------------------------------------------------------------------- MediaPipe backend
def _import_mediapipe() -> Any:
    try:
        import mediapipe
    except ImportError as exc:
        raise PoseError(POSE_MISSING) from exc
    return mediapipe


@functools.lru_cache(maxsize=1)
def mediapipe_bundle() -> bytes:
    """The Tasks ``pose_landmarker`` bundle built from the models inside the mediapipe wheel.

    The wheel ships ``modules/pose_detection/pose_detection.tflite`` and
    ``modules/pose_landmark/pose_landmark_full.tflite`` (complexity 1) for its legacy graph. A
    ``.task`` file is a zip of the two under the names the Tasks graph expects, each with input
    normalisation metadata (the detector takes [-1, 1]: mean 127.5, std 127.5; the landmark model
    [0, 1]: mean 0, std 255, as the legacy graph's tensor converters do), written here with
    MediaPipe's own metadata writer. Nothing is downloaded.
    """
    mp = _import_mediapipe()
    from mediapipe.tasks.python.metadata.metadata_writers import metadata_writer

    root = Path(mp.__file__).parent / "modules"
    files = {
        "pose_detector.tflite": (root / "pose_detection" / "pose_detection.tflite", 127.5, 127.5),
        "pose_landmarks_detector.tflite":
            (root / "pose_landmark" / "pose_landmark_full.tflite", 0.0, 255.0),
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for name, (path, mean, std) in files.items():
            if not path.is_file():
                raise PoseError(f"mediapipe {mp.__version__} does not ship {path.name}; "
                                "install mediapipe==0.10.21")
            writer = metadata_writer.MetadataWriter.create(bytearray(path.read_bytes()))
            writer.add_general_info(path.stem)
            writer.add_image_input(norm_mean=[mean], norm_std=[std])
            model, _ = writer.populate()
            z.writestr(name, bytes(model))
    return buf.getvalue()


class MediaPipePose:
    """BlazePose (full, complexity 1) through MediaPipe Tasks, up to ``max_people`` per frame.

    Parameters
    ----------
    max_people : int
        Most people reported per frame.
    mode : {"video", "image"}
        ``video`` tracks between frames (timestamps must increase; see :meth:`estimate`),
        ``image`` runs the detector on every frame.
    min_detection, min_presence, min_tracking : float
        MediaPipe's confidence thresholds (its defaults 0.5).
    """

    name = "mediapipe"

    def __init__(
        self,
        max_people: int = 4,
        mode: str = "video",
        min_detection: float = 0.5,
        min_presence: float = 0.5,
        min_tracking: float = 0.5,
    ) -> None:
        if mode not in ("video", "image"):
            raise PoseError(f"mediapipe mode must be 'video' or 'image', got {mode!r}")
        if int(max_people) < 1:
            raise PoseError(f"max_people must be >= 1, got {max_people}")
        mp = _import_mediapipe()
        from mediapipe.tasks.python import BaseOptions, vision

        self._mp = mp
        self.mode = mode
        running = vision.RunningMode.VIDEO if mode == "video" else vision.RunningMode.IMAGE
        options = vision.PoseLandmarkerOptions(
            base_options=BaseOptions(model_asset_buffer=mediapipe_bundle()),
            running_mode=running,
            num_poses=int(max_people),
            min_pose_detection_confidence=float(min_detection),
            min_pose_presence_confidence=float(min_presence),
            min_tracking_confidence=float(min_tracking),
        )
        self._landmarker = vision.PoseLandmarker.create_from_options(options)
        self._last_ms = -1

    def estimate(self, rgb: np.ndarray, timestamp_ms: int | None = None) -> list[Keypoints]:
        """People in ``rgb`` (see :meth:`PoseEstimator.estimate`).

        ``timestamp_ms`` (video mode) is the frame time; by default one more than the last call's,
        and it is always raised to keep MediaPipe's strictly increasing order.
        """
        frame = check_frame(rgb)
        h, w = frame.shape[:2]
        image = self._mp.Image(image_format=self._mp.ImageFormat.SRGB, data=frame)
        if self.mode == "video":
            ts = self._last_ms + 1 if timestamp_ms is None else max(int(timestamp_ms),
                                                                    self._last_ms + 1)
            self._last_ms = ts
            result = self._landmarker.detect_for_video(image, ts)
        else:
            result = self._landmarker.detect(image)
        people = []
        for pose in result.pose_landmarks:
            lm = np.array([(p.x, p.y, p.visibility if p.visibility is not None else 0.0)
                           for p in pose], dtype=float)
            people.append(landmarks_to_keypoints(lm, w, h))
        return people

    def close(self) -> None:
        """Close the MediaPipe graph."""
        self._landmarker.close()


register_backend("mediapipe", MediaPipePose)


def pose_available(name: str = "mediapipe") -> bool:
    """Whether backend ``name`` can be built here (its package imports)."""
    if name == "mediapipe":
        try:
            _import_mediapipe()
        except PoseError:
            return False
        return True
    return name in available_backends()


__all__ = [
    "ENTRY_POINT_GROUP", "MEDIAPIPE_TO_COCO", "POSE_MISSING", "MediaPipePose", "PoseError",
    "PoseEstimator", "PoseFactory", "available_backends", "check_frame", "landmarks_to_keypoints",
    "make_estimator", "mediapipe_bundle", "pose_available", "register_backend",
]
