"""The follower's estimate of the person: filtered, predicted briefly while unseen, then held.

An alpha-beta filter (a steady-state constant-velocity Kalman filter) on the measured position:

    predict:  x^- = x + v dt
    correct:  r = z - x^-;   x = x^- + alpha r;   v = v + (beta / dt) r

A measurement further from the prediction than a person can have moved is a jump: the gate is
``min(gate, gate_floor + max_speed * dt)`` with ``dt`` the time since the last accepted
measurement (``gate_floor`` covers the measurement's own error: depth and pixel noise, the
shoulders/hips switch of C, gait sway). An isolated jump (a false detection, or a reading on a
walker in front of or beside the target: ``real`` random-11 and random-18, omni-rl, one frame
0.44-0.75 m off at 30 Hz, a target switch each under the fixed gate) is ignored; the track
restarts there only when ``CONFIRM_HITS`` measurements confirm it (each within ``CONFIRM_GAP``
s and the motion gate of the one before, all within ``CONFIRM_WITHIN`` s of the first), also
once the estimate is older than ``predict_horizon``, whatever the distance (a person found again
costs one more frame). After ``SILENCE`` s without a measurement even one inside the gate
waits for a second. A single false detection after a loss, taken at once, sent the robot to
a phantom (``real`` random-10, omni-rl, followed phantoms inside walls for 60 s; random-11, one
false detection 1.1 m from an estimate held for 9 s, inside the gate, did the same). Three hits
instead of two were not needed there and broke the re-acquisition of the h4 door test (diff).
After a gap in the measurements, one farther from the prediction than a person moves in
``FRAME_GAP`` needs the same confirmation: a single frame can move the estimate only by what
one frame can explain.

A confirmed jump restarts the filter at the newest measurement with zero velocity, also inside
``gate``: the measurements showed the prediction wrong by more than motion explains, and its
velocity with it. Blending it in instead (``x^- + alpha r``, and ``beta r / dt`` at the frame
period on the next frames) turned the jump into a velocity: ``real`` random-421, omni-rl: the
target turned back unseen, was measured again 0.9 m behind the extrapolated estimate, and the
correction made the estimate run back at 1.4 m/s; unseen again 0.1 s later, it ran onto a
walker 1.4 m behind the target (a target switch).

While the person is unseen the estimate is extrapolated with the last velocity for at most
``predict_horizon`` seconds and then held, so a person who disappears behind a door is still
approached; after the follower's ``detection_timeout`` the estimate is considered lost.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from rldwa.geometry import Pose2D, map_from_local
from rldwa.types import Odometry, PersonMeasurement

#: A jump is confirmed only by measurements this soon after its first, s (a few frames).
CONFIRM_WITHIN = 1.0
#: Measurements of a jump, each in walking reach of the one before, that confirm it.
CONFIRM_HITS = 2
#: Each confirming measurement comes at most this long after the one before, s: a person seen
#: again is seen in the next frames (30 Hz; 10 Hz with a burst of misses: 0.3 s), two false
#: detections seldom are. Chained over the whole ``CONFIRM_WITHIN``, any two readings within the
#: 1.5 m gate of one second confirmed each other: ``real`` random-40, two false detections 1 s
#: and 0.6 m apart, 3 s after the person was lost, moved the estimate onto a walker (a target
#: switch). Computed (0.15 false detections per s, uniform over the 19 m^2 of the view to 5 m):
#: ~5 % of them found a partner that way, ~1 % with this gap.
CONFIRM_GAP = 0.4
#: After a gap, a measurement farther from the prediction than the motion gate of this gap (s)
#: needs a confirmation too (inside the wider gate of the whole gap: ``real`` random-18, one
#: false detection 0.7 m from an estimate unseen for 1 s, between the target and a walker,
#: moved the estimate onto the walker).
FRAME_GAP = 0.1
#: After this long without an accepted measurement, s, one inside the gate needs a second
#: (within ``CONFIRM_GAP`` and its motion gate) before it is fused: the gate has grown with the
#: silence, and a false detection beside a stale estimate refreshed it (``real`` random-160,
#: omni-rl: the target hidden behind a walker for 2 s, one false detection 0.3 m from the
#: estimate, which then lay beside the walker: a target switch). A person seen again is seen in
#: the next frames: it costs one frame.
SILENCE = 0.5


class TargetEstimate(NamedTuple):
    """The person estimate at a given time.

    Attributes
    ----------
    x, y : float
        Estimated position, m (map frame).
    vx, vy : float
        Estimated velocity, m/s.
    age : float
        Time since the last measurement, s.
    """

    x: float
    y: float
    vx: float
    vy: float
    age: float


class EstimatorState(NamedTuple):
    """A :class:`TargetEstimator`'s whole state (:meth:`TargetEstimator.snapshot`): position
    and velocity (2,) m and m/s, filter time, the pending jump chain, the measurement held after
    a silence and the newest fused stamp, s."""

    x: np.ndarray
    v: np.ndarray
    t: float | None
    jumps: tuple[tuple[float, np.ndarray], ...]
    held: PersonMeasurement | None
    last_seen: float | None


class TargetEstimator:
    """Alpha-beta tracker of the person's position.

    Parameters
    ----------
    alpha, beta : float
        Position and velocity correction gains, in (0, 1].
    predict_horizon : float
        How long the estimate is extrapolated while unseen, s.
    max_speed : float
        Velocity estimates are clipped to this speed, m/s (a walking person).
    gate : float
        Largest gate, m; two jump measurements within it of each other confirm a jump (see the
        module docstring).
    gate_floor : float or None
        Gate at ``dt = 0``, m; the gate grows with ``max_speed * dt`` up to ``gate`` (None: the
        fixed ``gate``, the behaviour before the motion gate).
    min_dt : float
        Shortest interval the velocity correction ``beta * r / dt`` divides by, s. The gains
        are those of a filter sampled at the camera's frame period (1/30 s in ``real``, 1/20 s
        in ``ideal``: unchanged by the floor); a measurement from another source a few ms after
        the last one (the target's LiDAR track, :class:`rldwa.control.follower.PersonFollower`)
        carries that source's offset, not motion, and ``beta / dt`` would turn it into a
        velocity (``real`` h4-door-and-back seed 6, candidate policy: 0.13 m at 17 ms flipped
        the walking person's 0.45 m/s to 0.32 m/s the other way, and the search went the wrong
        way). A Kalman filter's velocity gain is likewise set by the sampling history, not by
        the last interval.
    """

    def __init__(
        self,
        alpha: float = 0.5,
        beta: float = 0.1,
        predict_horizon: float = 3.0,
        max_speed: float = 1.5,
        gate: float = 1.5,
        gate_floor: float | None = 0.35,
        min_dt: float = 0.03,
    ) -> None:
        self.alpha, self.beta = alpha, beta
        self.min_dt = float(min_dt)
        self.gate_floor = gate_floor
        self.predict_horizon = predict_horizon
        self.max_speed = max_speed
        self.gate = gate
        self.reset()

    def reset(self) -> None:
        """Forget the person."""
        self._x = np.zeros(2)
        self._v = np.zeros(2)
        self._t: float | None = None
        self._jumps: list[tuple[float, np.ndarray]] = []
        self._held: PersonMeasurement | None = None  # the first measurement after a silence
        self.last_seen: float | None = None

    @property
    def has_estimate(self) -> bool:
        """Whether the person was ever measured since the last reset."""
        return self.last_seen is not None

    def snapshot(self) -> EstimatorState:
        """The whole state, for :meth:`restore` (copies)."""
        return EstimatorState(self._x.copy(), self._v.copy(), self._t, tuple(self._jumps),
                              self._held, self.last_seen)

    def restore(self, state: EstimatorState) -> None:
        """Go back to a :meth:`snapshot`: the measurements fused since are forgotten."""
        self._x, self._v, self._t = state.x.copy(), state.v.copy(), state.t
        self._jumps = list(state.jumps)
        self._held, self.last_seen = state.held, state.last_seen

    def update(self, z: PersonMeasurement, jump_span: float = 0.0) -> None:
        """Fuse one measurement (ignored when not finite or older than the current estimate).

        ``jump_span`` (s): a jump (module docstring) is confirmed only once its measurements
        also span this long (0: ``CONFIRM_HITS`` of them are enough); for a source whose
        consecutive readings are not independent evidence (one LiDAR track: two scans of the
        wrong segment agree with each other)."""
        self._fuse(z, confirmed=False, jump_span=jump_span)

    def _fuse(self, z: PersonMeasurement, confirmed: bool, jump_span: float = 0.0) -> None:
        """:meth:`update`; ``confirmed``: a measurement after a silence that a later one
        confirmed (fused without waiting again)."""
        if not (math.isfinite(z.x) and math.isfinite(z.y) and math.isfinite(z.stamp)):
            return
        zx = np.array([z.x, z.y], dtype=float)
        if self._t is None or self.last_seen is None:
            self._x, self._v, self._t = zx, np.zeros(2), float(z.stamp)
            self.last_seen = float(z.stamp)
            return
        dt = float(z.stamp) - self._t
        if dt < 0:
            return
        pred = self._x + self._v * min(dt, self.predict_horizon)
        r = zx - pred
        dist = float(np.hypot(*r))
        # the gate of one FRAME_GAP is at most the gate of the whole gap (both `gate` when fixed)
        jumped = dist > self.motion_gate(min(dt, FRAME_GAP)) or dt > self.predict_horizon
        if not jumped and dt > SILENCE and not confirmed:
            held, t = self._held, float(z.stamp)
            if held is None or not (0.0 < t - float(held.stamp) <= CONFIRM_GAP) or float(
                    np.hypot(z.x - held.x, z.y - held.y)) > self.motion_gate(t - float(held.stamp)):
                self._held = z  # wait for a second one (module docstring, ``SILENCE``)
                return
            self._held = None
            self._fuse(held, confirmed=True)  # the first, then this one as usual
            self._fuse(z, confirmed=False)
            return
        if jumped:
            t = float(z.stamp)
            chain = self._jumps
            if chain and t == chain[-1][0]:
                return  # the same reading again (a scan row re-fed each step): no new evidence
            if chain and (t - chain[0][0] > CONFIRM_WITHIN or t - chain[-1][0] > CONFIRM_GAP
                          or float(np.hypot(*(zx - chain[-1][1])))
                          > self.motion_gate(t - chain[-1][0])):
                chain.clear()  # does not continue the chain: a new candidate
            chain.append((t, zx))
            if len(chain) < CONFIRM_HITS or t - chain[0][0] < jump_span:
                return  # unconfirmed: a false detection until enough agree
        self._jumps.clear()
        if jumped:  # confirmed: the old state was wrong, its velocity too (module docstring)
            self._x, self._v = zx, np.zeros(2)
        elif dt > 0:
            self._x = pred + self.alpha * r
            self._v = self._v + (self.beta / max(dt, self.min_dt)) * r
            speed = float(np.hypot(*self._v))
            if speed > self.max_speed:
                self._v *= self.max_speed / speed
        else:
            self._x = self._x + self.alpha * (zx - self._x)
        self._t = float(z.stamp)
        self.last_seen = float(z.stamp)

    def motion_gate(self, dt: float) -> float:
        """Largest plausible distance of a measurement from the prediction ``dt`` s after the
        last accepted one, m: ``min(gate, gate_floor + max_speed * dt)``."""
        if self.gate_floor is None:
            return self.gate
        return min(self.gate, self.gate_floor + self.max_speed * max(0.0, dt))

    def estimate(self, time: float) -> TargetEstimate | None:
        """The estimate at ``time`` (s), or ``None`` if the person was never seen."""
        if self._t is None or self.last_seen is None:
            return None
        age = max(0.0, time - self.last_seen)
        p = self._x + self._v * min(max(0.0, time - self._t), self.predict_horizon)
        return TargetEstimate(float(p[0]), float(p[1]), float(self._v[0]), float(self._v[1]), age)


class PersonTracker:
    """Measurements in, the person estimate at any time out: pose history + placement + filter.

    The follower's step 1 (DESIGN.md section 1), shared with the training environment so the
    policy learns on what the robot sees: each odometry message goes into a
    :class:`~rldwa.control.pose_history.PoseHistory`; a measurement given in the robot frame is
    placed in the map with the pose at its capture stamp (``sync="capture"``, a ``tf2`` lookup
    at the message stamp) or with the latest pose (``sync="latest"``); the
    :class:`TargetEstimator` then filters it at its capture stamp and :meth:`estimate` predicts
    to the time asked for.

    *Frames.* Given the robot pose in a continuous local frame too (ROS ``odom``, REP 105:
    ``local`` in :meth:`observe`; the simulator's ``local_odom`` under a map localiser), the
    history, the placement and the filter work in that frame, and everything the tracker
    returns or takes is converted at its interface with the newest ``map <- local`` transform
    (as :class:`~rldwa.control.lidar_people.LidarPeopleTracker` does). A localiser corrects the
    map pose in steps (Nav2 AMCL after each ``update_min_d`` / ``update_min_a``); filtered in
    the map frame, each step became a person velocity: ``real`` h1-corridor-turn-back seed 19,
    omni-rl, a 3.4 cm correction while the robot stepped aside, 0.6 m from the person walking
    at it, gave the estimate 0.15 m/s toward the robot's side (the person walked straight); the
    person then left the camera's view, the estimate drifted 14 cm on that velocity, and the
    step-aside planner, which scores the predicted person, chose to pass them at 0.46 m (contact).
    In the local frame the person's motion is measured against odometry, which does not jump;
    the estimate moves with each correction as the map pose of the robot does, so the
    robot-person geometry the planner and the heading use stays what was measured.

    Parameters
    ----------
    sync : {"capture", "latest"}
        Placement of robot-frame measurements.
    predict_horizon : float
        :class:`TargetEstimator` extrapolation horizon, s.

    Attributes
    ----------
    placement_yaw : float
        The robot's rotation between the newest robot-frame measurement's capture stamp and
        the pose it was placed with, rad (0 with ``sync="capture"``).
    time_correct : bool
        Whether the newest measurement was placed with the pose at its capture stamp: a
        robot-frame one with ``sync="capture"``, or one given in the map frame. With the
        latest-pose placement it is False, and the estimate's velocity then holds the robot's
        own rotation, not only the person's motion (:func:`feedforward_rate`).
    """

    def __init__(self, sync: str = "capture", predict_horizon: float = 3.0,
                 estimator: TargetEstimator | None = None) -> None:
        from rldwa.control.pose_history import PoseHistory

        if sync not in ("capture", "latest"):
            raise ValueError(f"sync must be 'capture' or 'latest', got {sync!r}")
        self.sync = sync
        self.history = PoseHistory()
        self.filter = estimator or TargetEstimator(predict_horizon=predict_horizon)
        self._latest: tuple[float, float, float] | None = None
        self.placement_yaw = 0.0
        self.time_correct = True
        #: ``map <- local`` (None: the identity, no local pose given).
        self._frame: Pose2D | None = None

    def reset(self) -> None:
        """Forget the poses and the person."""
        self.history.reset()
        self.filter.reset()
        self._latest = None
        self.placement_yaw = 0.0
        self.time_correct = True
        self._frame = None

    @property
    def last_seen(self) -> float | None:
        """Stamp of the newest fused measurement, s (None before the first)."""
        return self.filter.last_seen

    def pose_at(self, stamp: float) -> tuple[float, float, float] | None:
        """The robot's map pose ``(x, y, theta)`` (m, rad) at ``stamp`` (s), from the pose
        history (a ``tf2`` lookup at a message stamp; the nearest end outside it), or None
        before the first pose."""
        p = self.history.lookup(float(stamp))
        f = self._frame
        if p is None or f is None:
            return p
        c, s = math.cos(f.theta), math.sin(f.theta)
        return (f.x + c * p[0] - s * p[1], f.y + s * p[0] + c * p[1],
                math.remainder(p[2] + f.theta, 2.0 * math.pi))

    def _to_local(self, z: PersonMeasurement) -> PersonMeasurement:
        f = self._frame
        if f is None:
            return z
        q = f.to_local((z.x, z.y))[0]
        return z._replace(x=float(q[0]), y=float(q[1]))

    def _to_map(self, z: PersonMeasurement) -> PersonMeasurement:
        f = self._frame
        if f is None:
            return z
        q = f.transform_points((z.x, z.y))[0]
        return z._replace(x=float(q[0]), y=float(q[1]))

    def update(self, z: PersonMeasurement, jump_span: float = 0.0) -> None:
        """Fuse a map-frame measurement from another source (the target's LiDAR track):
        :meth:`TargetEstimator.update` in the tracker's working frame."""
        self.filter.update(self._to_local(z), jump_span)

    def observe(self, odom: Odometry, person: PersonMeasurement | None,
                veto: Callable[[PersonMeasurement], bool] | None = None,
                local: Odometry | None = None) -> None:
        """Add one odometry pose and, when given, place and fuse one measurement (not fused when
        ``veto``, called with the placed measurement in the map frame, says so). ``odom``: the
        robot pose in the map frame; ``local``: the same pose in a continuous local frame, if
        the host has one (class docstring, *Frames*)."""
        from rldwa.control.pose_history import place

        frame = None if local is None else map_from_local(
            (odom.x, odom.y, odom.theta), (local.x, local.y, local.theta))
        if frame is not None:
            self._frame = frame
            odom = local  # type: ignore[assignment]
        self.history.add(odom)
        self._latest = (float(odom.x), float(odom.y), float(odom.theta))
        if person is None:
            return
        if person.frame == "base":
            at_capture = self.history.lookup(person.stamp)
            pose = at_capture if self.sync == "capture" else self._latest
            if pose is None or at_capture is None:
                return
            if math.isfinite(person.x) and math.isfinite(person.y):
                self.placement_yaw = math.remainder(pose[2] - at_capture[2], 2.0 * math.pi)
                self.time_correct = self.sync == "capture"
            person = place(person, pose)
        else:
            if math.isfinite(person.x) and math.isfinite(person.y):
                self.time_correct = True  # given in the map frame: placed by its source
            person = self._to_local(person)
        if veto is not None and veto(self._to_map(person)):
            return
        self.filter.update(person)

    def estimate(self, time: float) -> TargetEstimate | None:
        """:meth:`TargetEstimator.estimate` at ``time`` (s), in the map frame."""
        est = self.filter.estimate(time)
        f = self._frame
        if est is None or f is None:
            return est
        c, s = math.cos(f.theta), math.sin(f.theta)
        return TargetEstimate(f.x + c * est.x - s * est.y, f.y + s * est.x + c * est.y,
                              c * est.vx - s * est.vy, s * est.vx + c * est.vy, est.age)


def los_rate(est: TargetEstimate, odom: Odometry) -> float:
    """Rate of the line-of-sight angle robot -> person in the map frame, rad/s.

    ``(r x (v_p - v_r)) / |r|^2`` with ``r`` the estimated person position relative to the
    robot, ``v_p`` the estimated person velocity and ``v_r`` the robot's odometry velocity in
    the map frame; the bearing error changes at ``los_rate - omega``. 0 when ``|r| < 0.1`` m.
    """
    rx, ry = est.x - odom.x, est.y - odom.y
    r2 = rx * rx + ry * ry
    if r2 < 0.01:
        return 0.0
    c, s = math.cos(odom.theta), math.sin(odom.theta)
    vx = est.vx - (c * odom.vx - s * odom.vy)
    vy = est.vy - (s * odom.vx + c * odom.vy)
    return (rx * vy - ry * vx) / r2


def feedforward_rate(est: TargetEstimate, odom: Odometry, time_correct: bool) -> float:
    """The line-of-sight rate a heading controller may feed forward, rad/s.

    With ``time_correct`` (the estimate was built from measurements placed at their capture
    stamps: :attr:`PersonTracker.time_correct`) this is :func:`los_rate`,
    ``(r x (v_p - v_r)) / |r|^2``: the bearing changes at ``rate - omega``, so turning at the
    rate holds it. Otherwise only the robot's part, ``(r x (-v_r)) / |r|^2``: the bearing
    change caused by the robot's own translation (odometry, immune to the placement error).
    With the latest-pose placement the estimate's velocity contains the robot's rotation
    during the latency (each measurement is placed rotated by what the robot turned since its
    capture), and feeding it forward closes a positive loop (measured: ``omni-p`` 1.3 plus the
    full rate at ``latest``@0.25 s, 10.2 deg mean MAE against 4.68 without; plus the robot's
    part only, 3.46). 0 when ``|r| < 0.1`` m. The follower, the yaw task and the training
    environment all use this function (:class:`rldwa.control.heading.SacHeading` applies it
    with the policy card's ``inference.feedforward.gain``).
    """
    if time_correct:
        return los_rate(est, odom)
    return los_rate(TargetEstimate(est.x, est.y, 0.0, 0.0, est.age), odom)
