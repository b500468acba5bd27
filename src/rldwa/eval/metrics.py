"""Metrics of a person-following run, computed from the simulator's ground-truth log.

The paper measures the bearing error ``dtheta`` (the angle between the robot's heading and the line
robot -> person) with an ultra-wideband system and reports its mean, standard deviation, RMSE and
MAE along the path, averaged over seven runs (Table 1). Two versions are computed here:

- ``dtheta_*``: exact, from the logged true poses at every step;
- ``dtheta_uwb_*``: as the paper's UWB measured it (:func:`uwb_bearing`): positions at
  :data:`UWB_RATE_HZ` with ``N(0, UWB_SIGMA^2)`` noise per axis on the robot's anchor (at its
  centre) and on the person's tag, the tag held :data:`UWB_TAG_OFFSET` m off the body centre
  (in a direction fixed in the body frame, drawn per run: how it was held is unknown), the
  robot's heading exact ("aligned with the UWB system"). The figures of a decawave-class UWB
  system: ~0.10 m standard deviation at ~10 Hz (Qorvo DWM1001 data sheet and evaluations).
  Its noise comes from a generator seeded by the run's seed, so it is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from rldwa.eval.follow_metrics import diagnostics
from rldwa.geometry import wrap_angle

#: UWB position noise, m (standard deviation per axis).
UWB_SIGMA = 0.10
#: UWB update rate, Hz.
UWB_RATE_HZ = 10.0
#: Distance of the person's tag from the body centre, m.
UWB_TAG_OFFSET = 0.2
#: Stream id mixed into the run's seed for the UWB noise.
_UWB_STREAM = 0x55B


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one run (the ``RUN`` record of ``metrics.json``, DESIGN.md section 5).

    Attributes
    ----------
    scenario, controller : str
        What was run.
    seed : int
        Seed of the run's generator.
    dtheta_mean_deg, dtheta_std_deg, dtheta_rmse_deg, dtheta_mae_deg : float
        Signed mean, standard deviation, root mean square and mean absolute value of the bearing
        error along the run, degrees.
    in_view_fraction : float
        Fraction of steps with the person inside the camera's view (FOV, range, line of sight).
    wall_collisions, person_contacts : int
        Steps of robot-map overlap, resp. robot-person body overlap
        (:mod:`rldwa.eval.follow_metrics`, as the rest of the home diagnostics below).
    min_person_distance_m, mean_person_distance_m : float
        Robot-person centre distance, m.
    time_too_close_s, target_switches, time_on_wrong_person_s, lost_events, reacquire_time_s, \
stuck_s, final_person_distance_m, final_mode, final_reason, crossings
        Personal space, identity, losses, being stuck, how the run ended, and how often
        another walker crossed between robot and person.
    mean_abs_domega : float
        Mean absolute change of the executed yaw rate between steps, rad/s (smoothness).
    steps : int
        Control steps in the run.
    profile : str
        Sensing profile of the run (``ideal`` or ``real``).
    dtheta_uwb_mean_deg, dtheta_uwb_std_deg, dtheta_uwb_rmse_deg, dtheta_uwb_mae_deg : float
        The same four figures measured as the paper's UWB did (see the module docstring).
    """

    scenario: str
    controller: str
    seed: int
    dtheta_mean_deg: float
    dtheta_std_deg: float
    dtheta_rmse_deg: float
    dtheta_mae_deg: float
    in_view_fraction: float
    wall_collisions: int
    person_contacts: int
    min_person_distance_m: float
    mean_person_distance_m: float
    mean_abs_domega: float
    steps: int
    profile: str = "ideal"
    dtheta_uwb_mean_deg: float = float("nan")
    dtheta_uwb_std_deg: float = float("nan")
    dtheta_uwb_rmse_deg: float = float("nan")
    dtheta_uwb_mae_deg: float = float("nan")
    time_too_close_s: float = 0.0
    target_switches: int = 0
    time_on_wrong_person_s: float = 0.0
    lost_events: int = 0
    reacquire_time_s: float = 0.0
    stuck_s: float = 0.0
    final_person_distance_m: float = float("nan")
    final_mode: str = ""
    final_reason: str = ""
    crossings: int = 0

    def to_dict(self) -> dict[str, float | int | str]:
        """A JSON-ready dict."""
        return asdict(self)


def bearing_errors(robot: np.ndarray, person: np.ndarray) -> np.ndarray:
    """Bearing error per step, rad: ``wrap(atan2(yP - y, xP - x) - theta)``.

    Parameters
    ----------
    robot : ndarray, shape (N, 3)
        Robot poses x, y, theta (m, rad).
    person : ndarray, shape (N, 2)
        Person positions, m.
    """
    d = np.asarray(person, float) - np.asarray(robot, float)[:, :2]
    return np.asarray(wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - robot[:, 2]))


def uwb_bearing(
    log: Mapping[str, np.ndarray],
    rng: np.random.Generator,
    sigma: float = UWB_SIGMA,
    rate_hz: float = UWB_RATE_HZ,
    tag_offset: float = UWB_TAG_OFFSET,
) -> np.ndarray:
    """The bearing error as the UWB system measures it, rad, one value per UWB sample.

    Parameters
    ----------
    log : mapping
        ``t`` (N,) s, ``robot`` (N, 3), ``person`` (N, 2), ``person_heading`` (N,) (the first
        record, the reset state, is skipped).
    rng : numpy.random.Generator
        Draws, in order: the tag's direction in the body frame (1 uniform), then per sample
        4 normals (robot x, y, tag x, y).
    sigma, rate_hz, tag_offset : float
        Noise per axis (m), sample rate (Hz), tag distance from the body centre (m).

    Returns
    -------
    numpy.ndarray
        (M,) bearing errors at the samples ``t = k / rate_hz`` within the run.
    """
    t = np.asarray(log["t"], float)[1:]
    robot = np.asarray(log["robot"], float)[1:]
    person = np.asarray(log["person"], float)[1:]
    heading = np.asarray(log.get("person_heading", np.zeros(len(t) + 1)), float)[1:]
    if len(t) == 0:
        return np.empty(0)
    grid = np.arange(math.ceil(t[0] * rate_hz - 1e-9), math.floor(t[-1] * rate_hz + 1e-9) + 1)
    idx = np.clip(np.searchsorted(t, grid / rate_hz - 1e-9), 0, len(t) - 1)
    phi = float(rng.uniform(0.0, 2.0 * math.pi))
    ang = heading[idx] + phi
    n = rng.standard_normal((len(idx), 4)) * sigma
    tag = person[idx] + tag_offset * np.column_stack((np.cos(ang), np.sin(ang))) + n[:, 2:]
    rob = robot[idx].copy()
    rob[:, :2] += n[:, :2]
    return bearing_errors(rob, tag)


def compute_metrics(
    log: Mapping[str, np.ndarray],
    scenario: str = "",
    controller: str = "",
    seed: int = 0,
    profile: str = "ideal",
    trace: Mapping[str, np.ndarray] | None = None,
    min_distance: float = 0.8,
    truncate_distance: float = 1.0,
) -> RunMetrics:
    """Metrics of one run from a :class:`~rldwa.sim.simulator.SimLog` array dict.

    Uses the keys ``robot`` (N, 3), ``person`` (N, 2), ``visible`` (N,), ``collision`` (N,) and
    ``robot_vel`` (N, 3), and for the home diagnostics ``t`` and the optional keys of
    :func:`~rldwa.eval.follow_metrics.diagnostics` with the follower's ``trace``. The first
    record (the reset state) is excluded: it precedes any command.
    """
    robot = np.asarray(log["robot"], float)[1:]
    person = np.asarray(log["person"], float)[1:]
    if len(robot) == 0:
        raise ValueError("the log has no step after reset")
    dth = np.degrees(bearing_errors(robot, person))
    dist = np.hypot(*(person - robot[:, :2]).T)
    omega = np.asarray(log["robot_vel"], float)[:, 2]
    uwb = np.empty(0)
    if "t" in log:  # the UWB samples need the times
        uwb = np.degrees(uwb_bearing(log, np.random.default_rng([int(seed) & 0xFFFFFFFF,
                                                                  _UWB_STREAM])))
    if len(uwb) == 0:
        uwb = np.array([np.nan])
    if "t" not in log:
        log = {**log, "t": np.arange(len(robot) + 1, dtype=float)}
    diag = diagnostics(log, trace, min_distance, truncate_distance)
    return RunMetrics(
        scenario=scenario,
        controller=controller,
        seed=int(seed),
        dtheta_mean_deg=float(dth.mean()),
        dtheta_std_deg=float(dth.std()),
        dtheta_rmse_deg=float(np.sqrt(np.mean(dth**2))),
        dtheta_mae_deg=float(np.abs(dth).mean()),
        in_view_fraction=float(np.mean(np.asarray(log["visible"], bool)[1:])),
        wall_collisions=diag.wall_collisions,
        person_contacts=diag.person_contacts,
        min_person_distance_m=float(dist.min()),
        mean_person_distance_m=float(dist.mean()),
        mean_abs_domega=float(np.abs(np.diff(omega)).mean()) if len(omega) > 1 else 0.0,
        steps=len(robot),
        profile=str(profile),
        dtheta_uwb_mean_deg=float(uwb.mean()),
        dtheta_uwb_std_deg=float(uwb.std()),
        dtheta_uwb_rmse_deg=float(np.sqrt(np.mean(uwb**2))),
        dtheta_uwb_mae_deg=float(np.abs(uwb).mean()),
        time_too_close_s=diag.time_too_close_s,
        target_switches=diag.target_switches,
        time_on_wrong_person_s=diag.time_on_wrong_person_s,
        lost_events=diag.lost_events,
        reacquire_time_s=diag.reacquire_time_s,
        stuck_s=diag.stuck_s,
        final_person_distance_m=diag.final_person_distance_m,
        final_mode=diag.final_mode,
        final_reason=diag.final_reason,
        crossings=diag.crossings,
    )


_NUMERIC = [f.name for f in fields(RunMetrics)
            if f.name not in ("scenario", "controller", "seed", "profile", "final_mode",
                              "final_reason")]


def summarise(runs: Sequence[RunMetrics]) -> list[dict[str, float | int | str]]:
    """One ``SUMMARY`` per (scenario, controller): ``runs`` and the mean of every numeric field.

    The paper averages each metric over its seven runs; so does this (the std column is the mean
    of the per-run standard deviations, not the spread across runs).
    """
    groups: dict[tuple[str, str, str], list[RunMetrics]] = {}
    for r in runs:
        groups.setdefault((r.scenario, r.controller, r.profile), []).append(r)
    out: list[dict[str, float | int | str]] = []
    for (scenario, controller, profile), rs in groups.items():
        row: dict[str, float | int | str] = {
            "scenario": scenario,
            "controller": controller,
            "profile": profile,
            "runs": len(rs),
        }
        for name in _NUMERIC:
            row[name] = float(np.mean([getattr(r, name) for r in rs]))
        out.append(row)
    return out
