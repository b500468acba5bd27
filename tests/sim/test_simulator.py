"""The world step: collisions, person, sensors, termination, log and reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import Config, merge_config
from rldwa.geometry import Pose2D
from rldwa.sim.simulator import Simulator
from rldwa.types import Command
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import Pause, PersonRoute, Scenario

R = Config().robot.radius
RP = Config().person.radius


def _scenario(grid: OccupancyGrid, start: Pose2D, route, duration: float = 30.0, **kw) -> Scenario:
    return Scenario("test", grid, start, PersonRoute(np.asarray(route, float), **kw), duration)


def _follow(sim: Simulator) -> Command:
    """A trivial proportional follower (keeps ~1 m, faces the person)."""
    p, r = sim.person_state, sim.robot_pose
    dx, dy = p.x - r.x, p.y - r.y
    b = math.atan2(dy, dx) - r.theta
    b = (b + math.pi) % (2 * math.pi) - math.pi
    d = math.hypot(dx, dy)
    return Command(0.8 * (d - 1.0) * math.cos(b), 0.8 * (d - 1.0) * math.sin(b), 1.3 * b)


def test_driving_into_a_wall_stops_at_contact_and_counts(box_world):
    sc = _scenario(box_world, Pose2D(1.0, 1.0, math.pi), [[4.5, 3.3]])
    sim = Simulator(sc, rng=np.random.default_rng(0))
    n = 80  # 4 s at 0.5 m/s would be 2 m: far into the wall at x = 0.1
    for _ in range(n):
        obs = sim.step(Command(0.5, 0.0, 0.0))
    log = sim.log.to_arrays()
    x_contact = 0.1 + R
    assert sim.robot_pose.x >= x_contact - box_world.resolution
    assert sim.robot_pose.x <= x_contact + 0.5 * 0.05 + box_world.resolution  # within one step
    assert sim.robot_pose.y == pytest.approx(1.0)
    clear = box_world.clearance(log["robot"][:, :2])
    assert np.all(clear >= R)  # never inside the obstacle
    assert obs.collided and sim.robot_velocity == Command(0.0, 0.0, 0.0)
    assert sim.collisions == int(log["collision"].sum()) > 0
    # It reaches the wall after ~ (1.0 - 0.32) / 0.5 s plus the ramp-up. Afterwards it creeps at
    # most one cell closer (restarting from rest each time), and most steps collide.
    first = int(np.argmax(log["collision"]))
    assert 1.2 < log["t"][first] < 1.8
    assert log["robot"][first, 0] - log["robot"][-1, 0] <= box_world.resolution
    assert sim.collisions >= 0.5 * (n + 1 - first)
    assert np.all(log["robot_vel"][log["collision"]] == 0.0)


def test_robot_driving_into_standing_person_collides(box_world):
    sc = _scenario(box_world, Pose2D(1.0, 3.0, 0.0), [[2.2, 3.0]])
    sim = Simulator(sc, rng=np.random.default_rng(0))
    for _ in range(60):
        sim.step(Command(0.4, 0.0, 0.0))
    gap = math.hypot(sim.robot_pose.x - 2.2, sim.robot_pose.y - 3.0)
    assert R + RP <= gap < R + RP + 0.03
    assert sim.collisions > 10
    assert box_world.clearance(np.array([sim.robot_pose.x, sim.robot_pose.y])) > R


def test_person_walking_into_standing_robot_collides(box_world):
    sc = _scenario(box_world, Pose2D(1.0, 3.0, 0.0), [[2.5, 3.0], [0.4, 3.0]], speed=0.5)
    sim = Simulator(sc, rng=np.random.default_rng(0))
    for _ in range(100):
        sim.step(Command())
    log = sim.log.to_arrays()
    d = np.hypot(*(log["person"] - log["robot"][:, :2]).T)
    np.testing.assert_array_equal(log["collision"], d < R + RP)
    assert sim.collisions == int((d < R + RP).sum()) > 0
    np.testing.assert_allclose(log["robot"], np.tile([1.0, 3.0, 0.0], (len(d), 1)))


@pytest.mark.parametrize("away", [True, False])
def test_robot_a_person_walked_into_may_back_out_but_not_push_in(box_world, away):
    sc = _scenario(box_world, Pose2D(2.0, 3.0, 0.0), [[3.5, 3.0], [0.4, 3.0]], speed=0.5)
    sim = Simulator(sc, rng=np.random.default_rng(0))
    while not sim.step(Command()).collided:  # the person walks into the standing robot
        assert sim.time < 10.0
    x0 = sim.robot_pose.x
    cmd = Command(-0.3 if away else 0.3, 0.0, 0.0)
    log0 = len(sim.log.to_arrays()["t"])
    for _ in range(10):
        sim.step(cmd)
    log = sim.log.to_arrays()
    if away:  # it backs out of the contact; the step is still counted while they overlap
        assert sim.robot_pose.x < x0 - 0.05
        assert np.all(np.diff(log["robot"][log0 - 1:, 0]) < 0)
        assert sim.collisions >= 2
    else:  # pushing into the person is refused: it stays where it was touched
        assert sim.robot_pose.x == pytest.approx(x0)
        assert np.all(log["robot"][log0 - 1:, 0] == pytest.approx(x0))


def _run(sc: Scenario, seed: int, steps: int = 120, drive: str = "omni") -> Simulator:
    sim = Simulator(sc, drive=drive, rng=np.random.default_rng(seed))
    for _ in range(steps):
        sim.step(_follow(sim))
    return sim


def _open_scenario(box_world) -> Scenario:
    return _scenario(
        box_world, Pose2D(0.8, 0.8, 0.0), [[1.8, 0.8], [5.0, 0.8], [5.0, 3.2], [1.0, 3.2]],
        speed=0.5, pauses=(Pause(1, 1.0),), start_delay=0.5,
    )


def test_same_seed_identical_logs_different_seed_different_noise(box_world, tmp_path):
    sc = _open_scenario(box_world)
    a, b, c = _run(sc, 7), _run(sc, 7), _run(sc, 8)
    la, lb, lc = (s.log.to_arrays() for s in (a, b, c))
    for k in la:
        np.testing.assert_array_equal(la[k], lb[k])  # bitwise
    np.testing.assert_array_equal(a.observation.scan.ranges, b.observation.scan.ranges)
    assert not np.array_equal(a.observation.scan.ranges, c.observation.scan.ranges)
    # The controller uses ground truth, so only the noise differs between seeds.
    np.testing.assert_array_equal(la["robot"], lc["robot"])
    # Resetting with a fresh generator of the same seed reproduces the run.
    a.reset(rng=np.random.default_rng(7))
    for _ in range(120):
        a.step(_follow(a))
    for k, v in a.log.to_arrays().items():
        np.testing.assert_array_equal(v, la[k])
    path = a.log.save_npz(tmp_path / "log.npz")
    with np.load(path) as z:
        for k, v in la.items():
            np.testing.assert_array_equal(z[k], v)


def test_log_contents_and_observation(box_world):
    sc = _open_scenario(box_world)
    ideal = merge_config(Config(), {"sim": {"perception": "ideal"}})
    sim = Simulator(sc, ideal, rng=np.random.default_rng(1))
    obs0 = sim.reset()
    assert obs0.time == 0.0 and not obs0.collided
    cmds = [Command(0.1 * (k % 3), 0.05, 0.2) for k in range(40)]
    seen = 0
    for cmd in cmds:
        obs = sim.step(cmd)
        p = sim.person_state
        assert obs.odom[:3] == tuple(sim.robot_pose)
        assert obs.person_visible == sim.camera.sees(box_world, sim.robot_pose, p[:2])
        if obs.person_visible:
            seen += 1
            assert abs(obs.person.x - p.x) < 5 * Config().sim.ideal_noise
            assert obs.person.stamp == obs.time
        else:
            assert obs.person is None
        assert not np.any(np.isnan(obs.scan.ranges)) and obs.scan.stamp == obs.time
    assert seen > 0
    log = sim.log.to_arrays()
    n = len(cmds) + 1
    assert {k: v.shape[0] for k, v in log.items()} == dict.fromkeys(log, n)
    np.testing.assert_array_equal(log["command"][0], 0.0)
    np.testing.assert_array_equal(log["command"][1:], np.array(cmds))
    np.testing.assert_allclose(log["t"], np.arange(n) * 0.05)
    np.testing.assert_allclose(log["person"], sim.person.positions(log["t"]))
    assert log["visible"].dtype == bool and log["collision"].dtype == bool


def test_diff_drive_never_moves_sideways(box_world):
    sim = _run(_open_scenario(box_world), 3, drive="diff")
    log = sim.log.to_arrays()
    assert np.all(log["robot_vel"][:, 1] == 0.0)
    assert np.abs(log["robot_vel"][:, 0]).max() > 0.1


def test_done_after_duration_or_when_person_finished_and_robot_settled(box_world):
    sc = _scenario(box_world, Pose2D(1.0, 1.0, 0.0), [[4.5, 3.3]], duration=10.0)
    sim = Simulator(sc, rng=np.random.default_rng(0))
    k = 0
    while not sim.done:
        sim.step(Command())
        k += 1
    assert k == round(2.0 / 0.05)  # the person has "finished" (a one-point route) at t = 0
    long = _scenario(box_world, Pose2D(1.0, 1.0, 0.0), [[4.5, 3.3], [1.0, 3.3]], duration=3.0)
    sim = Simulator(long, rng=np.random.default_rng(0))
    k = 0
    while not sim.done:
        sim.step(Command())
        k += 1
    assert k == round(3.0 / 0.05)
    # A robot still moving (a 0.1 m circle at 0.1 m/s) does not settle; once stopped it does.
    sim = Simulator(sc, rng=np.random.default_rng(0))
    for _ in range(100):
        sim.step(Command(0.1, 0.0, 1.0))
        assert not sim.done
    k = 0
    while not sim.done:
        sim.step(Command())
        k += 1
    assert k == round(2.0 / 0.05)  # the first braking step already gives 0.025 m/s < 0.05


def test_config_and_start_override(box_world):
    cfg = merge_config(Config(), {"sim": {"dt": 0.1}, "lidar": {"beams": 90}})
    sim = Simulator(_open_scenario(box_world), cfg, rng=np.random.default_rng(0))
    obs = sim.reset(robot_start=Pose2D(2.0, 3.0, 0.5))
    assert len(obs.scan.ranges) == 90 and obs.odom[:3] == (2.0, 3.0, 0.5)
    sim.step(Command(0.6, 0.0, 0.0))
    assert sim.time == pytest.approx(0.1)
    assert sim.robot_velocity.vx == pytest.approx(0.15)  # 1.5 m/s^2 * 0.1 s


def test_paper_scenario_closed_loop_runs():
    scenario_mod = pytest.importorskip("rldwa.world.scenario")
    if not hasattr(scenario_mod, "load_scenario"):
        pytest.skip("load_scenario not available yet")
    sc = scenario_mod.load_scenario("s1-u-path")
    sim = _run(sc, 0, steps=200)
    log = sim.log.to_arrays()
    assert all(np.all(np.isfinite(v)) for v in log.values())
    assert log["visible"][0]  # the person starts in view
    assert np.hypot(*(log["robot"][-1, :2] - log["robot"][0, :2])) > 0.5  # it followed


def test_scalar_clearance_matches_grid_and_edits_are_seen(box_world, rng):
    sc = _open_scenario(box_world)
    sim = Simulator(sc, rng=np.random.default_rng(0))
    pts = rng.uniform([-0.5, -0.5], [6.5, 4.5], size=(300, 2))
    want = box_world.clearance(pts)
    got = np.array([sim.clearance(x, y) for x, y in pts])
    np.testing.assert_allclose(got, want, atol=1e-12)
    # A box added after construction shows up in the scan and blocks motion.
    before = sim.reset(robot_start=Pose2D(1.0, 2.0, 0.0)).scan.ranges[180]  # beam at 0 rad
    box_world.add_rect(1.6, 1.8, 1.8, 2.2)
    after = sim.reset(robot_start=Pose2D(1.0, 2.0, 0.0)).scan.ranges[180]
    assert before == pytest.approx(2.5 - 1.0, abs=0.05)
    assert after == pytest.approx(1.6 - 1.0, abs=0.05)
    assert sim.clearance(1.0, 2.0) == pytest.approx(0.6, abs=box_world.resolution)
