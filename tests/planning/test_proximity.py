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
from rldwa.planning.navigator import Navigator
from rldwa.types import LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid

CFG = Config()


def _scan(grid: OccupancyGrid, x: float, y: float, th: float) -> LaserScan:
    angles = -math.pi + 2 * math.pi / 360 * np.arange(360)
    r = grid.cast_rays(x, y, angles + th, 12.0)
    return LaserScan(np.asarray(r), -math.pi, 2 * math.pi / 360, 0.15, 12.0)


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
