"""Keeping the followed person's identity among others: gating on the predicted position and an
appearance signature.

SORT associates boxes by IoU only, so when two people cross in the image it can hand the
followed person's track id to the other one. :class:`TargetIdentity` checks every measurement
the lock produces, and chooses among the candidates when the lock is lost:

- **position gate**: the target's predicted position ``q = q_last + v (t - t_last)`` (``v`` an
  exponentially smoothed finite-difference velocity, the prediction limited to
  ``max_predict`` s); a candidate at ``p`` is admissible when
  ``|p - q| <= gate + max_speed (t - t_last)`` (m);
- **appearance**: the target's signature ``s`` (the mean of accepted features, an exponential
  moving average with weight ``ema``, renormalised); a candidate with feature ``f`` is admissible
  when the cosine similarity ``s . f >= min_similarity``. In the simulator the feature is a noisy
  per-person vector (:mod:`rldwa.sim.people`); on real frames any fixed-length descriptor of the
  person's box fits, e.g. :func:`colour_histogram` (a hue-saturation histogram of the box) or a
  re-id embedding. Without features only the position gate applies.

Among admissible candidates the least ``|p - q| / gate_now + (1 - s . f)`` wins.
"""

from __future__ import annotations

import math

import numpy as np


def colour_histogram(image: np.ndarray, box: tuple[float, float, float, float],
                     hue_bins: int = 8, sat_bins: int = 4) -> np.ndarray:
    """A unit-norm hue-saturation histogram (hue_bins * sat_bins,) of an RGB box (appearance hook).

    Parameters
    ----------
    image : ndarray, shape (H, W, 3)
        RGB image, uint8 or float in [0, 1].
    box : (x1, y1, x2, y2)
        Pixel box, clipped to the image; its middle half (the torso) is used.
    """
    img = np.asarray(image)
    h, w = img.shape[:2]
    x1, y1, x2, y2 = box
    cx, cy, bw, bh = (x1 + x2) / 2, (y1 + y2) / 2, (x2 - x1) / 4, (y2 - y1) / 4
    c0, c1 = int(max(0, math.floor(cx - bw))), int(min(w, math.ceil(cx + bw)))
    r0, r1 = int(max(0, math.floor(cy - bh))), int(min(h, math.ceil(cy + bh)))
    n = hue_bins * sat_bins
    if c1 <= c0 or r1 <= r0:
        return np.full(n, 1.0 / math.sqrt(n))
    patch = img[r0:r1, c0:c1, :3].astype(float).reshape(-1, 3)
    if np.issubdtype(img.dtype, np.integer):
        patch /= 255.0
    mx, mn = patch.max(axis=1), patch.min(axis=1)
    delta = mx - mn
    sat = np.where(mx > 0, delta / np.maximum(mx, 1e-12), 0.0)
    r, g, b = patch.T
    safe = np.maximum(delta, 1e-12)
    hue = np.select([mx == r, mx == g], [((g - b) / safe) % 6, (b - r) / safe + 2],
                    (r - g) / safe + 4) / 6.0
    hi = np.minimum((hue * hue_bins).astype(int), hue_bins - 1)
    si = np.minimum((sat * sat_bins).astype(int), sat_bins - 1)
    hist = np.bincount(hi * sat_bins + si, minlength=n).astype(float)
    return hist / max(float(np.linalg.norm(hist)), 1e-12)


class TargetIdentity:
    """The followed person's last position, velocity and appearance signature (module docstring).

    Parameters
    ----------
    gate : float
        Base radius of the position gate, m.
    max_speed : float
        Growth of the gate while unseen, m/s.
    min_similarity : float
        Least cosine similarity of a feature to the signature.
    ema : float
        Weight of a new feature in the signature, (0, 1].
    max_predict : float
        The position is extrapolated at most this long, s.
    """

    def __init__(self, gate: float = 0.75, max_speed: float = 1.5, min_similarity: float = 0.8,
                 ema: float = 0.1, max_predict: float = 1.0) -> None:
        self.gate = float(gate)
        self.max_speed = float(max_speed)
        self.min_similarity = float(min_similarity)
        self.ema = float(ema)
        self.max_predict = float(max_predict)
        self.reset()

    def reset(self) -> None:
        """Forget the person."""
        self.last_xy: np.ndarray | None = None
        self.last_stamp = -math.inf
        self.velocity = np.zeros(2)
        self.signature: np.ndarray | None = None

    def predict(self, stamp: float) -> np.ndarray | None:
        """Predicted position (2,) at ``stamp`` (s), m, or None before the first acceptance."""
        if self.last_xy is None:
            return None
        dt = min(max(stamp - self.last_stamp, 0.0), self.max_predict)
        return self.last_xy + self.velocity * dt

    def gate_at(self, stamp: float) -> float:
        """The position gate's radius at ``stamp``, m."""
        return self.gate + self.max_speed * max(stamp - self.last_stamp, 0.0)

    def similarity(self, feature: np.ndarray | None) -> float:
        """Cosine similarity of ``feature`` to the signature (1 without either)."""
        if feature is None or self.signature is None:
            return 1.0
        f = np.asarray(feature, dtype=float).reshape(-1)
        if f.shape != self.signature.shape or not np.isfinite(f).all():
            return 1.0
        return float(f @ self.signature / max(float(np.linalg.norm(f)), 1e-12))

    def cost(self, p: np.ndarray, feature: np.ndarray | None, stamp: float) -> float:
        """``|p - q| / gate + (1 - similarity)``, or inf when outside the gate or unlike."""
        q = self.predict(stamp)
        sim = self.similarity(feature)
        if sim < self.min_similarity:
            return math.inf
        if q is None:
            return 1.0 - sim
        g = self.gate_at(stamp)
        d = float(np.hypot(*(np.asarray(p, float) - q)))
        return math.inf if d > g else d / g + (1.0 - sim)

    def accept(self, p: np.ndarray, feature: np.ndarray | None, stamp: float) -> None:
        """Take ``p`` (m) at ``stamp`` (s) as the target: update position, velocity, signature."""
        p = np.asarray(p, dtype=float).reshape(2)
        if self.last_xy is not None and stamp > self.last_stamp:
            dt = stamp - self.last_stamp
            v = (p - self.last_xy) / dt
            speed = float(np.hypot(*v))
            if speed > self.max_speed:
                v *= self.max_speed / speed
            self.velocity = 0.7 * self.velocity + 0.3 * v if dt < self.max_predict else v * 0.0
        self.last_xy, self.last_stamp = p, float(stamp)
        if feature is not None:
            f = np.asarray(feature, dtype=float).reshape(-1)
            if np.isfinite(f).all() and np.linalg.norm(f) > 0:
                f = f / np.linalg.norm(f)
                if self.signature is None or self.signature.shape != f.shape:
                    self.signature = f
                else:
                    s = (1.0 - self.ema) * self.signature + self.ema * f
                    self.signature = s / max(float(np.linalg.norm(s)), 1e-12)


__all__ = ["TargetIdentity", "colour_histogram"]
