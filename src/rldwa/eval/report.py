"""Reports: scenario drawings (``rldwa show``), trajectory figures, the paper-style table.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through
``pyplot``, so nothing here touches global matplotlib state or needs a display.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rldwa.atomic import atomic_open, atomic_write_text, safe_filename
from rldwa.config import Config, RobotConfig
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
    with atomic_open(out, "wb", what="figure") as fh:
        fig.savefig(fh, format=ext[1:], bbox_inches="tight")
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


# ---------------------------------------------------------------------- evaluation reports
#: The paper's Table 1: dtheta mean, std, RMSE, MAE (deg), averaged over seven real runs.
PAPER_TABLE1: dict[tuple[str, str], tuple[float, float, float, float]] = {
    ("s1-u-path", "omni-rl"): (3.36, 10.45, 10.71, 8.57),
    ("s1-u-path", "diff"): (16.00, 63.41, 68.31, 57.20),
    ("s2-narrow", "omni-rl"): (-4.35, 8.71, 9.45, 8.08),
    ("s2-narrow", "diff"): (-15.67, 53.99, 58.48, 50.11),
    ("s3-clutter", "omni-rl"): (0.35, 8.26, 8.33, 6.61),
    ("s3-clutter", "diff"): (12.34, 42.19, 45.05, 37.38),
    ("s4-wall", "omni-rl"): (4.56, 11.28, 13.13, 10.58),
    ("s4-wall", "diff"): (27.66, 20.95, 35.07, 29.19),
}


def format_table(summary: Sequence[Mapping[str, Any]], with_paper: bool = True) -> str:
    """The paper-style table (Markdown) of per-(scenario, controller) means, beside Table 1.

    Columns: dtheta mean / std / RMSE / MAE in degrees (exact), the MAE as the paper's UWB
    measured it (:func:`rldwa.eval.metrics.uwb_bearing`), the fraction of time the person was in
    the camera's view, wall collisions and person contacts (steps) per run, the minimum and mean
    robot-person distance, target switches and lost events per run; then the paper's four
    figures where the paper has that cell (its "Omnidir." is ``omni-rl``).
    """
    head = ["Scenario", "Controller", "Runs", "Mean", "Std", "RMSE", "MAE", "UWB MAE", "In view",
            "Wall", "Contact", "Min d. m", "Dist. m", "Switch", "Lost"]
    if with_paper:
        head += ["Paper mean", "Paper std", "Paper RMSE", "Paper MAE"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in summary:
        cells = [
            str(row["scenario"]), str(row["controller"]), str(row["runs"]),
            f"{row['dtheta_mean_deg']:.2f}", f"{row['dtheta_std_deg']:.2f}",
            f"{row['dtheta_rmse_deg']:.2f}", f"{row['dtheta_mae_deg']:.2f}",
            f"{float(row.get('dtheta_uwb_mae_deg', float('nan'))):.2f}",
            f"{100 * float(row['in_view_fraction']):.1f} %", f"{row['wall_collisions']:.1f}",
            f"{row['person_contacts']:.1f}", f"{row['min_person_distance_m']:.2f}",
            f"{row['mean_person_distance_m']:.2f}", f"{row['target_switches']:.1f}",
            f"{row['lost_events']:.1f}",
        ]
        if with_paper:
            paper = PAPER_TABLE1.get((str(row["scenario"]), str(row["controller"])))
            cells += [f"{v:.2f}" for v in paper] if paper else ["-"] * 4
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_trajectory(
    scenario: Scenario,
    log: Mapping[str, np.ndarray],
    out: str | Path,
    title: str | None = None,
    arrow_every: float = 2.0,
    config: Config | None = None,
) -> Path:
    """A trajectory figure in the style of the paper's Figure 3.

    The map; the robot's path (orange); the person's path (blue); every ``arrow_every`` seconds a
    red arrow at the robot's pose with the person's position at the same instant (blue dot) and
    a thin line joining them; the camera's field of view drawn at the last arrow. Steps where
    the person was out of view are marked on the robot's path with grey crosses.
    """
    cfg = config or Config()
    t = np.asarray(log["t"], float)
    robot = np.asarray(log["robot"], float)
    person = np.asarray(log["person"], float)
    visible = np.asarray(log["visible"], bool)
    fig = new_figure(*scenario.grid.size_m)
    ax = fig.add_subplot(1, 1, 1)
    draw_grid(ax, scenario.grid)
    ax.plot(person[:, 0], person[:, 1], color="tab:blue", lw=1.2, alpha=0.7, label="person")
    ax.plot(robot[:, 0], robot[:, 1], color="tab:orange", lw=2.0, label="robot")
    hidden = ~visible
    if hidden.any():
        ax.plot(robot[hidden, 0], robot[hidden, 1], "x", color="0.45", ms=3, alpha=0.6,
                label="person out of view")
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.05
    every = max(1, round(arrow_every / dt))
    idx = np.arange(0, len(t), every)
    L = 0.35
    for k in idx:
        x, y, th = robot[k]
        ax.plot([x, person[k, 0]], [y, person[k, 1]], color="0.6", lw=0.5, zorder=3)
        ax.annotate("", xy=(x + L * np.cos(th), y + L * np.sin(th)), xytext=(x, y),
                    arrowprops={"arrowstyle": "-|>", "color": "red", "lw": 1.4}, zorder=4)
        ax.plot(person[k, 0], person[k, 1], "o", color="tab:blue", ms=4, zorder=4)
    if len(idx):
        k = idx[-1]
        x, y, th = robot[k]
        half = cfg.camera.hfov / 2
        r = min(cfg.camera.range_max, 2.5)
        a = np.linspace(th - half, th + half, 20)
        ax.fill(np.r_[x, x + r * np.cos(a)], np.r_[y, y + r * np.sin(a)], color="red", alpha=0.08,
                zorder=2)
    ax.set_title(title or scenario.name, fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    return save_figure(fig, out)


def metrics_document(results: Sequence[Any]) -> dict[str, Any]:
    """``{"runs": [RUN...], "summary": [SUMMARY...]}`` (DESIGN.md section 5)."""
    from rldwa.eval.metrics import summarise

    metrics = [r.metrics for r in results]
    return {"runs": [m.to_dict() for m in metrics], "summary": summarise(metrics)}


def write_report(
    results: Sequence[Any],
    out: str | Path | None = None,
    json_path: str | Path | None = None,
    plots: str | Path | None = None,
) -> None:
    """Write an evaluation's outputs.

    ``out``: ``metrics.json``, ``table.md`` and one trajectory figure per scenario and
    controller (its first run) in that folder. ``json_path``: ``metrics.json`` only.
    ``plots``: one figure per run, each on the :class:`Scenario` its result carries (the world
    that was run). Every file is written atomically.
    """
    import json

    from rldwa.eval.metrics import summarise

    doc = metrics_document(results)
    text = json.dumps(doc, indent=2) + "\n"

    def fig(res: Any, path: Path) -> None:
        m = res.metrics
        if res.scenario is None:
            raise ValueError(f"run {m.scenario}/{m.controller}/{m.seed} carries no scenario")
        title = (f"{m.scenario} - {m.controller} (seed {m.seed}): |dtheta| {m.dtheta_mae_deg:.1f}"
                 f" deg, in view {100 * m.in_view_fraction:.0f} %")
        plot_trajectory(res.scenario, res.log, path, title=title)

    if out is not None:
        out = Path(out)
        atomic_write_text(out / "metrics.json", text)
        atomic_write_text(out / "table.md", format_table(summarise([r.metrics for r in results])))
        done: set[tuple[str, str]] = set()
        for res in results:
            key = (res.metrics.scenario, res.metrics.controller)
            if key not in done:
                done.add(key)
                fig(res, out / safe_filename(key[0], key[1], suffix=".png"))
    if json_path is not None:
        atomic_write_text(Path(json_path), text)
    if plots is not None:
        for res in results:
            m = res.metrics
            fig(res, Path(plots) / safe_filename(m.scenario, m.controller, f"seed{m.seed}",
                                                 suffix=".png"))
