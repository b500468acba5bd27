"""The compiled DWA kernels equal their NumPy references bit for bit (random inputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import DwaConfig, RobotConfig
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa import kernels
from rldwa.planning.dwa.generator import TrajectoryGenerator


@pytest.mark.parametrize("holonomic,sample_omega", [(True, False), (True, True), (False, False)])
def test_samples_and_rollout_bitwise(holonomic: bool, sample_omega: bool, rng) -> None:
    limits = KinematicLimits.from_robot(RobotConfig(), holonomic=holonomic)
    gen = TrajectoryGenerator(limits, DwaConfig(vx_samples=7, vy_samples=4, vtheta_samples=5),
                              sample_omega=sample_omega)
    for _ in range(40):
        vel = rng.uniform(-1, 1, 3) * [0.8, 0.8, 2.0]
        omega = float(rng.uniform(-2, 2)) if rng.uniform() < 0.8 else None
        tw = gen.samples(vel, omega)
        assert np.array_equal(tw, gen.samples_reference(vel, omega))
        pose = rng.uniform(-20, 20, 3)
        tw[::5, 2] = 0.0  # the straight-line limit too
        tw[1::7, 2] = 1e-8
        assert np.array_equal(gen.rollout(pose, tw), gen.rollout_reference(pose, tw))


def test_linspace_degenerate_windows() -> None:
    for win in ([[0.2, 0.2], [0.0, 0.0], [-1.0, -1.0]], [[-0.6, 0.6], [0.1, 0.3], [1.5, 1.5]]):
        w = np.array(win)
        for mode in (0, 1, 2):
            c = np.array([1 + mode, 3, 2])
            assert np.array_equal(kernels.linspace_grid(w, c, 0.3, mode),
                                  kernels.linspace_grid_reference(w, c, 0.3, mode))


def _rollouts_and_path(rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random rollout poses (N, T, 3), a start (3,) and a path (P, 2)."""
    n, t, p = rng.integers(1, 60), rng.integers(1, 20), rng.integers(1, 80)
    return rng.normal(0, 2, (n, t, 3)), rng.normal(0, 2, 3), rng.normal(0, 3, (p, 2))


def test_path_and_obstacle_kernels_bitwise(rng) -> None:
    for _ in range(40):
        poses, start, path = _rollouts_and_path(rng)
        q = np.ascontiguousarray(poses[:, -1, :2])
        j, d = kernels.nearest_vertex(q, path)
        jr, dr = kernels.nearest_vertex_reference(q, path)
        assert np.array_equal(j, jr) and np.array_equal(d, dr)
        for heading in (True, False):
            assert np.array_equal(kernels.forward_points(poses, start, 0.325, heading),
                                  kernels.forward_points_reference(poses, start, 0.325, heading))
        still = poses.copy()
        still[:, -1] = still[:, -2] if poses.shape[1] > 1 else still[:, -1]
        assert np.array_equal(kernels.forward_points(still, start, 0.325, False),
                              kernels.forward_points_reference(still, start, 0.325, False))
        pts = rng.normal(0, 4, (rng.integers(0, 300), 2))
        assert np.array_equal(kernels.relevant_points(poses, start, pts, 0.6),
                              kernels.relevant_points_reference(poses, start, pts, 0.6))


def test_sorted_clearance_kernel_equals_full_scan(box_world, rng) -> None:
    from rldwa.config import CostmapConfig
    from rldwa.planning.costmap import Costmap
    from rldwa.planning.dwa.clearance import clearances_kernel

    cm = Costmap.from_grid(box_world, RobotConfig(), CostmapConfig())
    edt, (ox, oy), res = cm.distance_cells, cm.origin, cm.resolution
    for _ in range(30):
        n, t, m = rng.integers(1, 50), rng.integers(1, 20), rng.integers(0, 400)
        xs = rng.uniform(-0.5, 6.5, (n, t))
        ys = rng.uniform(-0.5, 4.5, (n, t))
        pts = rng.uniform(-0.5, 6.5, (m, 2))
        pts[: m // 4] = np.round(pts[: m // 4], 1)  # ties in x
        for cap in (0.3, 0.65, 5.0):
            for e in (edt, np.zeros((0, 0))):
                full = clearances_kernel(xs, ys, e, ox, oy, res, True, pts[:, 0].copy(),
                                         pts[:, 1].copy(), cap, False)
                o = np.argsort(pts[:, 0], kind="stable")
                fast = clearances_kernel(xs, ys, e, ox, oy, res, True,
                                         pts[o, 0].copy(), pts[o, 1].copy(), cap, True)
                assert np.array_equal(full, fast)


def test_person_distances_bitwise(rng) -> None:
    for _ in range(40):
        n, t, k = rng.integers(1, 30), rng.integers(1, 20), rng.integers(1, 4)
        poses = rng.normal(0, 2, (n, t, 3))
        times = np.sort(rng.uniform(0, 2, t))
        people = rng.normal(0, 2, (k, 4))
        off = np.where(rng.random(k) < 0.5, 0.0, rng.uniform(0, 0.3, k))
        assert np.array_equal(kernels.person_distances(poses, times, people, off),
                              kernels.person_distances_reference(poses, times, people, off))
        zero = kernels.person_distances(poses, times, people, np.zeros(k))
        assert np.array_equal(zero, kernels.person_distances_reference(poses, times, people))
    for k in (1, 3):  # one person (the kernel's own loop) and several
        people = rng.normal(0, 2, (k, 4))
        people[0, 0] = np.nan  # NaN propagates like np.min
        got = kernels.person_distances(poses, times, people, np.zeros(k))
        assert np.array_equal(got, kernels.person_distances_reference(poses, times, people),
                              equal_nan=True) and np.isnan(got).all()
        people[0, 0] = np.inf  # far away: inf (one person), the others' distance (several)
        got = kernels.person_distances(poses, times, people, np.zeros(k))
        assert np.array_equal(got, kernels.person_distances_reference(poses, times, people))


def test_person_distance_offsets_pick_the_nearest_edge() -> None:
    # two people standing 1.0 and 1.2 m from the pose; the farther one's space is 0.3 m larger
    poses = np.zeros((1, 1, 3))
    people = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.2, 0.0, 0.0]])
    d = kernels.person_distances(poses, np.zeros(1), people, np.array([0.0, -0.3]))
    assert d[0, 0] == pytest.approx(0.9)


def test_pairwise_sum_is_numpys_add_reduce(rng) -> None:
    from rldwa.planning.dwa.clearance import pairwise_sum

    for n in [*range(0, 140), 255, 256, 257, 1000, 4099]:
        a = rng.exponential(1.0, n + 3)
        assert pairwise_sum(a, 0, n) == np.add.reduce(a[:n])
        assert pairwise_sum(a, 3, n) == np.add.reduce(a[3:])


def _numba_exp_is_numpys() -> bool:
    """Whether numba's ``math.exp`` (libm) equals ``np.exp`` bit for bit over the obstacle
    cost's argument range (NumPy calls libm for float64 unless it has its AVX512F exp)."""
    import numba

    x = -3.0 * (np.linspace(0.0, 0.7, 200_001) - 0.22)
    exp = numba.njit(lambda a: np.array([math.exp(v) for v in a]))
    return bool(np.array_equal(exp(x), np.exp(x)))


SAME_EXP = _numba_exp_is_numpys()


@pytest.mark.parametrize("last", [False, True])
def test_fused_obstacle_scores_bitwise(box_world, rng, last: bool) -> None:
    """The fused kernel (bucketed points, bounds from the previous pose) equals the NumPy
    composition it replaces bit for bit, collisions (inf) included."""
    from rldwa.config import CostmapConfig
    from rldwa.planning.costmap import Costmap
    from rldwa.planning.dwa.clearance import obstacle_scores, obstacle_scores_reference

    cm = Costmap.from_grid(box_world, RobotConfig(), CostmapConfig())
    edt, (ox, oy), res = cm.distance_cells, cm.origin, cm.resolution
    n_inf = n_fin = 0
    for it in range(60):
        n, t, m = rng.integers(1, 80), rng.integers(1, 30), rng.integers(0, 400)
        start = np.array([rng.uniform(0.5, 5.5), rng.uniform(0.5, 3.5), 0.0])
        poses = np.zeros((n, t, 3))
        poses[..., :2] = start[:2] + rng.normal(0, 0.06, (n, t, 2)).cumsum(axis=1)
        if it % 3 == 1:  # on cell corners
            poses[..., :2] = np.round(poses[..., :2] / res) * res
        pts = rng.uniform(-0.5, 6.5, (m, 2))
        pts[: m // 4] = np.round(pts[: m // 4], 1)  # ties
        if it % 5 == 0:
            pts = np.concatenate((pts, rng.uniform(-200, 200, (30, 2))))  # far-flung
        elif it % 5 == 2:  # a small cluster: most poses left, right, above or below it
            pts = start[:2] + rng.uniform(-0.3, 0.3, (m, 2))
        for cmap in (cm, None):
            e = (edt, float(ox), float(oy), float(res), True) if cmap is not None else (
                np.zeros((0, 0)), 0.0, 0.0, 1.0, False)
            for r, margin, infl, k in ((0.22, 0.02, 0.55, 3.0), (0.1, 0.0, 0.3, 10.0)):
                cap = infl + 0.05
                got = obstacle_scores(poses, start, pts, *e, cap, r, margin, infl, k, last)
                want = obstacle_scores_reference(poses, start, pts, cmap, cap, r, margin,
                                                 infl, k, last)
                if SAME_EXP:
                    assert np.array_equal(got, want)
                else:  # NumPy's own SIMD exp (AVX512F): within a few ulp, same collisions
                    assert np.array_equal(np.isinf(got), np.isinf(want))
                    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
                n_inf += int(np.isinf(want).sum())
                n_fin += int(np.isfinite(want).sum())
    assert n_inf > 100 and n_fin > 1000  # both outcomes exercised


def test_obstacle_critic_score_equals_reference(box_world, rng) -> None:
    from rldwa.config import CostmapConfig
    from rldwa.planning.costmap import Costmap
    from rldwa.planning.dwa.critics import CriticContext, ObstacleCritic

    cm = Costmap.from_grid(box_world, RobotConfig(), CostmapConfig())
    gen = TrajectoryGenerator(KinematicLimits.from_robot(RobotConfig(), holonomic=True),
                              DwaConfig())
    for aggregate in ("mean", "last"):
        critic = ObstacleCritic(0.02, 0.22, 0.55, 3.0, aggregate=aggregate)
        for _ in range(20):
            pose = np.array([rng.uniform(0.4, 5.6), rng.uniform(0.4, 3.6), rng.uniform(-3, 3)])
            traj = gen.generate(pose, rng.uniform(-0.5, 0.5, 3), float(rng.uniform(-1, 1)))
            pts = rng.uniform(-0.5, 6.5, (rng.integers(0, 360), 2))
            for costmap in (cm, None):
                ctx = CriticContext(np.empty((0, 2)), pts, costmap)
                got, want = critic.score(traj, ctx), critic.score_reference(traj, ctx)
                if SAME_EXP:
                    assert np.array_equal(got, want)
                else:
                    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)


def test_combine_scores_bitwise(rng) -> None:
    for _ in range(50):
        k, n = rng.integers(1, 6), rng.integers(1, 120)
        raws = rng.normal(0, 10, (k, n))
        raws[rng.uniform(size=(k, n)) < 0.1] = np.inf
        raws[rng.uniform(size=(k, n)) < 0.05] = np.nan
        raws[rng.uniform(size=(k, n)) < 0.05] = -np.inf
        if rng.uniform() < 0.3:
            raws[:, rng.integers(0, n)] = raws[:, 0]  # ties
        scales = rng.uniform(0, 40, k)
        got = kernels.combine_scores(raws, scales)
        want = kernels.combine_scores_reference(raws, scales)
        for a, b in zip(got[:3], want[:3], strict=True):
            assert np.array_equal(a, b, equal_nan=True)
        assert got[3] == want[3] and got[4] == want[4]


def test_finite_row_mask(rng) -> None:
    a = rng.normal(0, 1, (50, 3))
    a[rng.uniform(size=(50, 3)) < 0.1] = np.nan
    a[3, 1] = np.inf
    for cols in (1, 2, 3):
        keep, count = kernels.finite_row_mask(a, cols)
        assert np.array_equal(keep, np.isfinite(a[:, :cols]).all(axis=1)) and count == keep.sum()


def test_local_path_kernel_equals_reference(rng) -> None:
    from rldwa.planning.dwa.planner import HolonomicDWA

    dwa = HolonomicDWA()
    for it in range(200):
        n = int(rng.integers(0, 60))
        path = np.cumsum(rng.normal(0, 0.1, (n, 3 if it % 2 else 2)), axis=0)
        if n > 3 and it % 5 == 0:
            path[rng.integers(0, n)] = np.nan
        if n > 1 and it % 7 == 0:
            path[1] = path[0]  # a repeated point
        pose = np.array([*rng.normal(0, 0.3, 2), 0.0])
        local, rem, s = dwa._local_path(pose, path)
        ref, rem_ref = dwa.local_path_reference(pose, path)
        assert np.array_equal(local, ref) and rem == rem_ref
        if s is not None:
            assert np.array_equal(s, arc_length_reference(local))


def arc_length_reference(p: np.ndarray) -> np.ndarray:
    from rldwa.planning.path import arc_length_reference as ref

    return ref(p)


def test_fused_path_queries_bitwise(rng) -> None:
    for _ in range(40):
        poses, start, path = _rollouts_and_path(rng)
        s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))))
        j, d = kernels.end_nearest_vertex(poses, path)
        jr, dr = kernels.nearest_vertex_reference(np.ascontiguousarray(poses[:, -1, :2]), path)
        assert np.array_equal(j, jr) and np.array_equal(d, dr)
        assert np.array_equal(kernels.progress_left(s, j, 0.7), s[-1] - s[j] + 0.7)
        for heading in (True, False):
            f = kernels.forward_points_reference(poses, start, 0.325, heading)
            j, d = kernels.forward_nearest_vertex(poses, start, 0.325, heading, path)
            jr, dr = kernels.nearest_vertex_reference(f, path)
            assert np.array_equal(j, jr) and np.array_equal(d, dr)
