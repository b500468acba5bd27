"""Personal space: the person-proximity critic, the retreat, and the robot backing off."""

from __future__ import annotations

import math

import numpy as np
import pytest

import worlds
from rldwa.config import Config
from rldwa.limits import KinematicLimits
from rldwa.planning.dwa.critics import CriticContext
from rldwa.planning.dwa.generator import TrajectoryGenerator
from rldwa.planning.dwa.proximity import PersonProximityCritic, intrusion, threatened
from rldwa.planning.navigator import ASIDE_TIME, Navigator
from rldwa.types import LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid

CFG = Config()


def _scan(grid: OccupancyGrid, x: float, y: float, th: float, stamp: float = 0.0) -> LaserScan:
    angles = -math.pi + 2 * math.pi / 360 * np.arange(360)
    r = grid.cast_rays(x, y, angles + th, 12.0)
    return LaserScan(np.asarray(r), -math.pi, 2 * math.pi / 360, 0.15, 12.0, stamp)


def test_intrusion_is_worst_plus_mean_gap() -> None:
    d = np.array([[1.0, 0.6, 0.4], [2.0, 2.0, 2.0]])
    np.testing.assert_allclose(intrusion(d, 0.8), [0.4 + (0.2 + 0.4) / 3, 0.0])


def test_critic_prefers_moving_away_from_an_approaching_person() -> None:
    gen = TrajectoryGenerator(KinematicLimits.from_robot(CFG.robot, holonomic=True), CFG.dwa, 0.05)
    traj = gen.generate(np.array([2.0, 2.0, 0.0]), np.zeros(3), 0.0)
    person = np.array([3.0, 2.0, -0.5, 0.0])  # 1 m ahead, walking at the robot
    ctx = CriticContext(np.empty((0, 2)), np.empty((0, 2)), None, person=person)
    raw = PersonProximityCritic(100.0, 0.8).score(traj, ctx)
    best = traj.twists[int(np.argmin(raw))]
    assert best[0] < 0  # backing away
    standing = int(np.argmin(np.hypot(traj.twists[:, 0], traj.twists[:, 1])))
    assert raw[standing] > raw.min() + 0.1  # from rest the window is only +-0.075 m/s wide
    assert not threatened(np.array([2.0, 2.0]), np.array([3.0, 2.0, 0.5, 0.0]), 0.8, 1.7)
    assert threatened(np.array([2.0, 2.0]), person, 0.8, 1.7)


@pytest.mark.parametrize("drive", ["omni", "diff"])
def test_arrived_robot_backs_off_when_the_person_walks_at_it(drive: str) -> None:
    grid = worlds.box_world()
    nav = Navigator(grid, CFG, drive)
    pose = (1.2, 0.8, 0.0)  # the person 1 m ahead, walking toward the robot
    odom = Odometry(*pose, stamp=0.0)
    out = nav.compute(0.0, odom, _scan(grid, *pose), (2.2, 0.8), omega=0.0,
                      person=np.array([2.2, 0.8, -0.5, 0.0]))
    assert out.status == "retreat"
    assert out.command.vx < 0  # away from the person (any base may reverse to keep the space)
    # the same scene with the person standing still: arrived, no motion
    nav.reset()
    still = nav.compute(0.0, odom, _scan(grid, *pose), (2.2, 0.8), omega=0.0,
                        person=np.array([2.2, 0.8, 0.0, 0.0]))
    assert still.status == "arrived" and still.command.vx == 0.0


def test_retreat_never_goes_into_the_wall_behind() -> None:
    grid = worlds.box_world()
    nav = Navigator(grid, CFG, "omni")
    pose = (0.4, 0.8, 0.0)  # back 0.3 m from the west wall: it must step aside, not back up
    for k in range(3):
        odom = Odometry(*pose, stamp=0.05 * k)
        out = nav.compute(0.05 * k, odom, _scan(grid, *pose), (1.3, 0.8), omega=0.0,
                          person=np.array([1.3, 0.8, -0.5, 0.0]))
        assert out.status == "retreat"
        traj = out.dwa.trajectories[out.dwa.best_index]
        assert float(grid.clearance(traj[:, :2]).min()) >= CFG.robot.radius
    assert abs(out.command.vy) > 0.05 or out.command.vx >= 0



def _doorway() -> OccupancyGrid:
    """An 8 m x 6 m room split at x = 4 by a wall with a 0.8 m doorway (y 2.6..3.4)."""
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0)),
                 ((4, 0), (4, 2.55)), ((4, 3.45), (4, 6))]:
        g.add_wall(a, b, 0.1)
    return g


def _drive(follower, start: tuple[float, float, float], v0: tuple[float, float, float],
           person, steps: int) -> tuple[float, float]:
    """Close the loop for ``steps`` periods of 0.05 s: the follower sees the person at
    ``person(t)`` every period; the base executes its commands with the ``real`` profile's
    first-order lag (0.1 s) and the acceleration limit. Returns the closest centre distance to
    the person and the least clearance to the walls, m."""
    from rldwa.control.follower import FollowerInput
    from rldwa.types import PersonMeasurement

    grid, dt, tau = follower.navigator.costmap.grid, 0.05, 0.1
    lim = follower.navigator.retreat_limits
    acc = np.array([lim.acc_lin, lim.acc_lin, lim.acc_ang]) * dt
    x, y, th = start
    v = np.array(v0, dtype=float)
    closest, wall = math.inf, math.inf
    for k in range(steps):
        t = dt * k
        p = person(t)
        closest = min(closest, math.hypot(p[0] - x, p[1] - y))
        wall = min(wall, float(grid.clearance(np.array([[x, y]]))[0]))
        out = follower.step(FollowerInput(t, Odometry(x, y, th, *v, stamp=t),
                                          _scan(grid, x, y, th, t), PersonMeasurement(*p, t)))
        u = np.array([out.command.vx, out.command.vy, out.command.omega])
        u = v + (u - v) * (1.0 - math.exp(-dt / tau))
        v = v + np.clip(u - v, -acc, acc)
        x += (v[0] * math.cos(th) - v[1] * math.sin(th)) * dt
        y += (v[0] * math.sin(th) + v[1] * math.cos(th)) * dt
        th += v[2] * dt
    return closest, wall


def _walked_at_in_a_doorway(follower) -> tuple[float, float]:
    """The robot drives at 0.6 m/s into the doorway, 0.35 m from the wall, while the person walks
    back through it at 1 m/s and on past where the robot stands (:func:`_drive`)."""
    return _drive(follower, (3.6, 3.1, 0.0), (0.6, 0.0, 0.0), lambda t: (5.4 - 1.0 * t, 3.0),
                  100)


def test_in_a_doorway_the_robot_brakes_and_backs_off_from_a_person_walking_at_it() -> None:
    from rldwa.control.follower import PersonFollower
    from rldwa.planning.dwa.generator import TrajectoryGenerator

    contact = CFG.robot.radius + CFG.person.radius
    closest, wall = _walked_at_in_a_doorway(PersonFollower(_doorway(), CFG, "omni"))
    assert closest > contact + 0.1
    assert wall >= CFG.robot.radius
    # the same robot whose retreat sees only the one-period window with constant rollouts (and
    # cannot step aside) keeps driving, swerves at the door frame and is walked into
    f = PersonFollower(_doorway(), CFG, "omni")
    f.navigator.aside_dwa = None
    d = f.navigator.retreat_dwa
    d.generator = TrajectoryGenerator(d.limits, CFG.dwa, CFG.sim.dt)
    assert _walked_at_in_a_doorway(f)[0] < contact


def _corridor() -> OccupancyGrid:
    """A 10 m x 1.8 m hallway, 1.56 m between the walls (as h1-corridor-turn-back)."""
    g = OccupancyGrid.empty((10.0, 1.8), 0.05)
    for a, b in [((0.06, 0.06), (9.94, 0.06)), ((9.94, 0.06), (9.94, 1.74)),
                 ((9.94, 1.74), (0.06, 1.74)), ((0.06, 1.74), (0.06, 0.06))]:
        g.add_wall(a, b, 0.12)
    return g


def _walked_at_in_a_corridor(follower, speed: float, walk: float = 7.5) -> tuple[float, float]:
    """The person walks down the corridor's centre line at ``speed`` m/s straight at the robot
    standing 1 m ahead of them, and on for ``walk`` m, by default to the corridor's end (the
    scripted person never yields; :func:`_drive`)."""
    return _drive(follower, (7.0, 0.9, 0.0), (0.0, 0.0, 0.0),
                  lambda t: (max(8.0 - speed * t, 0.5), 0.9), int(walk / speed / 0.05))


def test_in_a_corridor_a_person_faster_than_the_robot_is_let_pass_not_walked_into() -> None:
    from rldwa.control.follower import PersonFollower

    contact = CFG.robot.radius + CFG.person.radius
    fast = 1.2 * CFG.robot.max_vx  # faster than the base can reverse
    closest, wall = _walked_at_in_a_corridor(PersonFollower(_corridor(), CFG, "omni"), fast)
    assert closest > contact
    assert wall >= CFG.robot.radius
    # backing off alone (the DWA's 1.7 s rollouts, no step-aside planner): backing away always
    # looks best over the horizon, and the robot backs down the corridor until caught
    f = PersonFollower(_corridor(), CFG, "omni")
    f.navigator.aside_dwa = None
    assert _walked_at_in_a_corridor(f, fast)[0] < contact


def test_held_rollouts_stand_at_the_last_pose_past_the_horizon() -> None:
    from rldwa.planning.dwa.proximity import held_rollouts

    gen = TrajectoryGenerator(KinematicLimits.from_robot(CFG.robot, holonomic=True), CFG.dwa, 0.05)
    traj = gen.generate(np.array([2.0, 2.0, 0.3]), np.array([0.3, 0.0, 0.0]), 0.0)
    held = held_rollouts(traj, 1.0)
    step = traj.times[-1] - traj.times[-2]
    n_extra = held.poses.shape[1] - traj.poses.shape[1]
    assert n_extra == math.ceil(1.0 / step - 1e-9)
    np.testing.assert_allclose(np.diff(held.times[-n_extra - 1:]), step)
    assert held.times[-1] == pytest.approx(traj.times[-1] + n_extra * step)
    assert (held.poses[:, -n_extra:] == traj.poses[:, -1:]).all()
    with pytest.raises(ValueError, match="hold_time"):
        PersonProximityCritic(1.0, 0.8, hold_time=-1.0)


def test_held_rollouts_drive_on_until_a_wall_and_the_retreat_keeps_a_reserve() -> None:
    from rldwa.planning.costmap import Costmap
    from rldwa.planning.dwa.proximity import held_rollouts

    costmap = Costmap.from_grid(_corridor(), CFG.robot, CFG.costmap)
    gen = TrajectoryGenerator(KinematicLimits.from_robot(CFG.robot, holonomic=True), CFG.dwa, 0.05)
    traj = gen.generate(np.array([1.5, 0.9, 0.0]), np.array([-0.3, 0.0, 0.0]), 0.0)
    held = held_rollouts(traj, 4.0, costmap, CFG.robot.radius)
    i = int(np.argmin(traj.twists[:, 0]))  # the fastest back-off, toward the wall at x = 0.12
    v = (traj.poses[i, -1, 0] - traj.poses[i, -2, 0]) / (traj.times[-1] - traj.times[-2])
    x = held.poses[i, traj.poses.shape[1]:, 0]
    assert v < -0.3 and x[0] < traj.poses[i, -1, 0]  # it drives on ...
    assert costmap.clearance_at(held.poses[i, :, :2]).min() >= CFG.robot.radius  # ... never in
    assert x[-1] == pytest.approx(x.min()) and x.min() > 0.12 + CFG.robot.radius - 0.05
    # a person walking at 0.5 m/s 1.2 m ahead: over the horizon alone backing at 0.3 m/s keeps
    # the 0.8 m; driven on past it, only backing at about the person's speed does
    ctx = CriticContext(np.empty((0, 2)), np.empty((0, 2)), costmap,
                        person=np.array([2.7 + 3.0, 0.9, -0.5, 0.0]))
    traj = gen.generate(np.array([4.5, 0.9, 0.0]), np.array([-0.3, 0.0, 0.0]), 0.0)
    slow = int(np.argmin(np.abs(traj.twists[:, 0] + 0.3) + np.abs(traj.twists[:, 1])))
    fast = int(np.argmin(np.abs(traj.twists[:, 0] + 0.45) + np.abs(traj.twists[:, 1])))
    horizon = PersonProximityCritic(100.0, 0.8).score(traj, ctx)
    on = PersonProximityCritic(100.0, 0.8, hold_time=1.9,
                               drive_on=CFG.robot.radius).score(traj, ctx)
    assert horizon[slow] == pytest.approx(horizon[fast], abs=1e-9)
    assert on[slow] > on[fast] + 0.05
    with pytest.raises(ValueError, match="drive_on"):
        PersonProximityCritic(1.0, 0.8, hold_time=1.0, drive_on=-0.1)


@pytest.mark.parametrize(("speed", "aside"), [(0.3, False), (0.72, True)])
def test_steps_aside_only_when_backing_off_would_end_in_contact(speed: float, aside: bool) -> None:
    from rldwa.control.follower import PersonFollower

    f = PersonFollower(_corridor(), CFG, "omni")
    nav = f.navigator
    engaged = []
    plan = nav._retreat

    def spy(*args, **kwargs):
        res = plan(*args, **kwargs)
        engaged.append(nav._aside_on)
        return res

    nav._retreat = spy  # type: ignore[method-assign]
    closest, _ = _walked_at_in_a_corridor(f, speed, walk=3.0)
    assert engaged  # the robot retreated in both cases
    # backing off at up to 0.6 m/s outruns a 0.3 m/s walker down the corridor, not a 0.72 one
    # (the whole corridor: at its dead end the robot steps aside from the slow walker too)
    assert any(engaged) == aside
    assert closest > CFG.robot.radius + CFG.person.radius
    assert Navigator(_corridor(), CFG, "diff").aside_dwa is None  # a differential base cannot


def test_a_bystander_walking_at_the_robot_is_given_way_the_target_is_backed_away_from() -> None:
    """The same walker, 1.2 m ahead and walking at the robot at 0.5 m/s in open space: as a
    bystander (the followed person standing 3 m to the side) the robot steps out of their way
    (backing away along their path leads them on: ``real`` random-10, 14 s backing from a
    walker while the target, unseen, was 2-3 m away); as the followed person it backs off."""
    grid = worlds.box_world()
    pose = (2.0, 1.5, 0.0)
    walker = np.array([3.2, 1.5, -0.5, 0.0])
    target = np.array([2.0, 4.5, 0.0, 0.0])
    odom = Odometry(*pose, stamp=0.0)
    nav = Navigator(grid, CFG, "omni")
    out = nav.compute(0.0, odom, _scan(grid, *pose), target[:2], omega=0.0,
                      person=np.vstack((target, walker)), target_rows=1)
    assert out.status == "retreat" and nav._aside_on
    traj = out.dwa.trajectories[out.dwa.best_index]
    gap = np.hypot(*(traj[-1, :2] - (walker[:2] + walker[2:] * ASIDE_TIME)))
    assert abs(traj[-1, 1] - pose[1]) > 0.15 and gap > 0.5  # out of the walker's line
    # the next period the walker is the followed person (the rows changed): back off again
    out = nav.compute(0.05, odom, _scan(grid, *pose, 0.05), walker[:2], omega=0.0,
                      person=walker, target_rows=1)
    assert out.status == "retreat" and not nav._aside_on and out.command.vx < 0
    nav = Navigator(grid, CFG, "omni")
    out = nav.compute(0.0, odom, _scan(grid, *pose), walker[:2], omega=0.0,
                      person=walker, target_rows=1)
    assert out.status == "retreat" and not nav._aside_on and out.command.vx < 0



def test_a_late_step_aside_goes_to_the_wall_at_speed_and_brakes_there() -> None:
    """The person walks at 0.9 m/s (a brisk walk, faster than the base) down the corridor's
    centre line from 1 m ahead: only a step aside at full speed gets the robot out of the way
    in time. Held constant-velocity rollouts must not overshoot the wall at the horizon, so
    near it they only admit slow samples and the robot closes on the wall exponentially
    (``real`` h1-corridor-turn-back seeds 14 and 19); braked rollouts let it go and stop there."""
    from rldwa.control.follower import PersonFollower
    from rldwa.planning.dwa.ramp import RampTrajectoryGenerator

    def walked_at(follower) -> tuple[float, float]:
        return _drive(follower, (7.0, 0.9, 0.0), (0.0, 0.0, 0.0),
                      lambda t: (max(8.0 - 0.9 * t, 0.5), 0.9), 90)

    contact = CFG.robot.radius + CFG.person.radius
    closest, wall = walked_at(PersonFollower(_corridor(), CFG, "omni"))
    assert closest > contact + 0.02
    assert wall >= CFG.robot.radius
    f = PersonFollower(_corridor(), CFG, "omni")
    d = f.navigator.aside_dwa
    d.generator = RampTrajectoryGenerator(d.limits, d.dwa, CFG.sim.dt)  # held rollouts only
    held_closest, held_wall = walked_at(f)
    assert held_closest < contact
    assert held_wall > wall + 0.03  # it stayed farther from the wall it needed


def test_projected_distances_carry_on_a_closing_gap_only() -> None:
    from rldwa.planning.dwa.proximity import projected_distances

    times = np.array([0.1, 0.2, 0.3])
    d = np.array([[1.0, 0.9, 0.8],    # closing at 1 m/s
                  [1.0, 1.1, 1.2],    # opening: nothing added
                  [0.8, 0.8, 0.8]])   # steady
    out = projected_distances(d, times, 0.5)
    assert out.shape == (3, 4)
    assert (out[:, :3] == d).all()
    np.testing.assert_allclose(out[:, 3], [0.8 - 0.5, 1.2, 0.8])
    assert projected_distances(d[:, :1], times[:1], 0.5) is not None
    assert projected_distances(d[:, :1], times[:1], 0.5).shape == (3, 1)
    with pytest.raises(ValueError, match="project"):
        PersonProximityCritic(1.0, 0.8, project=-1.0)


def test_backing_away_from_a_faster_person_scores_by_where_it_leads() -> None:
    """The person walks at the robot 0.1 m/s faster than the base reverses (``real``
    random-144: backed away at 0.6 m/s from a 0.7 m/s walker, toward a doorway they were
    heading for, and was walked into). Over the look-ahead backing straight off keeps them
    outside the contact distance; carried on past it, it only postpones the contact, and
    the critic scores the intrusion it leads to. Outrunning a slower person, or stepping out
    of the line, scores as before."""
    from rldwa.planning.costmap import Costmap
    from rldwa.planning.dwa.generator import Trajectories

    costmap = Costmap.from_grid(worlds.box_world(), CFG.robot, CFG.costmap)
    start = np.array([4.0, 0.8, math.pi])  # facing west, backing east along y = 0.8
    times = 0.1 * np.arange(1, 18)
    a = math.radians(40.0)
    twists = np.array([[-0.6, 0.0, 0.0], [-0.6 * math.cos(a), -0.6 * math.sin(a), 0.0]])
    v_map = np.array([[0.6, 0.0], [0.6 * math.cos(a), 0.6 * math.sin(a)]])
    poses = np.zeros((2, len(times), 3))
    poses[..., :2] = start[:2] + v_map[:, None, :] * times[None, :, None]
    poses[..., 2] = start[2]
    traj = Trajectories(twists, poses, times, start)
    kw = dict(hold_time=1.9, drive_on=CFG.robot.radius)
    plain = PersonProximityCritic(100.0, 0.8, **kw)
    ahead = PersonProximityCritic(100.0, 0.8, project=3.6, **kw)

    def scores(speed: float) -> tuple[np.ndarray, np.ndarray]:
        ctx = CriticContext(np.empty((0, 2)), np.empty((0, 2)), costmap,
                            person=np.array([2.9, 0.8, speed, 0.0]))  # 1.1 m west, walking east
        return plain.score(traj, ctx), ahead.score(traj, ctx)

    p, q = scores(0.7)
    assert q[0] > p[0] + 0.3  # straight back from the faster person: the contact it leads to
    assert q[1] == pytest.approx(p[1], abs=1e-9)  # out of their line: nothing to carry on
    assert q[1] < q[0]
    p, q = scores(0.2)  # a slow person, 2 m behind when the wall stops the robot: no change
    np.testing.assert_allclose(q, p, atol=1e-9)
