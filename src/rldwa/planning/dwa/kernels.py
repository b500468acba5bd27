"""Compiled (numba) kernels of the DWA cycle, each beside the plain NumPy reference it replaces.

Per-call overhead, not arithmetic, bounds a DWA cycle of 100 candidates in NumPy (DESIGN.md
section 6): ~60 small array operations of a few microseconds each. These kernels do the same
arithmetic in one compiled loop each and give **bit-identical** results to the NumPy references
(the tests compare them with ``==``), so a seeded closed-loop run does not change by a bit:

* no ``fastmath`` (no reassociation, no fused multiply-add), the same operation order as the
  NumPy expressions;
* only the transcendental functions that numba and NumPy take from the same library here
  (``sin``, ``cos``, ``sqrt``, ``hypot``, ``%``). ``exp``: NumPy's float64 ``exp`` is libm's
  except on a CPU with AVX512F, where NumPy has its own SIMD ``exp`` (last-bit differences);
  the one kernel that takes ``exp`` (the fused obstacle critic,
  :func:`rldwa.planning.dwa.clearance.obstacle_scores`) is therefore bit-identical to its
  reference on other CPUs (this machine: AVX2) and within a few ulp on those; NumPy's
  pairwise-summed mean is reproduced in its order
  (:func:`~rldwa.planning.dwa.clearance.pairwise_sum`).

Kernels
-------
:func:`linspace_grid`
    The regular sample grid of the dynamic window (``np.linspace`` + ``np.meshgrid``).
:func:`ramp_rollout`
    Acceleration-ramped (and braked) rollouts of the retreat and step-aside planners.
:func:`rollout`
    Constant-twist rollouts (:func:`rldwa.geometry.integrate_twist` at every time), with the
    trigonometry computed once per distinct yaw rate (one for the holonomic DWA, whose candidates
    share the executed omega).
:func:`nearest_vertex`
    Nearest path vertex and its distance for many points.
:func:`forward_points`
    PathAlign's point ``d_f`` ahead of each rollout's end.
:func:`relevant_points`
    Scan points that can be within the obstacle critic's cap of some pose.
:func:`person_distances`
    Each rollout pose's distance to the nearest predicted person (the person-proximity critic).
:func:`end_nearest_vertex`, :func:`forward_nearest_vertex`, :func:`progress_left`
    The path critics' queries in one call each.
:func:`combine_scores`
    The planner's weighted sum over the critics, first rejecting critic and argmin.
:func:`finite_row_mask`
    The finite rows of the path and scan inputs.

The obstacle critic's fused kernel lives with the clearance code
(:func:`rldwa.planning.dwa.clearance.obstacle_scores`).
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.geometry import integrate_twist
from rldwa.jit import njit_cached


# ---------------------------------------------------------------------------- samples
@njit_cached()
def _linspace(a: float, b: float, n: int) -> np.ndarray:
    """``np.linspace(a, b, n)`` operation for operation (NumPy 2's algorithm)."""
    out = np.empty(n)
    div = n - 1
    delta = b - a
    if div > 0:
        step = delta / div
        for k in range(n):
            out[k] = (k / div * delta if step == 0.0 else k * step) + a
        out[n - 1] = b
    else:
        for k in range(n):
            out[k] = k * delta + a
    return out


@njit_cached()
def linspace_grid(window: np.ndarray, counts: np.ndarray, fixed_omega: float,
                  mode: int) -> np.ndarray:
    """Candidate twists (N, 3) on the regular grid over ``window`` (3, 2).

    ``mode`` 0: holonomic, ``counts[0] x counts[1]`` (vx, vy) with ``omega = fixed_omega``;
    1: holonomic sampling omega, ``counts[0] x counts[1] x counts[2]``; 2: differential,
    ``counts[0] x counts[2]`` (vx, omega), vy = 0. Order: vx slowest, omega fastest.
    """
    vx = _linspace(window[0, 0], window[0, 1], counts[0])
    nx = counts[0]
    if mode == 0:
        vy = _linspace(window[1, 0], window[1, 1], counts[1])
        out = np.empty((nx * counts[1], 3))
        k = 0
        for i in range(nx):
            for j in range(counts[1]):
                out[k, 0] = vx[i]
                out[k, 1] = vy[j]
                out[k, 2] = fixed_omega
                k += 1
        return out
    vw = _linspace(window[2, 0], window[2, 1], counts[2])
    if mode == 1:
        vy = _linspace(window[1, 0], window[1, 1], counts[1])
        out = np.empty((nx * counts[1] * counts[2], 3))
        k = 0
        for i in range(nx):
            for j in range(counts[1]):
                for m in range(counts[2]):
                    out[k, 0] = vx[i]
                    out[k, 1] = vy[j]
                    out[k, 2] = vw[m]
                    k += 1
        return out
    out = np.empty((nx * counts[2], 3))
    k = 0
    for i in range(nx):
        for m in range(counts[2]):
            out[k, 0] = vx[i]
            out[k, 1] = 0.0
            out[k, 2] = vw[m]
            k += 1
    return out


def linspace_grid_reference(window: np.ndarray, counts: np.ndarray, fixed_omega: float,
                            mode: int) -> np.ndarray:
    """NumPy reference of :func:`linspace_grid` (``np.linspace`` and ``np.meshgrid``)."""
    vx = np.linspace(window[0, 0], window[0, 1], int(counts[0]))
    if mode == 1:
        vy = np.linspace(window[1, 0], window[1, 1], int(counts[1]))
        vw = np.linspace(window[2, 0], window[2, 1], int(counts[2]))
        gx, gy, gw = np.meshgrid(vx, vy, vw, indexing="ij")
        return np.column_stack((gx.ravel(), gy.ravel(), gw.ravel()))
    if mode == 0:
        vy = np.linspace(window[1, 0], window[1, 1], int(counts[1]))
        gx, gy = np.meshgrid(vx, vy, indexing="ij")
        return np.column_stack((gx.ravel(), gy.ravel(), np.full(gx.size, fixed_omega)))
    vw = np.linspace(window[2, 0], window[2, 1], int(counts[2]))
    gx, gw = np.meshgrid(vx, vw, indexing="ij")
    return np.column_stack((gx.ravel(), np.zeros(gx.size), gw.ravel()))


# ---------------------------------------------------------------------------- rollout
@njit_cached()
def rollout(x: float, y: float, theta: float, twists: np.ndarray, times: np.ndarray
            ) -> np.ndarray:
    """Poses (N, T, 3) of each constant twist (N, 3) from ``(x, y, theta)`` at ``times`` (T,).

    :func:`rldwa.geometry.integrate_twist` for every (candidate, time), with the trigonometric
    terms (which depend on omega and t only) reused while consecutive candidates share omega.
    """
    n = twists.shape[0]
    t_len = times.shape[0]
    out = np.empty((n, t_len, 3))
    s_th = math.sin(theta)
    c_th = math.cos(theta)
    two_pi = 2.0 * math.pi
    # Trigonometric terms per distinct yaw rate (the holonomic DWA has one, the others a few
    # dozen): s, c, cos(mid), sin(mid), wrapped theta, and the straight-line flag, per time.
    max_k = 64
    ws = np.empty(max_k)
    table = np.empty((max_k, 5, t_len))
    small = np.empty((max_k, t_len), dtype=np.bool_)
    n_w = 0
    for i in range(n):
        vx = twists[i, 0]
        vy = twists[i, 1]
        w = twists[i, 2]
        slot = -1
        for m in range(n_w):
            if ws[m] == w:
                slot = m
                break
        if slot < 0:
            slot = n_w if n_w < max_k else max_k - 1  # beyond max_k distinct: recompute
            if n_w < max_k:
                n_w += 1
            ws[slot] = w
            for k in range(t_len):
                dt = times[k]
                th1 = theta + w * dt
                small[slot, k] = abs(w * dt) < 1e-6
                table[slot, 0, k] = math.sin(th1) - s_th
                table[slot, 1, k] = math.cos(th1) - c_th
                mid = theta + 0.5 * w * dt
                table[slot, 2, k] = math.cos(mid)
                table[slot, 3, k] = math.sin(mid)
                table[slot, 4, k] = (th1 + math.pi) % two_pi - math.pi
        for k in range(t_len):
            dt = times[k]
            if small[slot, k]:
                cm = table[slot, 2, k]
                sm = table[slot, 3, k]
                dx = (vx * cm - vy * sm) * dt
                dy = (vx * sm + vy * cm) * dt
            else:
                s = table[slot, 0, k]
                c = table[slot, 1, k]
                dx = (vx * s + vy * c) / w
                dy = (-vx * c + vy * s) / w
            out[i, k, 0] = x + dx
            out[i, k, 1] = y + dy
            out[i, k, 2] = table[slot, 4, k]
    return out


def rollout_reference(x: float, y: float, theta: float, twists: np.ndarray, times: np.ndarray
                      ) -> np.ndarray:
    """NumPy reference of :func:`rollout`: :func:`integrate_twist` broadcast over (N, T)."""
    tw = np.asarray(twists, dtype=float).reshape(-1, 3)
    t = np.asarray(times, dtype=float)[None, :]
    px, py, pth = integrate_twist(x, y, theta, tw[:, 0:1], tw[:, 1:2], tw[:, 2:3], t)  # type: ignore[arg-type]
    return np.stack(np.broadcast_arrays(px, py, pth), axis=-1)


@njit_cached()
def ramp_rollout(x: float, y: float, theta: float, v0: np.ndarray, twists: np.ndarray,
                 brake: np.ndarray, acc: np.ndarray, hold_omega: bool, holonomic: bool,
                 h: float, n_sub: int, times: np.ndarray) -> np.ndarray:
    """Poses (N, T, 3) of acceleration-ramped (and braked) rollouts, heading unwrapped.

    :meth:`rldwa.planning.dwa.ramp.RampTrajectoryGenerator.rollout_ramp_reference` operation
    for operation (bit-identical): per candidate, the body velocity at the ``n_sub`` substep
    midpoints ``h (k + 1/2)`` ramps from ``v0`` toward the sample at ``acc`` until the brake
    time ``brake[i]`` (``inf``: never), then sheds its linear speed at ``acc``; the heading,
    x and y are sequential sums over the substeps (as ``np.cumsum``), interpolated at ``times``.
    """
    n = twists.shape[0]
    t_len = times.shape[0]
    out = np.empty((n, t_len, 3))
    th = np.empty(n_sub + 1)
    xs = np.empty(n_sub + 1)
    ys = np.empty(n_sub + 1)
    v = np.empty(3)
    half = 0.5 * h
    for i in range(n):
        tb = brake[i]
        cum_th = 0.0
        th[0] = 0.0 + theta
        for k in range(n_sub):
            t = h * k + half
            te = t if t < tb else tb  # np.minimum(t, tb)
            after = t - tb
            if not after > 0.0:
                after = 0.0
            for a in range(3):
                r = acc[a] * te
                d = twists[i, a] - v0[a]
                d = d if d > -r else -r
                d = d if d < r else r
                v[a] = v0[a] + d
            for a in range(2):
                down = acc[a] * after
                c = v[a] if v[a] > -down else -down
                c = c if c < down else down
                v[a] = v[a] - c
            if hold_omega:
                v[2] = twists[i, 2]
            if not holonomic:
                v[1] = 0.0
            cum_th = cum_th + v[2] * h if k else v[2] * h
            th[k + 1] = cum_th + theta
            xs[k] = v[0]  # velocities kept until the positions pass (reused below)
            ys[k] = v[1]
        # positions: the heading midpoint of each substep turns its body velocity
        cum_x = 0.0
        cum_y = 0.0
        x_prev = 0.0 + x
        y_prev = 0.0 + y
        for k in range(n_sub):
            mid = 0.5 * (th[k] + th[k + 1])
            c = math.cos(mid)
            s = math.sin(mid)
            dx = (c * xs[k] - s * ys[k]) * h
            dy = (s * xs[k] + c * ys[k]) * h
            cum_x = cum_x + dx if k else dx
            cum_y = cum_y + dy if k else dy
            xs[k] = x_prev
            ys[k] = y_prev
            x_prev = cum_x + x
            y_prev = cum_y + y
        xs[n_sub] = x_prev
        ys[n_sub] = y_prev
        for k in range(t_len):
            t = times[k]
            j = int(t / h + 1e-9)
            if j > n_sub - 1:
                j = n_sub - 1
            f = (t - h * j) / h
            out[i, k, 0] = xs[j] + f * (xs[j + 1] - xs[j])
            out[i, k, 1] = ys[j] + f * (ys[j + 1] - ys[j])
            out[i, k, 2] = th[j] + f * (th[j + 1] - th[j])
    return out


# ---------------------------------------------------------------------------- path critics
@njit_cached()
def nearest_vertex(q: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points q (N, 2): index (N,) of the nearest vertex of ``path`` (P >= 1, 2), distance."""
    n = q.shape[0]
    p_len = path.shape[0]
    idx = np.empty(n, dtype=np.int64)
    dist = np.empty(n)
    for i in range(n):
        qx = q[i, 0]
        qy = q[i, 1]
        best = math.inf
        j_best = 0
        for j in range(p_len):
            dx = qx - path[j, 0]
            dy = qy - path[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < best or (j == 0):
                best = d2
                j_best = j
        idx[i] = j_best
        dist[i] = math.sqrt(best)
    return idx, dist


@njit_cached()
def end_nearest_vertex(poses: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_vertex` of the rollouts' end points ``poses[:, -1, :2]`` (N, T, >=2)."""
    return nearest_vertex(np.ascontiguousarray(poses[:, -1, :2]), path)


@njit_cached()
def forward_nearest_vertex(poses: np.ndarray, start: np.ndarray, distance: float,
                           heading: bool, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_vertex` of :func:`forward_points` in one call."""
    return nearest_vertex(forward_points(poses, start, distance, heading), path)


@njit_cached()
def progress_left(path_s: np.ndarray, j: np.ndarray, remaining: float) -> np.ndarray:
    """``path_s[-1] - path_s[j] + remaining`` (N,): the arc length left from vertex ``j``, m."""
    out = np.empty(j.shape[0])
    last = path_s[path_s.shape[0] - 1]
    for i in range(j.shape[0]):
        out[i] = last - path_s[j[i]] + remaining
    return out


def nearest_vertex_reference(q: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NumPy reference of :func:`nearest_vertex` (an (N, P) distance matrix and ``argmin``)."""
    dx = q[:, None, 0] - path[None, :, 0]
    dy = q[:, None, 1] - path[None, :, 1]
    d2 = dx * dx + dy * dy
    j = np.argmin(d2, axis=1)
    return j, np.sqrt(d2[np.arange(len(q)), j])


@njit_cached()
def forward_points(poses: np.ndarray, start: np.ndarray, distance: float, heading: bool
                   ) -> np.ndarray:
    """``f_i = e_i + d_f u_i`` (N, 2) for rollouts (N, T, 3); see ``PathAlignCritic``."""
    n, t_len = poses.shape[0], poses.shape[1]
    out = np.empty((n, 2))
    for i in range(n):
        ex = poses[i, t_len - 1, 0]
        ey = poses[i, t_len - 1, 1]
        if heading:
            ux = math.cos(poses[i, t_len - 1, 2])
            uy = math.sin(poses[i, t_len - 1, 2])
        else:
            if t_len > 1:
                px = poses[i, t_len - 2, 0]
                py = poses[i, t_len - 2, 1]
            else:
                px = start[0]
                py = start[1]
            dx = ex - px
            dy = ey - py
            norm = math.hypot(dx, dy)
            if norm > 1e-6:
                den = max(norm, 1e-12)
                ux = dx / den
                uy = dy / den
            else:
                ux = 0.0
                uy = 0.0
        out[i, 0] = ex + distance * ux
        out[i, 1] = ey + distance * uy
    return out


def forward_points_reference(poses: np.ndarray, start: np.ndarray, distance: float,
                             heading: bool) -> np.ndarray:
    """NumPy reference of :func:`forward_points`."""
    end = poses[:, -1]
    if not heading:
        prev = poses[:, -2, :2] if poses.shape[1] > 1 else start[None, :2]
        d = end[:, :2] - prev
        norm = np.hypot(d[:, 0], d[:, 1])
        u = np.where(norm[:, None] > 1e-6, d / np.maximum(norm, 1e-12)[:, None], 0.0)
    else:
        u = np.column_stack((np.cos(end[:, 2]), np.sin(end[:, 2])))
    return end[:, :2] + distance * u


# ---------------------------------------------------------------------------- obstacle critic
@njit_cached()
def farthest2(poses: np.ndarray, sx: float, sy: float) -> float:
    """``max_i,t |p_i(t) - (sx, sy)|^2`` over the rollout poses (N, T, >=2), m^2; NaN if any
    pose is NaN (as NumPy's ``max``); 0 for no pose."""
    far = 0.0
    for i in range(poses.shape[0]):
        for k in range(poses.shape[1]):
            dx = poses[i, k, 0] - sx
            dy = poses[i, k, 1] - sy
            d2 = dx * dx + dy * dy
            if d2 > far or d2 != d2:
                far = d2
                if d2 != d2:
                    return far
    return far


@njit_cached()
def within_disc(points: np.ndarray, sx: float, sy: float, r2: float) -> np.ndarray:
    """Which points (M, >=2) lie within ``sqrt(r2)`` of ``(sx, sy)`` (M,) bool (NaN: none)."""
    m = points.shape[0]
    keep = np.empty(m, dtype=np.bool_)
    for k in range(m):
        dx = points[k, 0] - sx
        dy = points[k, 1] - sy
        keep[k] = dx * dx + dy * dy <= r2
    return keep


@njit_cached()
def relevant_points(poses: np.ndarray, start: np.ndarray, points: np.ndarray, cap: float
                    ) -> np.ndarray:
    """The points (M', 2) within ``max_i,t |p_i(t) - start| + cap`` of ``start``, in order."""
    sx = start[0]
    sy = start[1]
    reach = math.sqrt(farthest2(poses, sx, sy)) + cap
    keep = within_disc(points, sx, sy, reach * reach)
    m = points.shape[0]
    count = 0
    for k in range(m):
        if keep[k]:
            count += 1
    out = np.empty((count, 2))
    j = 0
    for k in range(m):
        if keep[k]:
            out[j, 0] = points[k, 0]
            out[j, 1] = points[k, 1]
            j += 1
    return out


def relevant_points_reference(poses: np.ndarray, start: np.ndarray, points: np.ndarray,
                              cap: float) -> np.ndarray:
    """NumPy reference of :func:`relevant_points`."""
    reach = float(np.sqrt(
        ((poses[..., 0] - start[0]) ** 2 + (poses[..., 1] - start[1]) ** 2).max()
    )) + cap
    d2 = (points[:, 0] - start[0]) ** 2 + (points[:, 1] - start[1]) ** 2
    return points[d2 <= reach * reach]


# ---------------------------------------------------------------------------- people
@njit_cached()
def person_distances(poses: np.ndarray, times: np.ndarray, people: np.ndarray,
                     offsets: np.ndarray) -> np.ndarray:
    """Distance (N, T) of each rollout pose ``poses`` (N, T, >=2) to the nearest person
    predicted at constant velocity, ``people`` (K >= 1, 4) ``[x, y, vx, vy]`` at ``times`` (T,),
    each person's distance plus its ``offsets[k]`` (K,; m, 0 for the plain distance):
    :func:`person_distances_reference` (NaN propagates as in ``min``)."""
    n, t_n, k_n = poses.shape[0], poses.shape[1], people.shape[0]
    qx = np.empty((k_n, t_n))  # the predictions, once per person and time
    qy = np.empty((k_n, t_n))
    for k in range(k_n):
        for j in range(t_n):
            qx[k, j] = people[k, 0] + people[k, 2] * times[j]
            qy[k, j] = people[k, 1] + people[k, 3] * times[j]
    out = np.empty((n, t_n))
    if k_n == 1:  # one person (the usual case): the min over one distance is that distance
        off = offsets[0]
        for i in range(n):
            for j in range(t_n):
                out[i, j] = math.hypot(poses[i, j, 0] - qx[0, j], poses[i, j, 1] - qy[0, j]) + off
        return out
    for i in range(n):
        for j in range(t_n):
            best = np.inf
            px = poses[i, j, 0]
            py = poses[i, j, 1]
            for k in range(k_n):
                d = math.hypot(px - qx[k, j], py - qy[k, j]) + offsets[k]
                if d != d or best != best:
                    best = np.nan
                elif d < best:
                    best = d
            out[i, j] = best
    return out


def person_distances_reference(poses: np.ndarray, times: np.ndarray,
                               people: np.ndarray, offsets: np.ndarray | None = None
                               ) -> np.ndarray:
    """NumPy reference of :func:`person_distances` (``offsets`` None: zeros)."""
    p = np.asarray(people, dtype=float).reshape(-1, 4)
    t = np.asarray(times, dtype=float).reshape(1, -1, 1)
    q = p[:, None, :2] + p[:, None, 2:] * t
    d = np.hypot(poses[None, ..., 0] - q[:, None, :, 0], poses[None, ..., 1] - q[:, None, :, 1])
    if offsets is not None:
        d = d + np.asarray(offsets, dtype=float).reshape(-1, 1, 1)
    return d.min(axis=0)


# ---------------------------------------------------------------------------- selection
@njit_cached()
def combine_scores(raws: np.ndarray, scales: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """The planner's weighted sum over the critics, from raw scores ``raws`` (K, N).

    Returns each critic's part ``scales[k] * raws[k]`` (K, N; inf where the raw score is not
    finite), the total (N,) summed in critic order from 0, the index of the first critic that
    rejects each candidate (N,; -1 for none), ``argmin`` of the total (``np.argmin``'s
    choice: the first minimum, or the first NaN) and the number of rejected candidates.
    """
    k_n, n = raws.shape
    parts = np.empty((k_n, n))
    total = np.zeros(n)
    first_bad = np.full(n, -1, dtype=np.int64)
    for k in range(k_n):
        s = scales[k]
        for i in range(n):
            r = raws[k, i]
            if math.isfinite(r):
                p = s * r
            else:
                p = math.inf
                if first_bad[i] < 0:
                    first_bad[i] = k
            parts[k, i] = p
            total[i] += p
    best = 0
    for i in range(n):
        t = total[i]
        if t != t:
            best = i
            break
        if t < total[best]:
            best = i
    n_bad = 0
    for i in range(n):
        n_bad += first_bad[i] >= 0
    return parts, total, first_bad, best, n_bad


def combine_scores_reference(raws: np.ndarray, scales: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """NumPy reference of :func:`combine_scores` (the planner's loop over the critics)."""
    k_n, n = raws.shape
    parts = np.empty((k_n, n))
    total = np.zeros(n)
    first_bad = np.full(n, -1, dtype=np.int64)
    for k in range(k_n):
        raw = np.asarray(raws[k], dtype=float)
        bad = ~np.isfinite(raw)
        part = scales[k] * raw
        part[bad] = np.inf
        first_bad[bad & (first_bad < 0)] = k
        parts[k] = part
        total += part
    return (parts, total, first_bad, int(np.argmin(total)) if n else 0,
            int((first_bad >= 0).sum()))


# ---------------------------------------------------------------------------- inputs
@njit_cached()
def finite_row_mask(a: np.ndarray, cols: int) -> tuple[np.ndarray, int]:
    """Rows (M,) of ``a`` (M, D >= cols) whose first ``cols`` entries are all finite, and their
    count: ``np.isfinite(a[:, :cols]).all(axis=1)`` and its sum."""
    m = a.shape[0]
    keep = np.empty(m, dtype=np.bool_)
    count = 0
    for i in range(m):
        ok = True
        for j in range(cols):
            if not math.isfinite(a[i, j]):
                ok = False
                break
        keep[i] = ok
        count += ok
    return keep, count
