"""Appearance signatures that keep the followed person's identity: a torso colour histogram.

The signature of a person on a real frame is the normalised hue-saturation-value histogram of
their torso (the quadrilateral spanned by the shoulders and hips when detected, else the middle of
the person box), :func:`colour_histogram`; two signatures are compared with the Bhattacharyya
distance :func:`bhattacharyya` (0 identical, 1 disjoint). The hue bins are centred on the
primary hues (red does not split across 0 and 1), and the least saturated pixels (greys, whose
hue is noise) go by value only. Clothes colour is what a follower can
see from behind, where a face is not; the hue-saturation bins make it tolerant to brightness.
Any other signature (a re-identification embedding, the simulator's per-person feature vector)
plugs into the same place (:class:`~rldwa.perception.pipeline.PersonLocalizer`'s ``appearance``)
as long as it is a non-negative vector compared with :func:`bhattacharyya`, or unit vectors with
:func:`cosine_distance`.
"""

from __future__ import annotations

import numpy as np

from rldwa.perception.keypoints import (
    LEFT_HIP,
    LEFT_SHOULDER,
    MIN_SCORE,
    RIGHT_HIP,
    RIGHT_SHOULDER,
    Keypoints,
)

#: Histogram bins on hue, saturation, value.
BINS = (8, 4, 4)
#: Most pixels sampled from a region (a regular stride keeps the cost ~constant).
MAX_PIXELS = 1500


def torso_region(
    kp: Keypoints | None, box: tuple[float, float, float, float], min_score: float = MIN_SCORE
) -> tuple[int, int, int, int]:
    """Integer ``(x1, y1, x2, y2)`` px of the torso: shoulders-hips extent, else the box middle."""
    x1, y1, x2, y2 = box
    if kp is not None:
        ok = kp.detected(min_score)
        idx = [LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP]
        if ok[idx].all():
            xy = np.asarray(kp.xy, dtype=float)[idx]
            lo, hi = xy.min(axis=0), xy.max(axis=0)
            return int(lo[0]), int(lo[1]), int(np.ceil(hi[0])), int(np.ceil(hi[1]))
    w, h = x2 - x1, y2 - y1
    return (int(x1 + 0.25 * w), int(y1 + 0.2 * h), int(np.ceil(x2 - 0.25 * w)),
            int(np.ceil(y1 + 0.6 * h)))


def rgb_to_hsv(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 RGB -> (N, 3) HSV, each in [0, 1] (hue in [0, 1))."""
    c = np.asarray(rgb, dtype=float) / 255.0
    r, g, b = c[:, 0], c[:, 1], c[:, 2]
    v = c.max(axis=1)
    delta = v - c.min(axis=1)
    s = np.where(v > 0, delta / np.where(v > 0, v, 1.0), 0.0)
    d = np.where(delta > 0, delta, 1.0)
    h = np.where(v == r, (g - b) / d, np.where(v == g, 2.0 + (b - r) / d, 4.0 + (r - g) / d))
    h = np.where(delta > 0, (h / 6.0) % 1.0, 0.0)
    return np.stack([h, s, v], axis=1)


def colour_histogram(
    rgb: np.ndarray,
    box: tuple[float, float, float, float],
    kp: Keypoints | None = None,
    bins: tuple[int, int, int] = BINS,
) -> np.ndarray | None:
    """The person's torso colour signature.

    Parameters
    ----------
    rgb : numpy.ndarray
        (H, W, 3) uint8 frame.
    box : tuple of float
        Person box ``(x1, y1, x2, y2)``, px.
    kp : Keypoints, optional
        The person's joints (for the torso); without them the box middle is used.
    bins : tuple of int
        Bins on hue, saturation, value.

    Returns
    -------
    numpy.ndarray or None
        (prod(bins),) histogram summing to 1; ``None`` when the region holds no pixel.
    """
    h, w = rgb.shape[:2]
    x1, y1, x2, y2 = torso_region(kp, box)
    x1, x2 = max(x1, 0), min(x2, w)
    y1, y2 = max(y1, 0), min(y2, h)
    if x2 <= x1 or y2 <= y1:
        return None
    stride = max(1, int(np.ceil(np.sqrt((x2 - x1) * (y2 - y1) / MAX_PIXELS))))
    px = rgb[y1:y2:stride, x1:x2:stride].reshape(-1, 3)
    hsv = rgb_to_hsv(px)
    idx = np.minimum((hsv * np.array(bins)).astype(int), np.array(bins) - 1)
    # hue bins centred on red, orange, ... so that red does not split across 0 / 1
    idx[:, 0] = np.floor(hsv[:, 0] * bins[0] + 0.5).astype(int) % bins[0]
    idx[idx[:, 1] == 0, 0] = 0  # the least saturated bin: grey, hue meaningless

    flat = (idx[:, 0] * bins[1] + idx[:, 1]) * bins[2] + idx[:, 2]
    hist = np.bincount(flat, minlength=int(np.prod(bins))).astype(float)
    return hist / hist.sum()


def bhattacharyya(a: np.ndarray, b: np.ndarray) -> float:
    """Bhattacharyya distance ``sqrt(1 - sum sqrt(a_i b_i))`` of normalised histograms, [0, 1]."""
    bc = float(np.sum(np.sqrt(np.clip(a, 0, None) * np.clip(b, 0, None))))
    return float(np.sqrt(max(0.0, 1.0 - bc)))


def cosine_distance(a: np.ndarray, b: np.ndarray) -> float:
    """``(1 - cos(a, b)) / 2`` in [0, 1] (embedding vectors)."""
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na == 0.0 or nb == 0.0:
        return 1.0
    return 0.5 * (1.0 - float(np.dot(a, b)) / (na * nb))


__all__ = ["BINS", "MAX_PIXELS", "bhattacharyya", "colour_histogram", "cosine_distance",
           "rgb_to_hsv", "torso_region"]
