"""SORT: Simple Online and Realtime Tracking (Bewley et al., ICIP 2016).

Each track is a Kalman filter with the paper's constant-velocity model on the box
``z = [u, v, s, r]`` (centre px, area px^2, aspect ratio w/h) with state
``x = [u, v, s, r, u', v', s']`` (the aspect ratio is taken as constant)::

    x_k+1 = F x_k + w,   F = [[I4, B], [0, I3]],  B = [[1,0,0],[0,1,0],[0,0,1],[0,0,0]]
    z_k   = H x_k + n,   H = [I4, 0]

with filterpy's defaults tuned as the reference implementation does: ``R = diag(1, 1, 10, 10)``,
``P0 = 10 diag(1, 1, 1, 1, 1000, 1000, 1000)``, ``Q = diag(1, 1, 1, 1, 0.01, 0.01, 0.0001)``.
The filter runs as two compiled loops over the tracks (:func:`rldwa.perception._kernels.kf_predict`,
``kf_update``) beside their NumPy batch references (:func:`kf_predict_reference`,
:func:`kf_update_reference`; equal to ~1e-12 relative, not to the bit):

- predict: ``x = F x``, ``P = F P F^T + Q`` (the area rate is zeroed first when it would make the
  area non-positive);
- update (Joseph form, as filterpy): ``S = H P H^T + R``, ``K = P H^T S^-1``,
  ``x = x + K (z - H x)``, ``P = (I - K H) P (I - K H)^T + K R K^T``.

One :meth:`SortTracker.update` per frame (also with no boxes):

1. predict every track; drop tracks whose predicted box is not finite;
2. associate detections to predicted boxes on IoU: when every detection and every track has at
   most one IoU above the threshold the pairs are taken directly, otherwise the assignment
   maximising total IoU (:func:`scipy.optimize.linear_sum_assignment` on ``-IoU``); pairs with
   ``IoU < iou_threshold`` are discarded;
3. matched tracks are updated, every unmatched detection starts a new track;
4. a track is reported when it was updated this frame and it is confirmed
   (``hit_streak >= min_hits``) or the tracker is in its first ``min_hits`` frames; tracks not
   updated for more than ``max_age`` frames are deleted.

**Durations** (``max_age_s`` given; :class:`rldwa.config.TrackingConfig`): the frame counts of
step 4 become times on the frames' stamps, so the tracker behaves the same at any frame rate:
a track is deleted when unmatched for longer than ``max_age_s`` (s); it is reported when
matched this frame and its current run of matches began at least ``confirm_s`` s ago (a run
begins at the creating frame, or at the missed frame before a re-match, as the reference's hit
streak counts matches: ``min_hits`` at rate ``r`` is ``confirm_s = min_hits / r``), or while the
tracker is younger than ``confirm_s`` (the reference's first ``min_hits`` frames). With
``keep_confirmed`` a track once confirmed stays confirmed until deleted (DeepSORT's
tentative/confirmed states), so a missed frame does not cost another ``confirm_s`` of silence.
The Kalman filter still steps once per frame.

Deviation from the reference (not reachable on valid input): rows that are not valid boxes
(:func:`valid_rows`: a non-finite value, a side below :data:`MIN_SIDE`, an area that overflows)
are dropped before association (the reference would divide by zero or propagate NaN).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from rldwa.perception import _kernels

#: Constant-velocity transition on [u, v, s, r, u', v', s'] (unit frame period).
F = np.eye(7)
F[0, 4] = F[1, 5] = F[2, 6] = 1.0
#: Measurement matrix: the filter observes [u, v, s, r].
H = np.eye(4, 7)
#: Measurement noise (filterpy identity, area and ratio x10).
R = np.diag([1.0, 1.0, 10.0, 10.0])
#: Process noise (filterpy identity, velocities x0.01, area rate x0.0001).
Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.0001])
#: Initial covariance (velocities unobserved: x1000, then all x10).
P0 = np.diag([10.0, 10.0, 10.0, 10.0, 10000.0, 10000.0, 10000.0])
#: Smallest box side accepted as a detection, px.
MIN_SIDE = 1e-6


_Q_DIAG = np.ascontiguousarray(np.diag(Q))
_R_DIAG = np.ascontiguousarray(np.diag(R))


def kf_predict_reference(x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The NumPy predict of every track: states (N, 7) and covariances (N, 7, 7) -> new ones.

    The tracker runs the compiled :func:`rldwa.perception._kernels.kf_predict` (equal to this
    to ~1e-12 relative, not to the bit: BLAS orders the sums differently).
    """
    x = x.copy()
    x[x[:, 6] + x[:, 2] <= 0, 6] = 0.0
    return x @ F.T, F @ p @ F.T + Q


def kf_update_reference(x: np.ndarray, p: np.ndarray, z: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The NumPy Joseph-form update of tracks (M, 7) / (M, 7, 7) with boxes ``z`` (M, 4)."""
    y = z - x[:, :4]
    pht = p[:, :, :4]  # P H^T
    s = pht[:, :4, :] + R  # H P H^T + R
    k = pht @ np.linalg.inv(s)
    x = x + np.einsum("nij,nj->ni", k, y)
    ikh = np.eye(7) - k @ H
    p = ikh @ p @ ikh.transpose(0, 2, 1) + k @ R @ k.transpose(0, 2, 1)
    return x, p


def valid_rows(dets: np.ndarray) -> np.ndarray:
    """(N,) bool: rows of (N, >=4) boxes that are finite with both sides >= :data:`MIN_SIDE`
    (compiled; :func:`valid_rows_reference`)."""
    return _kernels.valid_rows(_rows(dets), MIN_SIDE)


def valid_rows_reference(dets: np.ndarray) -> np.ndarray:
    """The NumPy :func:`valid_rows`."""
    d = np.asarray(dets, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        w = d[:, 2] - d[:, 0]
        h = d[:, 3] - d[:, 1]
        area = w * h
    return np.isfinite(d).all(axis=1) & (w >= MIN_SIDE) & (h >= MIN_SIDE) & np.isfinite(area)


def _rows(a: np.ndarray) -> np.ndarray:
    """``a`` as a 2-D float array (rows of box or state values)."""
    a = np.asarray(a, dtype=float)
    return a if a.ndim == 2 else a.reshape(len(a), -1)


def box_to_z(boxes: np.ndarray) -> np.ndarray:
    """Corner boxes (N, >=4) ``[x1, y1, x2, y2]`` px -> (N, 4) ``[u, v, s, r]`` (compiled)."""
    return _kernels.box_to_z(_rows(boxes))


def x_to_box(x: np.ndarray) -> np.ndarray:
    """States (N, >=4) -> (N, 4) corner boxes; NaN where ``s r < 0`` (compiled)."""
    return _kernels.x_to_box(_rows(x))


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of corner boxes ``a`` (N, >=4) and ``b`` (M, >=4) -> (N, M)
    (compiled)."""
    return _kernels.iou_matrix(_rows(a), _rows(b))


def box_to_z_reference(boxes: np.ndarray) -> np.ndarray:
    """The NumPy :func:`box_to_z` (the compiled kernel equals it bit for bit)."""
    b = np.asarray(boxes, dtype=float)
    w = b[:, 2] - b[:, 0]
    h = b[:, 3] - b[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack([b[:, 0] + 0.5 * w, b[:, 1] + 0.5 * h, w * h, w / h], axis=1)


def x_to_box_reference(x: np.ndarray) -> np.ndarray:
    """The NumPy :func:`x_to_box`."""
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.sqrt(x[:, 2] * x[:, 3])
        h = x[:, 2] / w
    return np.stack(
        [x[:, 0] - 0.5 * w, x[:, 1] - 0.5 * h, x[:, 0] + 0.5 * w, x[:, 1] + 0.5 * h], axis=1
    )


def iou_matrix_reference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The NumPy :func:`iou_matrix`."""
    a = np.asarray(a, dtype=float)[:, None, :4]
    b = np.asarray(b, dtype=float)[None, :, :4]
    iw = np.maximum(0.0, np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]))
    ih = np.maximum(0.0, np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]))
    inter = iw * ih
    area_a = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    area_b = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        return inter / (area_a + area_b - inter)


def associate(
    dets: np.ndarray, trks: np.ndarray, iou_threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Match detections to predicted track boxes on IoU (step 2 of the module docstring).

    Parameters
    ----------
    dets : numpy.ndarray
        (N, >=4) detection boxes, px.
    trks : numpy.ndarray
        (M, >=4) predicted track boxes, px.
    iou_threshold : float
        Minimum IoU of a kept match.

    Returns
    -------
    matches : numpy.ndarray
        (K, 2) int pairs ``[detection, track]``.
    unmatched_dets, unmatched_trks : numpy.ndarray
        Indices of the detections and tracks left unmatched.
    """
    n, m = len(dets), len(trks)
    if n == 0 or m == 0:
        return np.empty((0, 2), dtype=int), np.arange(n), np.arange(m)
    iou = iou_matrix(dets, trks)
    if n == 1 and m == 1 and np.isfinite(iou[0, 0]):
        # one box, one track (the common frame): the general path below matches them exactly
        # when IoU >= threshold (directly above it, through the assignment at it)
        if iou[0, 0] >= iou_threshold:
            return np.zeros((1, 2), dtype=int), np.empty(0, dtype=int), np.empty(0, dtype=int)
        return np.empty((0, 2), dtype=int), np.zeros(1, dtype=int), np.zeros(1, dtype=int)
    return _associate_iou(iou, iou_threshold)


def associate_reference(
    dets: np.ndarray, trks: np.ndarray, iou_threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`associate` without its one-box-one-track shortcut (the tests compare the two)."""
    n, m = len(dets), len(trks)
    if n == 0 or m == 0:
        return np.empty((0, 2), dtype=int), np.arange(n), np.arange(m)
    return _associate_iou(iou_matrix_reference(dets, trks), iou_threshold)


def _associate_iou(iou: np.ndarray, iou_threshold: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, m = iou.shape
    above = iou > iou_threshold
    if above.sum(1).max() == 1 and above.sum(0).max() == 1:
        pairs = np.argwhere(above)
    else:
        rows, cols = linear_sum_assignment(-iou)
        pairs = np.stack([rows, cols], axis=1)
    keep = iou[pairs[:, 0], pairs[:, 1]] >= iou_threshold
    matches = pairs[keep]
    det_free = np.ones(n, dtype=bool)
    det_free[matches[:, 0]] = False
    trk_free = np.ones(m, dtype=bool)
    trk_free[matches[:, 1]] = False
    return matches, np.flatnonzero(det_free), np.flatnonzero(trk_free)


def timed_states_reference(
    tsu: np.ndarray, t_upd: np.ndarray, t_run: np.ndarray, conf: np.ndarray, stamp: float,
    t_prev: float, confirm_s: float, keep_confirmed: bool, t0: float, max_age_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The NumPy duration bookkeeping of :meth:`SortTracker.update` (step 4 with ``max_age_s``):
    updates ``t_upd``, ``t_run``, ``conf`` in place; returns ``(report, alive)`` (M,) bool.
    The compiled :func:`rldwa.perception._kernels.timed_states` equals it bit for bit."""
    eps = 1e-9
    hit = tsu < 1
    born = np.isnan(t_upd)
    t_upd[hit] = stamp
    # a run begins at the creating frame, or at the frame before a re-match
    start = hit & np.isnan(t_run)
    t_run[start & born] = stamp
    t_run[start & ~born] = t_prev
    with np.errstate(invalid="ignore"):
        ran = hit & (stamp - t_run >= confirm_s - eps)
    if keep_confirmed:
        conf |= ran
        ran = hit & conf
    warm = stamp - t0 < confirm_s - eps
    report = ran | (hit & warm)
    alive = ~(stamp - t_upd > max_age_s + 1e-9)
    return report, alive


class SortTracker:
    """Multi-object box tracker, faithful to the SORT reference (see the module docstring).

    Parameters
    ----------
    max_age : int
        Frames a track survives without a matched detection.
    min_hits : int
        Consecutive matched frames before a track is reported.
    iou_threshold : float
        Minimum IoU for a detection-track match.
    max_age_s : float, optional
        Use durations (see the module docstring): a track unmatched longer than this is
        deleted, s. :meth:`update` then needs each frame's ``stamp``.
    confirm_s : float
        With ``max_age_s``: matched time before a track is reported, s.
    keep_confirmed : bool
        With ``max_age_s``: confirmed tracks stay confirmed until deleted.

    Attributes
    ----------
    frame_count : int
        Frames processed since construction or :meth:`reset`.
    last_detections : numpy.ndarray
        (M,) int: for each row of the last :meth:`update` output, the index of the input
        detection row that updated that track this frame.

    Examples
    --------
    >>> t = SortTracker()
    >>> t.update(np.array([[10.0, 20.0, 50.0, 120.0, 0.9]]))
    array([[ 10.,  20.,  50., 120.,   1.]])
    """

    def __init__(
        self,
        max_age: int = 1,
        min_hits: int = 3,
        iou_threshold: float = 0.3,
        *,
        max_age_s: float | None = None,
        confirm_s: float = 0.1,
        keep_confirmed: bool = False,
    ) -> None:
        if max_age < 0 or min_hits < 0:
            raise ValueError("max_age and min_hits must be non-negative")
        if max_age_s is not None and not (max_age_s >= 0 and confirm_s >= 0):
            raise ValueError("max_age_s and confirm_s must be non-negative")
        self.max_age = int(max_age)
        self.min_hits = int(min_hits)
        self.iou_threshold = float(iou_threshold)
        self.max_age_s = None if max_age_s is None else float(max_age_s)
        self.confirm_s = float(confirm_s)
        self.keep_confirmed = bool(keep_confirmed)
        self.reset()

    def reset(self) -> None:
        """Forget every track; ids restart at 1."""
        self.frame_count = 0
        self._next_id = 1
        self._x = np.empty((0, 7))
        self._p = np.empty((0, 7, 7))
        self._ids = np.empty(0, dtype=int)
        self._tsu = np.empty(0, dtype=int)  # time since update, frames
        self._hits = np.empty(0, dtype=int)
        self._streak = np.empty(0, dtype=int)
        self._age = np.empty(0, dtype=int)
        self._t_upd = np.empty(0)  # stamp of the last match, s (durations)
        self._t_run = np.empty(0)  # stamp at which the current run of matches began, s
        self._conf = np.empty(0, dtype=bool)
        self._t0: float | None = None
        self._t_frame: float | None = None  # stamp of the previous frame, s
        self._t_now: float | None = None
        self.last_detections = np.empty(0, dtype=int)

    @property
    def track_ids(self) -> np.ndarray:
        """Ids of every live track (reported or not), in creation order."""
        return self._ids.copy()

    @property
    def next_id(self) -> int:
        """The id the next new track will get (ids grow by one per new track)."""
        return int(self._next_id)

    def __len__(self) -> int:
        return len(self._ids)

    # ------------------------------------------------------------------ Kalman filter
    def _predict(self) -> np.ndarray:
        _kernels.kf_predict(self._x, self._p, _Q_DIAG)  # kf_predict_reference, in place
        self._age += 1
        self._streak[self._tsu > 0] = 0
        self._tsu += 1
        return x_to_box(self._x)

    def _kf_update(self, idx: np.ndarray, z: np.ndarray) -> None:
        _kernels.kf_update(self._x, self._p, idx, z, _R_DIAG)  # kf_update_reference, in place
        self._tsu[idx] = 0
        self._hits[idx] += 1
        self._streak[idx] += 1

    def _keep(self, mask: np.ndarray) -> None:
        self._x, self._p = self._x[mask], self._p[mask]
        self._ids, self._tsu = self._ids[mask], self._tsu[mask]
        self._hits, self._streak, self._age = self._hits[mask], self._streak[mask], self._age[mask]
        self._t_upd, self._t_run = self._t_upd[mask], self._t_run[mask]
        self._conf = self._conf[mask]

    # ------------------------------------------------------------------ one frame
    def update(self, dets: np.ndarray | None = None, stamp: float | None = None) -> np.ndarray:
        """Process one frame of detections.

        Parameters
        ----------
        dets : numpy.ndarray, optional
            (N, 5) ``[x1, y1, x2, y2, score]`` px (N may be 0; ``None`` means no boxes). Rows
            that are not valid boxes (:func:`valid_rows`) are ignored.
        stamp : float, optional
            Capture time of the frame, s; required with ``max_age_s`` (ignored otherwise).

        Returns
        -------
        numpy.ndarray
            (M, 5) ``[x1, y1, x2, y2, id]`` of the reported tracks (their filtered boxes), px;
            ids are positive integers, unique per tracker. Row order follows the reference
            (newest track first).
        """
        timed, stamp, d = self._begin_frame(dets, stamp)
        d, rows = _kernels.valid_detections(d, MIN_SIDE)  # d[valid_rows(d)] and those rows

        # compiled: sort_predict, sort_matched + kf_update (update_reference's statements; the
        # counters, which the filter does not read, before the filter update)
        pred, finite, every = _kernels.sort_predict(
            self._x, self._p, _Q_DIAG, self._tsu, self._age, self._streak, self._t_run, timed)
        if not every:
            self._keep(finite)
            pred = pred[finite]

        matches, new_dets, _ = associate(d, pred, self.iou_threshold)
        det_of = np.full(len(self._ids), -1, dtype=int)
        if len(matches):
            idx, z = _kernels.sort_matched(matches, d, rows, self._tsu, self._hits,
                                           self._streak, det_of)
            _kernels.kf_update(self._x, self._p, idx, z, _R_DIAG)
        if len(new_dets):
            det_of = self._birth(d[new_dets], det_of, rows[new_dets])

        if timed:
            report, alive = self._timed_states(stamp)  # type: ignore[arg-type]
            every = bool(alive.all())
        else:
            report, alive, every = _kernels.frame_states(
                self._tsu, self._streak, self.frame_count, self.min_hits, self.max_age)
        out, self.last_detections = _kernels.sort_report(report, self._x, self._ids, det_of)
        if not every:
            self._keep(alive)
        return out

    def _begin_frame(self, dets: np.ndarray | None, stamp: float | None
                     ) -> tuple[bool, float | None, np.ndarray]:
        """Count the frame and take its stamp (duration-based trackers need one); returns
        whether ages are durations, the stamp and the detections as (N, 5)."""
        timed = self.max_age_s is not None
        if timed:
            if stamp is None or not np.isfinite(stamp):
                raise ValueError("a duration-based SortTracker needs each frame's stamp")
            stamp = float(stamp)
            if self._t0 is None:
                self._t0 = stamp
            self._t_frame, self._t_now = self._t_now, stamp
        self.frame_count += 1
        d = np.empty((0, 5)) if dets is None else np.asarray(dets, dtype=float).reshape(-1, 5)
        return timed, stamp, d

    def _timed_states(self, stamp: float) -> tuple[np.ndarray, np.ndarray]:
        """Duration-based trackers: which tracks are reported and which live on this frame."""
        t_prev = self._t_frame if self._t_frame is not None else stamp
        return _kernels.timed_states(
            self._tsu, self._t_upd, self._t_run, self._conf, stamp, t_prev,
            self.confirm_s, self.keep_confirmed, self._t0, self.max_age_s)  # type: ignore[arg-type]

    def _birth(self, boxes: np.ndarray, det_of: np.ndarray, det_rows: np.ndarray) -> np.ndarray:
        """Start a track at each unmatched box (K, 5); returns ``det_of`` with their input
        rows ``det_rows`` appended."""
        k = len(boxes)
        x = np.zeros((k, 7))
        x[:, :4] = box_to_z(boxes)
        self._x = np.concatenate([self._x, x])
        self._p = np.concatenate([self._p, np.broadcast_to(P0, (k, 7, 7))])
        self._ids = np.concatenate([self._ids, self._next_id + np.arange(k)])
        self._next_id += k
        zeros = np.zeros(k, dtype=int)
        self._tsu = np.concatenate([self._tsu, zeros])
        self._hits = np.concatenate([self._hits, zeros])
        self._streak = np.concatenate([self._streak, zeros])
        self._age = np.concatenate([self._age, zeros])
        nan = np.full(k, np.nan)
        self._t_upd = np.concatenate([self._t_upd, nan])
        self._t_run = np.concatenate([self._t_run, nan])
        self._conf = np.concatenate([self._conf, np.zeros(k, dtype=bool)])
        return np.concatenate([det_of, det_rows])

    def update_reference(self, dets: np.ndarray | None = None,
                         stamp: float | None = None) -> np.ndarray:
        """:meth:`update` as NumPy statements (the compiled steps' reference; the tests run both
        on the same frames and compare outputs and states with ``==``)."""
        timed, stamp, d = self._begin_frame(dets, stamp)
        ok = valid_rows(d)
        rows = np.flatnonzero(ok)
        d = d[ok]

        if timed and len(self._ids):
            self._t_run[self._tsu > 0] = np.nan  # a missed frame ends the run of matches
        pred = self._predict()
        finite = np.isfinite(pred).all(axis=1)
        if not finite.all():
            self._keep(finite)
            pred = pred[finite]

        matches, new_dets, _ = associate(d, pred, self.iou_threshold)
        det_of = np.full(len(self._ids), -1, dtype=int)
        if len(matches):
            self._kf_update(matches[:, 1], box_to_z(d[matches[:, 0]]))
            det_of[matches[:, 1]] = rows[matches[:, 0]]
        if len(new_dets):
            det_of = self._birth(d[new_dets], det_of, rows[new_dets])

        if timed:
            report, alive = self._timed_states(stamp)  # type: ignore[arg-type]
        else:
            report = (self._tsu < 1) & (
                (self._streak >= self.min_hits) | (self.frame_count <= self.min_hits)
            )
            alive = self._tsu <= self.max_age
        idx = np.flatnonzero(report)[::-1]
        out = np.empty((len(idx), 5))
        out[:, :4] = x_to_box(self._x[idx])
        out[:, 4] = self._ids[idx]
        self.last_detections = det_of[idx]
        if not alive.all():
            self._keep(alive)
        return out


__all__ = ["MIN_SIDE", "SortTracker", "associate", "associate_reference", "box_to_z",
           "box_to_z_reference", "iou_matrix", "iou_matrix_reference", "timed_states_reference",
           "valid_rows", "valid_rows_reference", "x_to_box", "x_to_box_reference"]
