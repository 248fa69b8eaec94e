"""summary.png: the map, the explored tree (paper Fig. 11), the path with both bodies (Fig. 12), the inputs, the
tracking errors; drawn by a sink of its own."""

from __future__ import annotations

import collections
import functools
import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
# The figure is drawn on an Agg canvas of its own, not through pyplot: no global figure manager, no GUI backend,
# and pyplot's import (0.12 s, measured) stays out of every run.
from matplotlib import image as mpimg
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from stack.core.footprint import car_polygon, trailer_polygon
from stack.core.grid import OccupancyGrid
from stack.core.kinematics import trailer_axle
from stack.core.plan import ExploredTree, Plan, cusp_samples
from stack.core.records import RunContext, RunResult, StepRecord
from stack.core.vehicle import VehicleParams
from stack.core.world import World


def _draw_map(ax, world: World, grid: OccupancyGrid, inflated: OccupancyGrid) -> None:
    x0, y0, x1, y1 = world.bounds
    shade = np.where(grid.occupied, 1.0, np.where(inflated.occupied, 0.45, 0.0))
    ax.imshow(shade, origin="lower", extent=(x0, x1, y0, y1), cmap="Greys", vmin=0, vmax=1.6,
              interpolation="nearest")
    for poly in world.obstacles:
        ax.fill(poly[:, 0], poly[:, 1], facecolor="none", edgecolor="k", lw=0.8)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_tree(ax, tree: ExploredTree) -> None:
    if len(tree.collided) == 0:
        return
    free = tree.trailer_xy[~tree.collided]
    hit = tree.trailer_xy[tree.collided]
    ax.add_collection(LineCollection(free, colors="tab:blue", linewidths=0.4, alpha=0.35))
    if len(hit):
        ax.add_collection(LineCollection(hit, colors="tab:red", linewidths=0.4, alpha=0.25))


def _draw_bodies(ax, plan: Plan, p: VehicleParams, every_s: float = 1.5) -> None:
    step = max(1, int(round(every_s / max(plan.dt, 1e-9))))
    idx = list(range(0, len(plan.t), step))
    if idx[-1] != len(plan.t) - 1:
        idx.append(len(plan.t) - 1)
    for k, i in enumerate(idx):
        alpha = 0.25 + 0.75 * k / max(1, len(idx) - 1)
        for poly, color in ((car_polygon(plan.x[i], p), "tab:orange"), (trailer_polygon(plan.x[i], p), "tab:green")):
            closed = np.vstack((poly, poly[:1]))
            ax.plot(closed[:, 0], closed[:, 1], color=color, lw=0.9, alpha=alpha)


DPI = 100
"""Pixels per inch of summary.png."""
PNG_OPTIONS = {"compress_level": 1}
"""zlib's fastest level: 0.12 s less of every run for a file 14 % larger (203 -> 231 KB on parallel, measured)."""
MOVING_SNAPSHOTS = 5
"""How many instants of a run the moving obstacles are drawn at (their closest approach among them)."""


def _draw_moving(ax, world: World, run: dict, label: str, rig: VehicleParams) -> None:
    """The moving obstacles and the rig of ``run`` at a few instants, the closest approach among them, each
    outline labelled with its time, so that who waited for whom can be read off the plot."""
    t = run["t"]
    if not world.moving or len(t) == 0:
        return
    picks = set(np.linspace(0, len(t) - 1, MOVING_SNAPSHOTS - 1).round().astype(int).tolist())
    clearance = run.get("moving_clearance")
    if clearance is not None and len(clearance) == len(t) and np.isfinite(clearance).any():
        picks.add(int(np.nanargmin(np.where(np.isfinite(clearance), clearance, np.nan))))
    for n, i in enumerate(sorted(picks)):
        alpha = 0.3 + 0.7 * n / max(1, len(picks) - 1)
        for k, o in enumerate(world.moving):
            poly = o.polygon_at(t[i])
            ax.fill(poly[:, 0], poly[:, 1], facecolor="tab:red", edgecolor="darkred", alpha=alpha, lw=0.8,
                    zorder=7, label=f"moving obstacles, {label} run" if n == 0 and k == 0 else None)
            ax.annotate(f"{t[i]:.0f}s", poly.mean(axis=0), fontsize=7, color="darkred", zorder=8,
                        xytext=(3, 3), textcoords="offset points")
        for poly in (car_polygon(run["x"][i], rig), trailer_polygon(run["x"][i], rig)):
            closed = np.vstack((poly, poly[:1]))
            ax.plot(closed[:, 0], closed[:, 1], color="tab:blue", lw=0.8, ls="--", alpha=alpha, zorder=6)


def _draw_plan_inputs(ax_steer, ax_hitch, plan: Plan, p: VehicleParams) -> None:
    lim = math.degrees(p.max_steer)
    if plan.search is not None:
        ax_steer.step(plan.search.t, np.degrees(plan.search.u[:, 1]), where="post", color="0.6", lw=1.0,
                      label="delta_f (search path)")
    if plan.steer is not None:
        ax_steer.plot(plan.t, np.degrees(plan.steer), color="k", lw=1.2, label="steer (plan, ramped)")
    else:
        ax_steer.step(plan.t, np.degrees(plan.u[:, 1]), where="post", color="k", lw=1.2, label="delta_f (plan)")
    for s in (-1, 1):
        ax_steer.axhline(s * lim, color="tab:red", ls="--", lw=0.8)
    ax_steer.set_ylabel("front steer [deg]")
    ax_steer.set_title(f"steering input against its limits (+/-{lim:.1f} deg)")
    hitch = np.degrees(plan.x[:, 2] - plan.x[:, 3])
    ax_hitch.plot(plan.t, hitch, color="k", lw=1.2, label="hitch (plan)")
    ax_hitch.plot(plan.t, plan.u[:, 0], color="tab:blue", lw=0.8, label="v_r [m/s]")
    for s in (-1, 1):
        ax_hitch.axhline(s * math.degrees(p.max_hitch), color="tab:red", ls="--", lw=0.8)
    ax_hitch.set_ylabel("hitch [deg] / v_r [m/s]")
    ax_hitch.set_title("hitch angle against the jackknife guard, and speed")
    ax_hitch.legend(loc="upper right", fontsize=8)
    for ax in (ax_steer, ax_hitch):
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)


def _draw_run_inputs(ax_steer, runs: dict) -> None:
    for label, run in runs.items():
        ax_steer.plot(run["t"], np.degrees(run["u"][:, 1]), lw=0.9, label=f"delta_f, {label}")
    ax_steer.legend(loc="upper right", fontsize=8)


def _draw_errors(ax, runs) -> None:
    for label, run in runs.items():
        ax.plot(run["t"], run["e_ct"], lw=1.0, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("trailer cross-track error [m]")
    ax.set_title("tracking error over time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


@dataclass(frozen=True, slots=True)
class SummaryScene:
    """What summary.png shows besides the runs: the map, the search and the plan."""

    title: str
    """The figure's title."""
    world: World
    """The map's obstacles and bounds."""
    grid: OccupancyGrid
    """The binary map."""
    inflated: OccupancyGrid
    """The inflated map."""
    vehicle: VehicleParams
    """The rig the plan is drawn with."""
    plan: Plan | None
    """The plan, None to draw the failed search's tree only."""
    tree: ExploredTree
    """The explored primitives."""
    goal_xy_yaw: tuple
    """The goal pose of the trailer axle (x, y, yaw)."""
    with_runs: bool
    """Whether runs will be added (the figure then has a row for the tracking errors)."""


class SummaryFigure:
    """summary.png in two steps: the scene when the plan is known, the runs once they are driven.

    A caller that has the scene early (the summary sink, at the run's beginning) builds it while the runs are
    still being driven, and may render ahead in spare time (:meth:`prerender_step`): the panels no run is drawn
    into (the explored tree, the hitch) are rendered into the final image, and the others once as they stand,
    which fills matplotlib's text and glyph caches. Only the panels with runs are rendered at the end, and
    faster. The PNG is the same pixel for pixel as when the whole figure is rendered at the end (tested).
    """

    def __init__(self, scene: SummaryScene):
        self._scene = scene
        world = scene.world
        x0, y0, x1, y1 = world.bounds
        self._wide = wide = (x1 - x0) > 1.6 * (y1 - y0)
        # Wide maps (a kerbside lane) read better with the two map panels stacked at full width.
        map_h = 15.0 * (y1 - y0) / (x1 - x0) if wide else 6.5
        heights = ([map_h, map_h] if wide else [map_h]) + [3.6] * (2 if scene.with_runs else 1)
        total = sum(heights) + 1.0
        self._fig = fig = Figure(figsize=(15, total), dpi=DPI)
        FigureCanvasAgg(fig)
        # Fixed margins instead of constrained layout, which measured 0.6 s of the figure's 1.5 s.
        gs = fig.add_gridspec(len(heights), 2, height_ratios=heights, left=0.05, right=0.99, bottom=0.5 / total,
                              top=1.0 - 1.0 / total, hspace=0.9 / (sum(heights) / len(heights)), wspace=0.12)
        self._tree = fig.add_subplot(gs[0, :] if wide else gs[0, 0])
        self._path = fig.add_subplot(gs[1, :] if wide else gs[0, 1])
        row = 2 if wide else 1
        gx, gy, gyaw = scene.goal_xy_yaw
        for ax in (self._tree, self._path):
            _draw_map(ax, world, scene.grid, scene.inflated)
            ax.annotate("", xy=(gx + 1.2 * math.cos(gyaw), gy + 1.2 * math.sin(gyaw)), xytext=(gx, gy),
                        arrowprops=dict(arrowstyle="->", color="magenta", lw=1.5))
            ax.plot([gx], [gy], "o", color="magenta", ms=5, label="goal (trailer axle)")
        tree, plan, p = scene.tree, scene.plan, scene.vehicle
        _draw_tree(self._tree, tree)
        self._tree.set_title(f"explored trailer primitives: {len(tree.collided)} ({int(tree.collided.sum())} "
                             "rejected, red)")
        self._inputs = self._errors = None
        if plan is None:
            self._path.set_title("no plan found")
        else:
            tr = trailer_axle(plan.x, p)
            self._tree.plot(tr[:, 0], tr[:, 1], color="k", lw=1.6, label="chosen path")
            _draw_bodies(self._path, plan, p)
            if plan.search is not None:
                st = trailer_axle(plan.search.x, p)
                self._path.plot(st[:, 0], st[:, 1], color="0.5", lw=1.0, ls=":", label="trailer axle (search path)")
            self._path.plot(tr[:, 0], tr[:, 1], color="tab:green", lw=1.4, label="trailer axle (plan)")
            cusps = cusp_samples(plan.gear)
            if len(cusps):
                self._path.plot(tr[cusps, 0], tr[cusps, 1], "D", color="tab:red", ms=6, zorder=6,
                                label="change of gear (trailer axle)")
            self._path.plot(plan.x[:, 0], plan.x[:, 1], color="tab:orange", lw=1.4, label="car rear axle (plan)")
            if plan.refine is not None and plan.refine.refined:
                self._path.set_title("planned path with car (orange) and trailer (green) outlines; driven trailer "
                                     "paths dashed")
            else:  # in red, on one line (a second one ran into the panel above)
                self._path.set_title(f"plan: {plan.refinement_status}; driven trailer paths dashed", color="tab:red",
                                     fontsize="small")
            self._inputs = (fig.add_subplot(gs[row, 0]), fig.add_subplot(gs[row, 1]))
            _draw_plan_inputs(*self._inputs, plan, p)
            if scene.with_runs:
                self._errors = fig.add_subplot(gs[row + 1, :])
        self._title = fig.suptitle(scene.title, y=1.0 - 0.25 / total, va="top")
        self._map_legend(self._tree)
        if plan is None:
            self._map_legend(self._path)
            static, self._dynamic = [self._tree, self._path], []
        else:
            static, self._dynamic = [self._tree, self._inputs[1]], [a for a in (self._path, self._inputs[0],
                                                                               self._errors) if a is not None]
        # Rendering ahead, one panel a step: first the run panels as they stand (for the caches), then a clean
        # canvas with the static panels, which stay in it.
        self._ahead = collections.deque([*(functools.partial(fig.draw_artist, ax) for ax in self._dynamic),
                                         self._clear, *(functools.partial(fig.draw_artist, ax) for ax in static)])

    def prerender_step(self) -> bool:
        """Render one more panel ahead of :meth:`save`; False once there is nothing left to do ahead."""
        if self._ahead:
            self._ahead.popleft()()
        return bool(self._ahead)

    def _map_legend(self, ax) -> None:
        ax.legend(loc="upper left", fontsize=8, ncols=3 if self._wide else 1)

    def _clear(self) -> None:
        self._fig.canvas.get_renderer().clear()
        self._fig.draw_artist(self._fig.patch)

    def save(self, path: Path, runs: dict | None = None, rig: VehicleParams | None = None) -> None:
        """Add ``runs`` and write the PNG; call once.

        ``runs`` maps a label to a dict of driven ``t``, ``u[N, 2]``, ``trailer_xy[N, 2]`` and ``e_ct``, and for
        the moving obstacles' snapshots ``x[N, 4]`` and ``moving_clearance[N]``; ``rig`` is the simulated rig the
        runs are of (default the scene's vehicle).
        """
        scene, runs = self._scene, runs or {}
        if scene.plan is not None:
            for (label, run), color in zip(runs.items(), ("tab:blue", "tab:purple")):
                self._path.plot(run["trailer_xy"][:, 0], run["trailer_xy"][:, 1], lw=1.8, ls="--", color=color,
                                zorder=5, label=f"trailer driven, {label}")
            _draw_stops(self._path, runs)
            closed = runs.get("closed_loop")
            if scene.world.moving and closed is not None and "x" in closed:
                _draw_moving(self._path, scene.world, closed, "closed-loop", rig or scene.vehicle)
                self._path.set_title("planned path; moving obstacles (red) and the closed-loop rig (blue, dashed) "
                                     "at the times shown")
            _draw_run_inputs(self._inputs[0], runs)
            if self._errors is not None and runs:
                _draw_errors(self._errors, runs)
            self._map_legend(self._path)
        fig = self._fig
        if self._ahead:  # not rendered ahead (or not all of it): the whole figure now
            fig.savefig(path, dpi=DPI, pil_kwargs=PNG_OPTIONS)
            return
        for artist in (*self._dynamic, self._title):
            fig.draw_artist(artist)
        # What savefig does with the canvas once drawn (FigureCanvasAgg.print_png), so the file is the same.
        mpimg.imsave(path, np.asarray(fig.canvas.buffer_rgba()), format="png", origin="upper", dpi=DPI,
                     pil_kwargs=PNG_OPTIONS)


def _draw_stops(ax, runs: dict) -> None:
    """Each safety stop as a red cross where the trailer axle was when it began, and in the panel's corner the first
    stop's reason (or why a run ended stopped_safe), in red."""
    lines = []
    for label, run in runs.items():
        stops = run.get("stops", ())
        if not stops:
            continue
        at = np.array([run["trailer_xy"][int(np.argmin(np.abs(run["t"] - s.t)))] for s in stops])
        ax.plot(at[:, 0], at[:, 1], "X", color="red", ms=9, mec="k", mew=0.6, zorder=8,
                label=f"safety stop, {label} ({len(stops)})")
        lines.append(f"{label}: stopped safe, {run['stopped_reason']}" if run.get("stopped_reason")
                     else f"{label}: {len(stops)} safety stop{'s' if len(stops) != 1 else ''}, the first at "
                          f"{stops[0].t:.1f} s: {stops[0].reason}")
    if lines:
        ax.text(0.01, 0.01, "\n".join(textwrap.shorten(line, 170) for line in lines), transform=ax.transAxes,
                fontsize=7, color="red", va="bottom", ha="left", zorder=9,
                bbox=dict(facecolor="white", alpha=0.8, edgecolor="none"))


def run_traces(result: RunResult, rig: VehicleParams) -> dict:
    """What :meth:`SummaryFigure.save` draws of one driven run."""
    return {"t": result.t, "x": result.x, "u": result.u_applied, "trailer_xy": trailer_axle(result.x, rig),
            "e_ct": result.e_ct, "moving_clearance": result.moving_clearance, "stops": result.stops,
            "stopped_reason": result.stopped_reason}


class SummarySink:
    """summary.png as a sink: the scene is drawn when the run begins, each run is kept when it ends, and the
    figure is finished when the sinks close; not at all after an interrupted run (``metrics['interrupted']``)."""

    def __init__(self, path: Path, title: str):
        self._path, self._title = path, title
        self._figure: SummaryFigure | None = None
        self._rig: VehicleParams | None = None
        self._runs: dict[str, dict] = {}

    def begin(self, context: RunContext) -> None:
        goal = context.goal
        self._rig = context.rig
        self._figure = SummaryFigure(SummaryScene(self._title, context.world, context.grid, context.inflated,
                                                  context.vehicle, context.plan, context.explored,
                                                  (goal.x, goal.y, goal.yaw), bool(context.runs)))

    def step(self, record: StepRecord) -> None:
        pass

    def idle(self) -> bool:
        """Spare time (a sink process between messages): render ahead; whether there is more to do."""
        return self._figure is not None and self._figure.prerender_step()

    def end_run(self, result: RunResult, metrics: dict) -> None:
        if len(result.t):
            self._runs[result.run] = run_traces(result, self._rig)

    def close(self, metrics: dict) -> None:
        if self._figure is not None and not metrics.get("interrupted"):
            self._figure.save(self._path, self._runs, self._rig)
        self._figure = None
