"""Everyone walking in the scene: the followed person (index 0) and the scenario's ``others``.

:class:`People` steps the walkers (:mod:`rldwa.sim.pedestrians`; each sees the robot and the other
walkers as discs, positions of the previous step; an :class:`~rldwa.sim.avoidance.AvoidingWalker`
gives way to the target and to the others listed before it, stepped in that order and seeing
where they have just stepped), reports them to the LiDAR as discs, tells whether one hides
another from the camera, and renders what the camera sees of them for the
real perception pipeline: per visible walker its synthetic keypoints
(:meth:`~rldwa.sim.camera.Camera.synthetic_keypoints`), one depth source for all
(:meth:`~rldwa.sim.camera.Camera.depth_lookup`, nearest body wins) and an **appearance
feature**: walker ``i`` has a fixed signature ``s_i``, a unit vector of ``APPEARANCE_DIM``
drawn from ``default_rng(APPEARANCE_SEED + i)`` (a stand-in for a re-id embedding), and each
frame reports ``normalise(s_i + N(0, APPEARANCE_NOISE^2 I))``. The simulator's
:class:`~rldwa.perception.pipeline.PersonLocalizer` compares them as embeddings:
:func:`~rldwa.perception.appearance.cosine_distance` within ``APPEARANCE_GATE``
(:func:`localizer_options`; real frames use the torso colour histogram and Bhattacharyya).

A walker is *occluded* when the segment from the camera to its centre passes closer than a
body radius to the centre of another walker nearer to the camera (whole-body occlusion; partial
occlusion of single joints by other people is not modelled).

Random draws, with others in the scene, per visible walker in index order: the keypoints' 34
normals and 17 uniforms from the simulator's generator, then the depth pixels the pipeline reads;
appearance noise comes from a child generator spawned from the simulator's seed (the main
stream is not consumed by it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from rldwa.geometry import Pose2D
from rldwa.perception.appearance import cosine_distance
from rldwa.perception.keypoints import Keypoints
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.sim.avoidance import AvoidingWalker
from rldwa.sim.camera import Camera
from rldwa.sim.pedestrians import Walker
from rldwa.sim.person import PersonState
from rldwa.types import PersonMeasurement
from rldwa.world.grid import OccupancyGrid

#: Length of the simulated appearance feature.
APPEARANCE_DIM = 16
#: Base seed of the per-walker appearance signatures.
APPEARANCE_SEED = 7100
#: Per-component standard deviation of the per-frame appearance noise (a unit signature).
APPEARANCE_NOISE = 0.05
#: Largest cosine distance ``(1 - cos) / 2`` of a feature to the target's signature: cos >= 0.8
#: (a frame's noise alone gives cos ~0.98; two random 16-d signatures reach 0.8 with p ~0.01 %).
APPEARANCE_GATE = 0.1


def pose_score(kp: Keypoints) -> float:
    """A pose's score: the mean of its 17 joint scores (a hidden joint scores 0), as the
    PoseNet decoders compute it."""
    return float(np.mean(np.nan_to_num(np.asarray(kp.score, dtype=float))))


def localizer_options() -> dict[str, Any]:
    """The :class:`~rldwa.perception.pipeline.PersonLocalizer` keywords for these features."""
    return {"appearance_distance": cosine_distance, "appearance_gate": APPEARANCE_GATE}


def appearance_signature(index: int) -> np.ndarray:
    """The fixed appearance signature (APPEARANCE_DIM,) unit vector of walker ``index``."""
    v = np.random.default_rng(APPEARANCE_SEED + index).standard_normal(APPEARANCE_DIM)
    return v / np.linalg.norm(v)


class People:
    """The target walker (index 0) and the other walkers.

    Parameters
    ----------
    target : Walker
        The followed person.
    others : sequence of Walker
        Other walkers.
    robot_radius : float
        The robot's disc radius, m (walkers steer around it; contacts).
    """

    def __init__(self, target: Walker, others: Sequence[Walker], robot_radius: float) -> None:
        self.walkers: list[Walker] = [target, *others]
        self.robot_radius = float(robot_radius)
        self.signatures = np.array([appearance_signature(i) for i in range(len(self.walkers))])
        self._states: list[PersonState] = []
        self._robot_prev: tuple[float, float] | None = None
        self._app_rng = np.random.default_rng(0)

    @property
    def others(self) -> list[Walker]:
        """The walkers other than the target."""
        return self.walkers[1:]

    def reset(self, rng: np.random.Generator) -> PersonState:
        """Everyone back to the start; returns the target's state."""
        seq = getattr(rng.bit_generator, "seed_seq", None)
        self._app_rng = np.random.default_rng(seq.spawn(1)[0] if seq is not None else 0)
        self._states = [w.reset() for w in self.walkers]
        self._robot_prev = None
        return self._states[0]

    def states(self) -> list[PersonState]:
        """Every walker's current state, target first."""
        return list(self._states)

    def positions(self) -> np.ndarray:
        """Centres (1 + K, 2), m."""
        return np.array([[s[0], s[1]] for s in self._states], dtype=float).reshape(-1, 2)

    def discs(self) -> np.ndarray:
        """Bodies ``[x, y, r]`` (1 + K, 3) for the LiDAR, m."""
        r = np.array([w.radius for w in self.walkers], dtype=float)
        return np.column_stack((self.positions(), r))

    def advance(self, t: float, dt: float, robot_pose: Pose2D) -> PersonState:
        """Step every walker to time ``t``; returns the target's state."""
        discs = self.discs()
        robot = np.array([[robot_pose[0], robot_pose[1], self.robot_radius]])
        # the robot's velocity from its last two poses, and where it will be after this step
        rx, ry = float(robot_pose[0]), float(robot_pose[1])
        prev = self._robot_prev
        rvx, rvy = (0.0, 0.0) if prev is None else ((rx - prev[0]) / dt, (ry - prev[1]) / dt)
        self._robot_prev = (rx, ry)
        robot_next = (rx + rvx * dt, ry + rvy * dt, self.robot_radius, rvx, rvy)
        new: list[PersonState] = []
        for i, w in enumerate(self.walkers):
            if isinstance(w, AvoidingWalker):
                # gives way to the robot and the walkers before it (stepped already: where they
                # are now), keeps off those after it (where they are and where they would walk
                # to): priority in index order
                ahead = [robot_next] + [(s.x, s.y, self.walkers[j].radius, s.vx, s.vy)
                                        for j, s in enumerate(new)]
                later = [(s.x + s.vx * h, s.y + s.vy * h, self.walkers[j].radius, s.vx, s.vy)
                         for j, s in enumerate(self._states) if j > i for h in (0.0, dt)]
                new.append(w.advance_among(t, dt, np.array(ahead, float).reshape(-1, 5),
                                           np.array(later, float).reshape(-1, 5)))
                continue
            bodies = np.vstack((robot, np.delete(discs, i, axis=0)))
            new.append(w.advance(t, dt, bodies))
        self._states = new
        return new[0]

    def contact_code(self, pose: Pose2D) -> int:
        """4 when the robot disc at ``pose`` overlaps another walker (not the target), else 0."""
        for w, s in zip(self.others, self._states[1:], strict=True):
            if math.hypot(pose[0] - s[0], pose[1] - s[1]) < self.robot_radius + w.radius:
                return 4
        return 0

    def occluded(self, pose: Pose2D, index: int, state: PersonState | None = None) -> bool:
        """Whether walker ``index`` (at ``state``, default its current one) is hidden from the
        camera at ``pose`` by another walker (the others at their current states)."""
        p = self.positions()
        if state is not None:
            p[index] = (state[0], state[1])
        c = np.array([pose[0], pose[1]], dtype=float)
        d = p[index] - c
        length = float(np.hypot(*d))
        if length < 1e-9:
            return False
        u = d / length
        for j, w in enumerate(self.walkers):
            if j == index:
                continue
            q = p[j] - c
            along = float(q @ u)
            if 0.0 < along < length and abs(float(q[0] * u[1] - q[1] * u[0])) < w.radius:
                return True
        return False

    def _seen_other(self, camera: Camera, grid: OccupancyGrid, pose: Pose2D, index: int,
                    state: PersonState, rng: np.random.Generator) -> Keypoints | None:
        """The keypoints the pose estimator reports of walker ``index`` (>= 1), or ``None``:
        their centre in view and not hidden by another walker, or, with the centre behind a
        wall's edge (someone stepping out from behind a door frame), enough joints seen that
        the pose's score (the mean joint score, :func:`pose_score`) reaches
        ``camera.min_pose_score``. Draws the keypoints' noise whenever the centre is in the
        field of view and range and not hidden by a walker."""
        xy = (state[0], state[1])
        if not camera.in_frustum(pose, xy) or self.occluded(pose, index):
            return None
        centre_seen = camera.sees(grid, pose, xy)
        kp = camera.synthetic_keypoints(grid, pose, state, rng)
        if centre_seen or pose_score(kp) >= camera.config.min_pose_score:
            return kp
        return None

    def appearance(self, index: int) -> np.ndarray:
        """One noisy appearance feature (APPEARANCE_DIM,) of walker ``index`` (unit vector)."""
        f = self.signatures[index] + APPEARANCE_NOISE * self._app_rng.standard_normal(
            APPEARANCE_DIM)
        return f / np.linalg.norm(f)

    def perceive(
        self,
        camera: Camera,
        localizer: PersonLocalizer,
        grid: OccupancyGrid,
        pose: Pose2D,
        t: float,
        rng: np.random.Generator,
        target_visible: bool,
        target: PersonState | None = None,
        odom: Pose2D | None = None,
        effects_rng: np.random.Generator | None = None,
    ) -> PersonMeasurement | None:
        """One camera frame of everyone in view through the real pipeline (module docstring).

        ``pose`` is the camera's true pose at the frame time ``t``; ``target`` the target's
        state then (default: its current state; the others are taken at their current state);
        ``odom`` the pose handed to the localizer (default ``pose``: the odometry pose at the
        capture in the ``real`` profile); ``effects_rng`` the depth effects' generator
        (:meth:`~rldwa.sim.camera.Camera.depth_lookup`).
        """
        states = list(self._states)
        if target is not None:
            states[0] = target
        kps, feats = [], []
        for i, s in enumerate(states):
            if i == 0:
                if not target_visible:
                    continue
                kp = camera.synthetic_keypoints(grid, pose, s, rng)
            else:
                kp = self._seen_other(camera, grid, pose, i, s, rng)
                if kp is None:
                    continue
            kps.append(kp)
            feats.append(self.appearance(i))
        at = pose if odom is None else odom
        if not kps:
            return localizer.update([], None, at, t)
        people = np.array([[s[0], s[1], s[2]] for s in states], dtype=float)
        depth = camera.depth_lookup(grid, pose, people, rng, effects_rng)
        return localizer.update(kps, depth, at, t, appearance=feats)


class WalkRecord(NamedTuple):
    """What :func:`walk_alone` saw.

    Attributes
    ----------
    closest : ndarray, shape (1 + K, 1 + K)
        Closest distance between the centres of each pair of walkers over the walk, m
        (``inf`` on the diagonal; row and column 0 are the target).
    wall_clearance : float
        Least clearance of the other walkers to the map's obstacles, m.
    arrived : list of float
        Time at which each walker reached its route's end, s (``nan``: never).
    """

    closest: np.ndarray
    wall_clearance: float
    arrived: list[float]


#: Where :func:`walk_alone` keeps the robot: far out of everyone's way.
_NO_ROBOT = (1e3, 1e3, 0.0)


def walk_alone(people: People, grid: OccupancyGrid, seconds: float,
               dt: float = 0.05) -> WalkRecord:
    """Step the walkers alone (the robot far away) for ``seconds`` s from their current state:
    how close each pair came, how close the others came to the walls, when each arrived. The
    check of a pedestrian model (``benchmarks/others_check.py``, the tests)."""
    n = len(people.walkers)
    closest = np.full((n, n), np.inf)
    wall = math.inf
    arrived = [math.nan] * n
    for k in range(1, round(seconds / dt) + 1):
        t = k * dt
        people.advance(t, dt, _NO_ROBOT)
        p = people.positions()
        d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        np.fill_diagonal(d, np.inf)
        closest = np.minimum(closest, d)
        wall = min(wall, float(grid.clearance(p[1:]).min()))
        for i, s in enumerate(people.states()):
            if s.finished and math.isnan(arrived[i]):
                arrived[i] = t
    return WalkRecord(closest, wall, arrived)


__all__ = ["APPEARANCE_DIM", "APPEARANCE_GATE", "People", "WalkRecord", "appearance_signature",
           "localizer_options", "walk_alone"]
