"""Reports: scenario drawings (``rldwa show``) and the drawing helpers trajectory figures reuse.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through
``pyplot``, so nothing here touches global matplotlib state or needs a display.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rldwa.config import RobotConfig
from rldwa.errors import RldwaError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from rldwa.geometry import Pose2D
    from rldwa.world.grid import OccupancyGrid
    from rldwa.world.scenario import PersonRoute, Scenario

FIGURE_FORMATS = (".png", ".pdf", ".svg")
"""File extensions :func:`save_figure` writes."""

FREE_RGB = (1.0, 1.0, 1.0)
OBSTACLE_RGB = (0.17, 0.17, 0.2)
UNKNOWN_RGB = (0.74, 0.74, 0.74)
ROUTE_COLOR = "tab:blue"
ROBOT_COLOR = "tab:red"


def grid_rgb(grid: OccupancyGrid) -> np.ndarray:
    """An RGB image (H, W, 3) of the grid: free white, obstacles dark, unknown grey.

    Partial occupancy (1..64, below the lethal threshold) is shaded between free and obstacle.
    """
    data = grid.data.astype(float)
    img = np.empty((*grid.shape, 3))
    frac = np.clip(data / 100.0, 0.0, 1.0)[..., None]
    img[:] = (1 - frac) * np.array(FREE_RGB) + frac * np.array(OBSTACLE_RGB)
    img[grid.data < 0] = UNKNOWN_RGB
    img[grid.data >= grid.lethal_threshold] = OBSTACLE_RGB
    return img


def draw_grid(ax: Axes, grid: OccupancyGrid) -> None:
    """Draw ``grid`` in metres (map frame) with equal aspect, row 0 at the bottom."""
    ax.imshow(grid_rgb(grid), origin="lower", extent=grid.extent, interpolation="nearest",
              zorder=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_route(ax: Axes, route: PersonRoute, color: str = ROUTE_COLOR,
               label: str | None = "person route") -> None:
    """Draw the route as a line with numbered waypoint markers, pauses as rings, the start dot."""
    wp = np.asarray(route.waypoints)
    ax.plot(wp[:, 0], wp[:, 1], "-", color=color, lw=1.6, alpha=0.85, zorder=2, label=label)
    ax.plot(wp[:, 0], wp[:, 1], "o", color=color, ms=3.5, zorder=3)
    for k, (x, y) in enumerate(wp):
        ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6,
                    color=color, zorder=4)
    for p in route.pauses:
        x, y = wp[p.at]
        ax.plot(x, y, "o", ms=11, mfc="none", mec="tab:orange", mew=1.6, zorder=3)
        ax.annotate(f"{p.seconds:g} s", (x, y), textcoords="offset points", xytext=(6, -10),
                    fontsize=7, color="tab:orange", zorder=4)
    ax.plot(*wp[0], "o", color=color, ms=9, mec="k", zorder=5, label="person start")
    ax.plot(*wp[-1], "s", color=color, ms=7, mec="k", zorder=5, label="person end")
    if route.pauses:
        ax.plot([], [], "o", ms=9, mfc="none", mec="tab:orange", mew=1.6, label="pause")


def draw_robot(ax: Axes, pose: Pose2D, radius: float | None = None, color: str = ROBOT_COLOR,
               label: str | None = "robot start") -> None:
    """Draw a robot pose: its footprint circle (``radius`` m) and a heading arrow."""
    from matplotlib.patches import Circle

    r = RobotConfig().radius if radius is None else radius
    ax.add_patch(Circle((pose.x, pose.y), r, fc=color, ec="k", alpha=0.35, lw=1.0, zorder=5))
    length = max(2.2 * r, 0.4)
    ax.arrow(pose.x, pose.y, length * math.cos(pose.theta), length * math.sin(pose.theta),
             width=0.25 * r, head_width=0.8 * r, head_length=0.6 * r, length_includes_head=True,
             fc=color, ec="k", lw=0.6, zorder=6, label=label)


def new_figure(width_m: float, height_m: float, max_inches: float = 9.0) -> Figure:
    """A Figure with an Agg canvas sized to a ``width_m x height_m`` map (plus margins)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    scale = max_inches / max(width_m, height_m, 1e-6)
    fig = Figure(figsize=(max(4.0, width_m * scale) + 1.2, max(3.0, height_m * scale) + 1.4),
                 dpi=110)
    FigureCanvasAgg(fig)
    return fig


def figure_format(out: Path) -> str:
    """The lower-case extension of ``out`` if it is in :data:`FIGURE_FORMATS`, else RldwaError."""
    ext = out.suffix.lower()
    if ext not in FIGURE_FORMATS:
        raise RldwaError(f"cannot write figure {out}: extension {out.suffix or '(none)'!r} is "
                         f"not one of {', '.join(FIGURE_FORMATS)}")
    return ext


def save_figure(fig: Figure, out: str | Path) -> Path:
    """Write ``fig`` to ``out`` atomically (temporary file then rename); returns the path.

    Raises
    ------
    RldwaError
        The extension is not one of :data:`FIGURE_FORMATS`, or the file cannot be written.
    """
    out = Path(out)
    ext = figure_format(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=ext)
    except OSError as exc:
        raise RldwaError(f"cannot write figure {out}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format=ext[1:], bbox_inches="tight")
        os.replace(tmp, out)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RldwaError(f"cannot write figure {out}: {exc.strerror}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def plot_scenario(scenario: Scenario, out: str | Path) -> Path:
    """Draw a scenario (map, person route with pauses, robot start pose) to ``out``.

    The format follows the extension (``.png``, ``.pdf``, ``.svg``); parent folders are
    created; the file is written atomically. Returns the written path.

    Raises
    ------
    RldwaError
        Unsupported extension or unwritable destination.
    """
    out = Path(out)
    figure_format(out)  # fail before drawing anything
    fig = new_figure(*scenario.grid.size_m)
    ax = fig.add_subplot(1, 1, 1)
    draw_grid(ax, scenario.grid)
    draw_route(ax, scenario.person)
    draw_robot(ax, scenario.robot_start)
    route = scenario.person
    title = (f"{scenario.name}: route {route.length:.1f} m, walk {route.walk_time:.0f} s "
             f"at {route.speed:g} m/s, duration {scenario.duration:g} s")
    if scenario.description:
        title += "\n" + scenario.description
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(True, lw=0.3, alpha=0.4)
    return save_figure(fig, out)
