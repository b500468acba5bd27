"""DWA: dynamic window, rollouts, critics on boundary cases, and the vectorised planner against a
slow per-candidate reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import CostmapConfig, DwaConfig, RobotConfig
from rldwa.geometry import integrate_twist, wrap_angle
from rldwa.limits import KinematicLimits
from rldwa.planning.costmap import Costmap
from rldwa.planning.dwa.clearance import clearances_reference, pose_clearances
from rldwa.planning.dwa.critics import (
    CriticContext,
    GoalAlignCritic,
    GoalDistCritic,
    ObstacleCritic,
    PathAlignCritic,
    PathDistCritic,
)
from rldwa.planning.dwa.generator import Trajectories, TrajectoryGenerator
from rldwa.planning.dwa.planner import DifferentialDWA, HolonomicDWA, OmniDWA
from rldwa.planning.global_planner import GlobalPlanner
from rldwa.types import Command
from rldwa.world.grid import OccupancyGrid

ROBOT = RobotConfig()
DWA = DwaConfig()
OMNI = KinematicLimits.from_robot(ROBOT, holonomic=True)
DIFF = KinematicLimits.from_robot(ROBOT, holonomic=False)


def _traj(twists: np.ndarray, start=(0.0, 0.0, 0.0), holonomic=True) -> Trajectories:
    gen = TrajectoryGenerator(OMNI if holonomic else DIFF, DWA, 0.05)
    tw = np.asarray(twists, dtype=float).reshape(-1, 3)
    return Trajectories(tw, gen.rollout(np.array(start), tw), gen.times, np.array(start, float))


# ---------------------------------------------------------------------------- generator
def test_window_and_samples() -> None:
    gen = TrajectoryGenerator(OMNI, DWA, 0.05)
    win = gen.window(np.array([0.3, -0.59, 1.49]))
    np.testing.assert_allclose(win[0], [0.3 - 0.075, 0.3 + 0.075])
    np.testing.assert_allclose(win[1], [-0.6, -0.59 + 0.075])  # clipped at -max_vy
    np.testing.assert_allclose(win[2], [1.49 - 0.15, 1.5])
    w_exec = OMNI.executed_omega(1.49, -1.0, 0.05)  # what the base runs for a -1.0 command
    assert w_exec == pytest.approx(1.49 - 0.15)  # one period of yaw acceleration
    tw = gen.samples(np.array([0.3, -0.59, 1.49]), omega=w_exec)
    assert tw.shape == (DWA.vx_samples * DWA.vy_samples, 3)
    np.testing.assert_allclose(tw[:, 2], 1.49 - 0.15)  # every candidate rolls that omega out
    assert tw[:, 0].min() == pytest.approx(0.225) and tw[:, 0].max() == pytest.approx(0.375)
    # outside the limits (e.g. after a config change): the window is clipped into them
    np.testing.assert_allclose(gen.window(np.array([2.0, 0.0, 0.0]))[0], [0.6, 0.6])
    diff = TrajectoryGenerator(DIFF, DWA, 0.05)
    tw = diff.samples(np.array([0.0, 0.0, 0.0]))
    assert tw.shape == (DWA.vx_samples * DWA.vtheta_samples, 3)
    assert np.all(tw[:, 1] == 0) and tw[:, 0].min() == 0.0  # no reverse for a diff base
    assert tw[:, 2].min() == pytest.approx(-0.15) and tw[:, 2].max() == pytest.approx(0.15)


def test_sample_omega_covers_the_whole_window() -> None:
    gen = TrajectoryGenerator(OMNI, DWA, 0.05, sample_omega=True)
    v = np.array([0.3, -0.59, 1.49])
    win = gen.window(v)
    tw = gen.samples(v, omega=-1.0)  # the external omega is ignored
    assert tw.shape == (DWA.vx_samples * DWA.vy_samples * DWA.vtheta_samples, 3) == (2000, 3)
    for axis, n in enumerate((DWA.vx_samples, DWA.vy_samples, DWA.vtheta_samples)):
        assert tw[:, axis].min() == pytest.approx(win[axis, 0])
        assert tw[:, axis].max() == pytest.approx(win[axis, 1])
        assert len(np.unique(tw[:, axis])) == n
    assert len(np.unique(tw, axis=0)) == len(tw)  # a full grid, no repeats
    np.testing.assert_allclose(tw[:, 2].min(), 1.49 - 0.15)
    # a differential generator ignores the flag (it samples omega anyway, vy = 0)
    diff = TrajectoryGenerator(DIFF, DWA, 0.05, sample_omega=True)
    assert diff.samples(v).shape == (DWA.vx_samples * DWA.vtheta_samples, 3)


def test_rollout_matches_stepwise_integration() -> None:
    gen = TrajectoryGenerator(OMNI, DWA, 0.05)
    assert gen.times[0] == pytest.approx(0.05) and gen.times[-1] == pytest.approx(DWA.sim_time)
    rng = np.random.default_rng(3)
    tw = rng.uniform(-1, 1, (7, 3)) * [0.6, 0.6, 1.5]
    start = np.array([1.0, -2.0, 2.5])
    poses = gen.rollout(start, tw)
    assert poses.shape == (7, len(gen.times), 3)
    for i in range(7):
        x, y, th, t_prev = *start, 0.0
        for k, t in enumerate(gen.times):
            x, y, th = (float(v) for v in integrate_twist(x, y, th, *tw[i], t - t_prev))
            t_prev = t
            np.testing.assert_allclose(poses[i, k], [x, y, th], atol=1e-9)


# ---------------------------------------------------------------------------- critics
def _obstacle_critic() -> ObstacleCritic:
    return ObstacleCritic(1.0, 0.22, 0.55, 3.0, margin=0.02)


def test_obstacle_critic_touching_is_inf() -> None:
    critic = _obstacle_critic()
    traj = _traj([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])
    # a scan point 0.23 m beside the straight-ahead rollout's end (x = 0.85): inside r + margin
    pts = np.array([[0.85, -0.23]])
    raw = critic.score(traj, CriticContext(np.empty((0, 2)), pts, None))
    assert math.isinf(raw[0]) and math.isfinite(raw[1]) and math.isfinite(raw[2])
    # just outside the margin it is feasible, but expensive
    pts_ok = np.array([[0.85, -0.2405]])
    raw_ok = critic.score(traj, CriticContext(np.empty((0, 2)), pts_ok, None))
    assert math.isfinite(raw_ok[0]) and raw_ok[0] > raw_ok[2]


def test_obstacle_critic_map_wall(box_world: OccupancyGrid) -> None:
    cm = Costmap.from_grid(box_world, ROBOT)
    critic = _obstacle_critic()
    start = (2.0, 2.0, 0.0)  # 0.5 m left of the block (x in [2.5, 3.5])
    traj = _traj([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [0.0, 0.0, 0.0]], start)
    raw = critic.score(traj, CriticContext(np.empty((0, 2)), np.empty((0, 2)), cm))
    assert math.isinf(raw[0])  # drives into the block
    assert math.isfinite(raw[1]) and math.isfinite(raw[2])
    assert raw[1] < raw[2]  # backing away lowers the cost
    r = np.array(_obstacle_critic().reason)
    assert r == "collision"


def test_obstacle_critic_grazing_may_leave_not_creep() -> None:
    critic = _obstacle_critic()
    pts = np.array([[0.0, 0.23]])  # the robot already grazes (0.23 < 0.24)
    traj = _traj([[0.0, -0.3, 0.0], [0.0, 0.05, 0.0], [0.3, 0.0, 0.0]])
    raw = critic.score(traj, CriticContext(np.empty((0, 2)), pts, None))
    assert math.isfinite(raw[0])  # away from the point
    assert math.isinf(raw[1])  # toward it
    assert math.isfinite(raw[2])  # sideways: the clearance grows


def test_obstacle_critic_grazing_rule_holds_for_map_and_scan_each(box_world) -> None:
    """random-259: the localised pose off by a few cm put the map's wall nearer (0.125 m) than
    the wall the scan saw on the other side (0.2 m); against the nearer one, creeping toward
    the scanned wall was admissible. Each source's clearance may not shrink on its own."""
    cm = Costmap.from_grid(box_world, ROBOT)
    critic = _obstacle_critic()
    start = (2.5 - 0.125 - 0.025, 2.0, 0.0)  # the block at x >= 2.5 ~0.125 m ahead (a cell)
    c_map = float(pose_clearances(np.array([[start]]), cm, np.empty((0, 2)), 1.0)[0, 0])
    assert c_map < 0.22
    pts = np.array([[start[0] + 0.02 * k, start[1] - 0.2] for k in range(-5, 6)])  # y - 0.2
    # along the block (clearance to it unchanged), toward the scanned wall, away from both
    # 0.02 m/s toward the scanned wall: 0.034 m over the horizon, still farther than c_map
    traj = _traj([[0.0, -0.02, 0.0], [0.0, 0.05, 0.0], [-0.3, 0.0, 0.0]], start)
    ctx = CriticContext(np.empty((0, 2)), pts, cm)
    for raw in (critic.score(traj, ctx), critic.score_reference(traj, ctx)):
        assert math.isinf(raw[0])  # closer to the scan's wall: never, though still > c_map
        assert math.isfinite(raw[1]) and math.isfinite(raw[2])


def test_clearances_kernel_equals_reference(box_world: OccupancyGrid, rng) -> None:
    cm = Costmap.from_grid(box_world, ROBOT)
    poses = np.concatenate((rng.uniform([-0.5, -0.5], [6.5, 4.5], (9, 6, 2)),
                            np.zeros((9, 6, 1))), axis=2)
    pts = rng.uniform([0, 0], [6, 4], (40, 2))
    for costmap in (cm, None):
        fast = pose_clearances(poses, costmap, pts, 0.6)
        slow = clearances_reference(poses, costmap, pts, 0.6)
        np.testing.assert_allclose(fast, slow, atol=1e-12)
    assert pose_clearances(poses, None, np.empty((0, 2)), 0.6).min() == pytest.approx(0.6)


def test_path_dist_closer_scores_lower() -> None:
    path = np.column_stack((np.linspace(0, 3, 61), np.full(61, 0.5)))
    traj = _traj([[0.4, 0.3, 0.0], [0.4, 0.1, 0.0], [0.4, -0.2, 0.0]])  # ends y=0.51, .17, -.34
    raw = PathDistCritic(1.0).score(traj, CriticContext(path, np.empty((0, 2)), None))
    assert raw[0] < raw[1] < raw[2]
    np.testing.assert_allclose(raw, np.abs(traj.poses[:, -1, 1] - 0.5), atol=0.026)


def test_goal_dist_progress_scores_lower() -> None:
    path = np.column_stack((np.linspace(0, 3, 61), np.zeros(61)))
    traj = _traj([[0.5, 0.0, 0.0], [0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    ctx = CriticContext(path, np.empty((0, 2)), None, path_remaining=2.0)
    raw = GoalDistCritic(1.0).score(traj, ctx)
    assert raw[0] < raw[1] < raw[2]
    np.testing.assert_allclose(raw, 3.0 - np.clip(traj.poses[:, -1, 0], 0, 3) + 2.0, atol=0.026)
    no_path = GoalDistCritic(1.0).score(traj, CriticContext(np.empty((0, 2)), np.empty((0, 2)),
                                                              None, goal=np.array([3.0, 0.0])))
    np.testing.assert_allclose(no_path, 3.0 - traj.poses[:, -1, 0])


def test_path_align_diff_and_omni() -> None:
    path = np.column_stack((np.linspace(0, 3, 61), np.zeros(61)))
    ctx = CriticContext(path, np.empty((0, 2)), None)
    diff = _traj([[0.3, 0.0, 0.0], [0.3, 0.0, 0.5]], holonomic=False)
    raw = PathAlignCritic(1.0, holonomic=False).score(diff, ctx)
    assert raw[0] < raw[1] and raw[0] == pytest.approx(0.0, abs=0.026)  # vertex spacing
    omni = _traj([[0.3, 0.0, 0.0], [0.3, 0.3, 0.0], [0.0, 0.0, 0.0]], holonomic=True)
    raw = PathAlignCritic(1.0, holonomic=True).score(omni, ctx)
    assert raw[0] < raw[1]
    # the heading does not matter for an omni base: rotate the start, same motion, same score
    rotated = _traj([[0.0, -0.3, 0.0]], start=(0.0, 0.0, math.pi / 2), holonomic=True)
    assert PathAlignCritic(1.0).score(rotated, ctx)[0] == pytest.approx(raw[0], abs=1e-9)
    # switched off near the path end
    short = CriticContext(path[:3], np.empty((0, 2)), None)
    assert np.all(PathAlignCritic(1.0).score(omni, short) == 0.0)


def test_heading_align_critics_face_forward_along_the_path() -> None:
    path = np.column_stack((np.linspace(0, 3, 61), np.zeros(61)))  # along +x
    ctx = CriticContext(path, np.empty((0, 2)), None)
    # same motion along the path, headings 0 (forward), pi/2 (across), pi (back): the end pose
    # keeps the start heading (omega = 0), so only the heading differs between the three
    starts = [(0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), (0.0, 0.0, math.pi)]
    moves = [[0.3, 0.0, 0.0], [0.0, -0.3, 0.0], [-0.3, 0.0, 0.0]]
    trajs = [_traj([m], start=st) for m, st in zip(moves, starts, strict=True)]
    ends = [t.poses[0, -1, :2] for t in trajs]
    np.testing.assert_allclose(ends[0], ends[1], atol=1e-9)
    np.testing.assert_allclose(ends[0], ends[2], atol=1e-9)
    align = PathAlignCritic(1.0, holonomic=True, heading=True)
    goal = GoalAlignCritic(1.0)
    pa = [float(align.score(t, ctx)[0]) for t in trajs]
    ga = [float(goal.score(t, ctx)[0]) for t in trajs]
    assert pa[0] < 0.03 and pa[1] == pytest.approx(0.325, abs=0.03)
    assert pa[2] < 0.03  # PathAlign alone cannot tell back from forward ...
    assert ga[0] < ga[1] < ga[2]  # ... GoalAlign can
    assert ga[2] - ga[0] == pytest.approx(2 * 0.325, abs=0.06)
    # the motion-direction variant (the default for an omni base) ignores the heading
    motion = PathAlignCritic(1.0, holonomic=True)
    assert np.ptp([motion.score(t, ctx)[0] for t in trajs]) < 1e-9
    short = CriticContext(path[:3], np.empty((0, 2)), None)
    assert np.all(goal.score(trajs[2], short) == 0.0)


# ---------------------------------------------------------------------------- planner
def test_no_admissible_gives_zero_and_reason() -> None:
    dwa = HolonomicDWA()
    ring = 0.235 * np.column_stack((np.cos(np.linspace(0, 2 * np.pi, 90)),
                                    np.sin(np.linspace(0, 2 * np.pi, 90))))
    path = np.column_stack((np.linspace(0, 2, 41), np.zeros(41)))
    res = dwa.plan((0.0, 0.0, 0.0), Command(0.3, 0.0, 0.0), path, ring, None)
    assert res.status == "no_admissible" and res.best_index == -1
    assert res.command == Command(0.0, 0.0, 0.0)
    assert "collision" in res.message and set(res.reasons) == {"collision"}
    assert res.trajectories.shape[0] == 100 and np.all(np.isinf(res.scores))


def test_invalid_pose_velocity_and_nan_points() -> None:
    dwa = HolonomicDWA()
    path = np.column_stack((np.linspace(0, 2, 41), np.zeros(41)))
    for pose, vel, status in [((np.nan, 0, 0), (0, 0, 0), "invalid_pose"),
                              ((0, 0, np.inf), (0, 0, 0), "invalid_pose"),
                              ((0, 0, 0), (np.nan, 0, 0), "invalid_velocity")]:
        res = dwa.plan(pose, vel, path, None, None, omega=0.5)
        assert res.status == status and res.command == Command(0.0, 0.0, 0.0)
    pts = np.array([[1.0, 0.6], [np.nan, 1.0], [np.inf, -np.inf], [2.0, -0.7]])
    a = dwa.plan((0, 0, 0), (0.2, 0, 0), path, pts, None, omega=0.3)
    b = dwa.plan((0, 0, 0), (0.2, 0, 0), path, pts[[0, 3]], None, omega=0.3)
    assert a.status == "ok" and a.command == b.command
    np.testing.assert_array_equal(a.scores, b.scores)
    assert a.command.omega == pytest.approx(0.3)


def test_holonomic_moves_along_path_diff_turns_toward_it() -> None:
    path = np.column_stack((np.zeros(41), np.linspace(0, 2, 41)))  # along +y
    omni = HolonomicDWA().plan((0, 0, 0), (0, 0.3, 0), path, None, None)
    assert omni.command.vy > 0.2 and abs(omni.command.vx) < 0.1
    diff = DifferentialDWA().plan((0, 0, 0), (0, 0, 0), path, None, None)
    assert diff.command.omega > 0.0 and diff.command.vy == 0.0


def test_omni_dwa_chooses_omega_and_turns_toward_the_path() -> None:
    path = np.column_stack((np.zeros(41), np.linspace(0, 2, 41)))  # along +y, robot faces +x
    res = OmniDWA().plan((0, 0, 0), (0, 0.3, 0), path, None, None, omega=-1.0)
    assert res.status == "ok" and len(res.twists) == 2000
    assert res.command.omega > 0.1  # its own choice, not the ignored -1.0
    assert res.command.vy > 0.2  # and it moves along the path meanwhile
    np.testing.assert_allclose(tuple(res.command), res.twists[res.best_index])
    facing = OmniDWA().plan((0, 0, math.pi / 2), (0.3, 0, 0), path, None, None)
    assert abs(facing.command.omega) < abs(res.command.omega)


def _reference_plan(planner, pose, vel, path, pts, cm, omega):
    """Slow per-candidate reference: plain loops for the window, rollouts and every critic."""
    r, d, dt = planner.robot, planner.dwa, planner.generator.dt
    hol = planner.holonomic
    omega_sampled = planner.sample_omega

    def window(v0, acc, lo, hi):
        return min(max(v0 - acc * dt, lo), hi), max(min(v0 + acc * dt, hi), lo)

    def lin(a, b, n):
        return [a + (b - a) * k / (n - 1) if n > 1 else a for k in range(n)]

    min_vx = planner.limits.min_vx
    wx = window(vel[0], r.acc_lin, min_vx, r.max_vx)
    ww = window(vel[2], r.acc_ang, -r.max_omega, r.max_omega)
    cands = []
    if omega_sampled:
        wy = window(vel[1], r.acc_lin, -r.max_vy, r.max_vy)
        for vx in lin(*wx, d.vx_samples):
            for vy in lin(*wy, d.vy_samples):
                for w in lin(*ww, d.vtheta_samples):
                    cands.append((vx, vy, w))
    elif hol:
        wy = window(vel[1], r.acc_lin, -r.max_vy, r.max_vy)
        w_exec = min(max(0.0 if omega is None else omega, ww[0]), ww[1])
        for vx in lin(*wx, d.vx_samples):
            for vy in lin(*wy, d.vy_samples):
                cands.append((vx, vy, w_exec))
    else:
        for vx in lin(*wx, d.vx_samples):
            for w in lin(*ww, d.vtheta_samples):
                cands.append((vx, 0.0, w))
    local, remaining = planner.local_path(np.asarray(pose, float), path)
    s = [0.0]
    for k in range(1, len(local)):
        s.append(s[-1] + math.hypot(*(local[k] - local[k - 1])))
    obst = planner.critics[0]
    times = planner.generator.times
    c0 = clearances_reference(np.array(pose, float).reshape(1, 1, 3), cm, pts, obst.cap)[0, 0]
    limit = min(obst.robot_radius + obst.margin, c0)

    def nearest(q):
        best = (math.inf, -1)
        for j, v in enumerate(local):
            dd = math.hypot(q[0] - v[0], q[1] - v[1])
            if dd < best[0]:
                best = (dd, j)
        return best

    totals = []
    for vx, vy, w in cands:
        poses, (x, y, th), t_prev = [], pose, 0.0
        for t in times:
            x, y, th = (float(v) for v in integrate_twist(x, y, th, vx, vy, w, t - t_prev))
            t_prev = t
            poses.append((x, y, th))
        poses = np.array(poses)
        c = clearances_reference(poses[None], cm, pts, obst.cap)[0]
        if c.min() < limit:
            totals.append(math.inf)
            continue
        costs = [252.0 * math.exp(-obst.cost_scaling_factor * (ci - obst.robot_radius))
                 if ci <= obst.inflation_radius else 0.0 for ci in c]
        total = obst.scale * sum(costs) / len(costs)
        e = poses[-1]
        de, je = nearest(e)
        total += planner.critics[1].scale * de
        total += planner.critics[2].scale * (s[-1] - s[je] + remaining)
        align = planner.critics[3]
        if len(local) >= 2 and s[-1] + remaining >= align.forward_point_distance:
            if hol and not omega_sampled:
                mx, my = e[0] - poses[-2][0], e[1] - poses[-2][1]
                n = math.hypot(mx, my)
                u = (mx / n, my / n) if n > 1e-6 else (0.0, 0.0)
            else:
                u = (math.cos(e[2]), math.sin(e[2]))
            f = (e[0] + align.forward_point_distance * u[0],
                 e[1] + align.forward_point_distance * u[1])
            total += align.scale * nearest(f)[0]
            if omega_sampled:  # GoalAlign: the forward point's distance to go
                total += planner.critics[4].scale * (s[-1] - s[nearest(f)[1]] + remaining)
        totals.append(total)
    best = int(np.argmin(totals))
    return np.array(cands[best]), totals[best], np.array(totals)


@pytest.mark.parametrize("cls", [HolonomicDWA, DifferentialDWA, OmniDWA])
def test_vectorised_equals_reference(cls, box_world: OccupancyGrid) -> None:
    rng = np.random.default_rng({HolonomicDWA: 7, DifferentialDWA: 8, OmniDWA: 9}[cls])
    cm = Costmap.from_grid(box_world, ROBOT, CostmapConfig())
    gp = GlobalPlanner(cm)
    small = DwaConfig(vx_samples=6, vy_samples=4, vtheta_samples=5)
    planner = cls(ROBOT, small)
    checked = 0
    while checked < 6:
        start = rng.uniform([0.4, 0.4], [5.6, 3.6])
        goal = rng.uniform([0.4, 0.4], [5.6, 3.6])
        plan = gp.plan(start, goal)
        if not plan.ok or cm.clearance_at(start) < 0.3:
            continue
        pose = (float(start[0]), float(start[1]), float(rng.uniform(-np.pi, np.pi)))
        vel = tuple(rng.uniform(-1, 1, 3) * [0.6, 0.0 if cls is DifferentialDWA else 0.6, 1.5])
        vel = (abs(vel[0]) if cls is DifferentialDWA else vel[0], vel[1], vel[2])
        pts = start + rng.normal(0, 0.6, (30, 2))
        omega = float(rng.uniform(-1.5, 1.5))
        w_exec = planner.limits.executed_omega(vel[2], omega, planner.generator.dt)
        res = planner.plan(pose, vel, plan.path, pts, cm, omega=w_exec)
        ref_cmd, ref_best, ref_totals = _reference_plan(planner, pose, vel, plan.path, pts, cm,
                                                        omega)
        np.testing.assert_allclose(res.scores, ref_totals, rtol=1e-9, atol=1e-9)
        if math.isfinite(ref_best):
            assert res.status == "ok"
            np.testing.assert_allclose(res.twists[res.best_index], ref_cmd, atol=1e-12)
            checked += 1
        else:
            assert res.status == "no_admissible"
    assert wrap_angle(0.0) == 0.0
