"""Other walkers: a crossing person does not take over the track; walkers that yield."""

from __future__ import annotations

import math

import numpy as np

from rldwa.config import Config
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.sim.camera import Camera
from rldwa.sim.pedestrians import ScriptedWalker, SocialForceWalker
from rldwa.sim.people import People, localizer_options
from rldwa.types import Command
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import PersonRoute

CFG = Config()


def _room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 6.0), 0.05, origin=(-2.0, -3.0))
    g.add_wall((-1.95, -2.95), (5.95, -2.95), 0.1)
    g.add_wall((5.95, -2.95), (5.95, 2.95), 0.1)
    g.add_wall((5.95, 2.95), (-1.95, 2.95), 0.1)
    g.add_wall((-1.95, 2.95), (-1.95, -2.95), 0.1)
    return g


def _crossing(localizer: PersonLocalizer, seed: int) -> list[tuple[float, np.ndarray | None]]:
    """The target stands 4 m ahead; another person crosses in front of it at 2.5 m."""
    grid = _room()
    target = ScriptedWalker(PersonRoute(np.array([[4.0, 0.0], [4.0, 0.05]]), 0.01), 0.25)
    other = ScriptedWalker(PersonRoute(np.array([[2.5, -2.0], [2.5, 2.0]]), 0.6,
                                       start_delay=1.0), 0.25)
    people = People(target, [other], CFG.robot.radius)
    rng = np.random.default_rng(seed)
    people.reset(rng)
    cam = Camera(CFG.camera)
    pose = (0.0, 0.0, 0.0)
    out = []
    for k in range(1, 180):
        t = 0.05 * k
        people.advance(t, 0.05, pose)
        visible = cam.sees(grid, pose, tuple(people.positions()[0])) and not people.occluded(
            pose, 0)
        m = people.perceive(cam, localizer, grid, pose, t, rng, visible)
        out.append((t, None if m is None else np.array([m.x, m.y])))
    return out


def test_a_crossing_person_does_not_take_over_the_track() -> None:
    switched = 0
    for seed in range(3):
        loc = PersonLocalizer(CFG.camera, **localizer_options())
        meas = _crossing(loc, seed)
        got = [p for _, p in meas if p is not None]
        assert len(got) > 100
        far = [p for p in got if np.hypot(*(p - [4.0, 0.0])) > 0.5]
        assert not far, f"seed {seed}: {len(far)} measurements on someone else"
        assert any(p is not None for t, p in meas if t > 7.0)  # the target is found again
        # without the identity checks the same crossing hands the track to the other person
        blind = PersonLocalizer(CFG.camera, reacquire_gate=100.0, appearance_gate=2.0)
        bad = [p for _, p in _crossing(blind, seed) if p is not None
               and np.hypot(*(p - [4.0, 0.0])) > 0.5]
        switched += bool(bad)
    assert switched >= 1  # the test scene does provoke a switch


def test_yielding_walker_steers_around_a_standing_robot_and_the_walls() -> None:
    grid = _room()
    w = SocialForceWalker(PersonRoute(np.array([[-1.0, 0.05], [5.0, 0.05]]), 0.5), 0.25, grid)
    w.reset()
    robot = np.array([[2.0, 0.0, CFG.robot.radius]])
    dmin, states = math.inf, []
    for k in range(1, 600):
        s = w.advance(0.05 * k, 0.05, robot)
        states.append(s)
        dmin = min(dmin, math.hypot(s.x - 2.0, s.y))
        assert float(grid.clearance(np.array([s.x, s.y]))) >= 0.25
    assert dmin > CFG.robot.radius + 0.25 + 0.1  # never touched the robot
    assert states[-1].x > 4.5  # and went on to the route's end
    scripted = ScriptedWalker(w.route, 0.25)
    assert min(math.hypot(scripted.advance(t, 0.05, robot).x - 2.0,
                          scripted.advance(t, 0.05, robot).y)
               for t in np.arange(0, 15, 0.05)) < 0.1  # the scripted one walks right through


def test_real_profile_frames_do_not_see_the_target_through_another_walker() -> None:
    """Frames captured between control steps (real profile) hide the target behind a walker
    crossing the line of sight, as the step's own view does: nothing measured on the walker."""
    from rldwa.config import load_config
    from rldwa.geometry import Pose2D
    from rldwa.sim.simulator import Simulator
    from rldwa.world.scenario import Scenario

    target = PersonRoute(np.array([[4.0, 0.0], [4.0, 0.05]]), 0.01)
    # crossing 0.6 m in front of the target: a measurement at its depth would pass the gates
    crossing = PersonRoute(np.array([[3.4, -2.0], [3.4, 2.0]]), 0.6, start_delay=1.0)
    sc = Scenario("crossing", _room(), Pose2D(0.0, 0.0, 0.0), target, 6.0, others=(crossing,))
    on_walker = 0
    for seed in range(3):
        sim = Simulator(sc, load_config({}, profile="real"), rng=np.random.default_rng(seed))
        hidden = 0
        for _ in range(100):  # creeping forward: frames between steps see from new poses
            obs = sim.step(Command(0.02, 0.0, 0.0))
            hidden += not obs.person_visible
            m = obs.person
            if m is not None:  # robot frame ~ map frame here (heading 0, x < 0.1 m)
                w = sim.people.positions()[1]
                on_walker += math.hypot(m.x + obs.odom.x - w[0], m.y - w[1]) < 0.35
        assert hidden > 5  # the walker did pass in front
    assert on_walker == 0


def _half_behind_a_door_frame(min_pose_score: float) -> list[np.ndarray]:
    """A walker stands 3 m ahead, their centre 5 cm behind the end of a wall that comes in
    from the left (a door frame), their right side out in the open. Returns the positions the
    localiser lists among ``others`` over 20 frames (the target stands in view elsewhere)."""
    from dataclasses import replace

    grid = _room()
    grid.add_wall((3.2, 2.9), (3.2, 0.05), 0.1)  # its end 5 cm left of the walker's centre
    target = ScriptedWalker(PersonRoute(np.array([[-1.0, 2.0], [-1.0, 2.05]]), 0.01), 0.25)
    walker = ScriptedWalker(PersonRoute(np.array([[3.4, 0.0], [3.3, 0.0]]), 0.01),
                            0.25)  # facing the camera
    people = People(target, [walker], CFG.robot.radius)
    rng = np.random.default_rng(3)
    people.reset(rng)
    cam = Camera(replace(CFG.camera, min_pose_score=min_pose_score))
    loc = PersonLocalizer(cam.config, **localizer_options())
    pose = (0.0, 0.0, 0.0)
    assert not cam.sees(grid, pose, (3.4, 0.0))  # the centre is hidden
    found = []
    for k in range(1, 21):
        t = 0.05 * k
        people.advance(t, 0.05, pose)
        people.perceive(cam, loc, grid, pose, t, rng, False)
        found += [np.array([o.x, o.y]) for o in loc.others]
    return found


def test_someone_half_behind_a_door_frame_is_reported_from_their_torso() -> None:
    """random-34, -214: a walker stepping out from behind a door frame hid the target from
    the scan while the camera, which reported only people whose centre it saw, gave nothing.
    A pose estimator reports half a body; its torso joints place it near its centre."""
    found = _half_behind_a_door_frame(CFG.camera.min_pose_score)
    # on the body surface within half a shoulder width of the centre (a reading off the
    # silhouette's edge may take the wall's depth behind)
    assert sum(np.hypot(*(p - (3.4, 0.0))) < 0.3 for p in found) >= 15
    assert not _half_behind_a_door_frame(1.0)  # only centres seen: nothing
