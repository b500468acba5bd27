"""The controller registry: a controller name -> a ready :class:`PersonFollower`.

Names (DESIGN.md section 5):

- ``omni-rl``: omnidirectional base, DWA for (vx, vy), the SAC policy for omega (RL-DWA);
- ``omni-p``: omnidirectional base, DWA for (vx, vy), the authors' heuristic
  ``omega = clip(1.3 dtheta, +-1.5)``; ``omni-p:K`` (or ``gain=K``) uses the gain K (1/s);
- ``omni-dwa``: omnidirectional base, the DWA samples (vx, vy, omega) and its path-alignment
  critic on the heading turns the robot (plain Nav2 DWB on a holonomic base, no heading
  controller): the naive omnidirectional baseline RL-DWA's decoupled yaw is judged against;
- ``diff``: the standard differential drive baseline, DWA for (vx, omega), vy = 0.

:func:`make_follower` is the one place a follower is built from a name (evaluation, the ROS 2
node, replay, the benchmark). Run-time code only: NumPy, no gymnasium, torch or matplotlib.
"""

from __future__ import annotations

from pathlib import Path

from rldwa.config import Config
from rldwa.control.follower import PersonFollower
from rldwa.control.heading import HeadingController, ProportionalHeading, SacHeading
from rldwa.control.policy import NumpyPolicy, default_policy_path
from rldwa.errors import RldwaError
from rldwa.types import Drive
from rldwa.world.grid import OccupancyGrid

CONTROLLERS: dict[str, Drive] = {
    "omni-rl": Drive.OMNI,
    "omni-p": Drive.OMNI,
    "omni-dwa": Drive.OMNI_DWA,
    "diff": Drive.DIFF,
}
"""Controller name -> the follower's drive."""

PolicyLike = NumpyPolicy | str | Path | None
"""A loaded policy, a policy file, or None for the shipped one."""


#: The authors' heuristic gain of ``omni-p``, 1/s.
DEFAULT_GAIN = 1.3


def split_controller(name: str) -> tuple[str, float | None]:
    """``omni-p:K`` -> ``("omni-p", K)`` (a gain K, 1/s); other names -> ``(name, None)``.

    Raises
    ------
    RldwaError
        A gain on another controller, or one that is not a positive number.
    """
    base, sep, tail = name.partition(":")
    if not sep:
        return name, None
    try:
        gain = float(tail)
    except ValueError:
        gain = float("nan")
    if base != "omni-p" or not (0.0 < gain < float("inf")):
        raise RldwaError(f"bad controller {name!r}: only omni-p takes a gain, as omni-p:K "
                         "with K > 0 (1/s)")
    return base, gain


def check_controller(name: str) -> Drive:
    """Return the drive of a controller name (``omni-p:K`` included), or raise a clear error."""
    base, _ = split_controller(name)
    if base not in CONTROLLERS:
        raise RldwaError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}"
                         " (omni-p:K for a gain K)")
    return CONTROLLERS[base]


def sim_drive(drive: Drive | str) -> str:
    """The base kinematics of a follower drive: ``diff`` stays, the rest are ``omni``."""
    return Drive(drive).base


def load_policy(policy: PolicyLike = None) -> NumpyPolicy:
    """``policy`` itself if already loaded, else the file (None: the shipped policy).

    Raises
    ------
    PolicyError
        Missing or corrupt policy file.
    """
    if isinstance(policy, NumpyPolicy):
        return policy
    return NumpyPolicy.load(policy or default_policy_path())


def make_heading(controller: str, config: Config, policy: PolicyLike = None,
                 gain: float | None = None) -> HeadingController:
    """The heading controller of a named controller (omni drives only).

    ``gain`` (1/s): ``omni-p``'s gain when the name (``omni-p:K``) gives none
    (default :data:`DEFAULT_GAIN`).
    """
    base, own = split_controller(controller)
    if base == "omni-rl":
        return SacHeading(load_policy(policy))
    k = own if own is not None else (DEFAULT_GAIN if gain is None else float(gain))
    return ProportionalHeading(gain=k, max_omega=config.robot.max_omega)


def make_follower(
    name: str,
    grid: OccupancyGrid,
    config: Config | None = None,
    policy: PolicyLike = None,
    gain: float | None = None,
) -> PersonFollower:
    """The :class:`PersonFollower` of controller ``name`` on ``grid``.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.
    grid : OccupancyGrid
        The static map.
    config : Config, optional
        All parameters (default: :class:`Config`).
    policy : NumpyPolicy, path or None
        The yaw policy of ``omni-rl`` (loaded once by the caller and shared, or a file; None:
        the shipped policy). Ignored by the other controllers.
    gain : float, optional
        ``omni-p``'s proportional gain, 1/s (see :func:`make_heading`).

    Raises
    ------
    RldwaError
        Unknown controller name, or a missing or corrupt policy file.
    """
    config = config or Config()
    drive = check_controller(name)
    heading = make_heading(name, config, policy, gain) if drive.external_heading else None
    return PersonFollower(grid, config, drive, heading)  # type: ignore[arg-type]
