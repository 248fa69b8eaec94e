"""The sweep's PNGs: start-pose success maps, error distributions and solve-time distributions.

They only read table rows (and the base scenario for the layout). ``matplotlib.figure.Figure`` is used directly,
without pyplot, so no global figure state is touched.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from stack.core.footprint import car_polygon, trailer_polygon
from stack.core.kinematics import state_from_trailer
from stack.scenario import Scenario
from stack.sweep.execute import RUN_LABELS
from stack.sweep.report import ERROR_METRICS, SOLVE_STATS, outcome

COLOURS = {"success": "#1a9850", "missed goal": "#fdae61", "collision": "#d73027", "jackknife": "#7b3294",
           "controller failure": "#2c7bb6", "stopped safe": "#80cdc1", "no plan": "#4d4d4d", "error": "#000000"}
"""One colour per :func:`stack.sweep.report.outcome`."""
RUN_COLOURS = {"open_loop": "tab:orange", "closed_loop": "tab:blue"}
SUCCESS_CMAP = LinearSegmentedColormap.from_list("success", ["#d73027", "#fdae61", "#1a9850"])
ARROW_M = 0.9
"""Length of the heading arrow drawn at each start [m]."""
MAX_LABELS = 30
"""Start poses up to which each gets its 'k/n' label (more would overlap)."""


def _title(label: str) -> str:
    return label.replace("_", " ")


def _layout(ax, sc: Scenario) -> None:
    """Obstacles, map edge and the goal's trailer footprint."""
    x0, y0, x1, y1 = sc.map.bounds
    ax.add_patch(_rect(x0, y0, x1, y1))
    for p in sc.map.polygons():  # an image map's blocked pixels too
        ax.fill(p[:, 0], p[:, 1], facecolor="#bdbdbd", edgecolor="#636363", lw=0.8, zorder=1)
    g = sc.goal
    goal = trailer_polygon(state_from_trailer(g.x, g.y, g.yaw, 0.0, sc.vehicle), sc.vehicle)
    closed = np.vstack((goal, goal[:1]))
    ax.plot(closed[:, 0], closed[:, 1], color="#1a9850", lw=1.2, ls="--", zorder=2)
    ax.annotate("goal", (g.x, g.y), ha="center", va="center", fontsize=7, color="#1a9850", zorder=2)
    s = sc.start
    rig = state_from_trailer(s.x, s.y, s.yaw, s.hitch, sc.vehicle)
    for poly in (car_polygon(rig, sc.vehicle), trailer_polygon(rig, sc.vehicle)):
        c = np.vstack((poly, poly[:1]))
        ax.plot(c[:, 0], c[:, 1], color="#9e9e9e", lw=0.7, ls=":", zorder=2)
    ax.set_xlim(x0 - 0.5, x1 + 0.5)
    ax.set_ylim(y0 - 0.5, y1 + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _rect(x0, y0, x1, y1):
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="none", edgecolor="k", lw=1.0, zorder=1)


def _starts(rows: list[dict]) -> dict[tuple, list[dict]]:
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["start.x"], r["start.y"], r["start.yaw_deg"]), []).append(r)
    return groups


def _spread_out(poses: list[tuple]) -> np.ndarray:
    """Where to draw each pose ``[n, 2]``: poses sharing a position (several headings there) side by side.

    A few degrees of heading apart, their arrows would lie on top of each other and hide all but the last
    colour, so they are fanned out across the map's y direction, in heading order, around the true position
    (spanning at most a third of the spacing between neighbouring positions).
    """
    xy = np.array([p[:2] for p in poses], dtype=float).reshape(-1, 2)
    at: dict[tuple, list[int]] = {}
    for i, p in enumerate(poses):
        at.setdefault(p[:2], []).append(i)
    positions = np.array(list(at), dtype=float).reshape(-1, 2)
    if len(positions) > 1:
        d = np.hypot(*(positions[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))
        spacing = float(np.min(d[d > 0]))
    else:
        spacing = 1.0
    out = xy.copy()
    for idx in at.values():
        if len(idx) > 1:
            idx = sorted(idx, key=lambda i: poses[i][2])
            # The fan spans a third of the spacing at most, so neighbouring positions stay visibly apart.
            step = min(0.6, spacing / 3.0) / (len(idx) - 1)
            for j, i in enumerate(idx):
                out[i, 1] += (j - (len(idx) - 1) / 2) * step
    return out


def success_map(path: Path, rows: list[dict], sc: Scenario, title: str) -> None:
    """One panel per controller: the layout, and at each start pose an arrow (trailer axle, trailer heading).

    With one run per start the arrow's colour is that run's outcome; when starts repeat (seeds at each start) it
    is the share of successful runs there, with the count written beside it.
    """
    groups = _starts(rows)
    repeated = any(len(g) > 1 for g in groups.values())
    x0, y0, x1, y1 = sc.map.bounds
    # Size the figure from the map's aspect ratio so each panel fills its width (layouts are long and flat).
    width = 11.0
    panel_h = (width - 2.2) * (y1 - y0 + 1) / (x1 - x0 + 1) + 1.0
    fig = Figure(figsize=(width, 2 * panel_h + 0.6), layout="constrained")
    axes = fig.subplots(2, 1)
    label_counts = len(groups) <= MAX_LABELS
    for ax, label in zip(axes, RUN_LABELS):
        _layout(ax, sc)
        drawn = _spread_out(list(groups))
        xs, ys = drawn[:, 0], drawn[:, 1]
        yaw = np.radians([k[2] for k in groups])
        u, v = ARROW_M * np.cos(yaw), ARROW_M * np.sin(yaw)
        if repeated:
            frac = np.array([np.mean([outcome(r, label) == "success" for r in g]) for g in groups.values()])
            colours = SUCCESS_CMAP(frac)
            for x, y, g in zip(xs, ys, groups.values()):
                if label_counts:
                    ok = sum(outcome(r, label) == "success" for r in g)
                    ax.annotate(f"{ok}/{len(g)}", (x, y), xytext=(0, -11), textcoords="offset points", fontsize=7,
                                ha="center", zorder=4)
            ok_all = sum(outcome(r, label) == "success" for r in rows)
            ax.set_title(f"{_title(label)}: {ok_all}/{len(rows)} runs succeed "
                         f"({len(groups)} start poses, colour = share succeeding)", fontsize=10)
        else:
            cats = [outcome(g[0], label) for g in groups.values()]
            colours = [COLOURS[c] for c in cats]
            counts = {c: cats.count(c) for c in COLOURS if c in cats}
            handles = [Line2D([], [], marker="o", ls="", color=COLOURS[c], label=f"{c} ({n})") for c, n in counts.items()]
            ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.9, ncols=len(handles))
            ax.set_title(f"{_title(label)}: {counts.get('success', 0)}/{len(cats)} start poses succeed", fontsize=10)
        ax.quiver(xs, ys, u, v, color=colours, angles="xy", scale_units="xy", scale=1.0, width=0.0025,
                  headwidth=3.5, headlength=3.5, headaxislength=3, zorder=3)
        ax.scatter(xs, ys, c=colours, s=12, edgecolors="k", linewidths=0.3, zorder=3)
    if repeated:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        fig.colorbar(ScalarMappable(Normalize(0, 1), SUCCESS_CMAP), ax=list(axes), shrink=0.6,
                     label="share of runs succeeding")
    fanned = "; headings at one position drawn side by side" if len({k[:2] for k in groups}) < len(groups) else ""
    fig.suptitle(f"{title}: outcome by start pose\n(dot: trailer axle, arrow: trailer heading{fanned}; "
                 f"dotted: the rig at run 0's start)", fontsize=10)
    fig.savefig(path, dpi=110)


def _log_x(ax) -> None:
    """Log x axis in plain numbers (0.01, 0.02, 0.05, ... over a few decades; matplotlib's 2x10^-1 labels collide).

    Call it after plotting, so the data's range is known.
    """
    ax.set_xscale("log")
    lo, hi = ax.get_xlim()
    decades = np.log10(hi / lo) if lo > 0 else 10.0
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0) if decades <= 3.2 else (1.0,)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _cdf(ax, values: np.ndarray, **kw) -> None:
    v = np.sort(values)
    ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", **kw)


def _finite(rows: list[dict], column: str) -> np.ndarray:
    v = [r.get(column) for r in rows if r.get("status") == "ok"]
    return np.array([x for x in v if x is not None and math.isfinite(x)], dtype=float)


def error_distributions(path: Path, rows: list[dict], sc: Scenario, title: str) -> None:
    """Empirical CDFs of the tracking errors, both controllers per panel, log scale (open loop errs by metres)."""
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    tol = {"final_position_error_m": sc.goal.tolerance.position,
           "final_yaw_error_deg": math.degrees(sc.goal.tolerance.yaw)}
    for ax, (metric, name, _) in zip(axes, ERROR_METRICS):
        for label in RUN_LABELS:
            v = _finite(rows, f"{label}.{metric}")
            if len(v):
                # Exact zeros cannot sit on a log axis; a floor far below any meaningful error keeps them visible.
                _cdf(ax, np.maximum(v, 1e-4), color=RUN_COLOURS[label], label=f"{_title(label)} (n={len(v)})")
        if metric in tol:
            ax.axvline(tol[metric], color="#1a9850", ls="--", lw=1, label="goal tolerance")
        _log_x(ax)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(name)
        ax.set_ylabel("share of runs <= x")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"{title}: tracking error distributions", fontsize=11)
    fig.savefig(path, dpi=110)


def solve_times(path: Path, rows: list[dict], period_ms: float, title: str) -> None:
    """Closed-loop solve times: histograms and CDFs of each run's median, p95 and max, against the control period."""
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax_h, ax_c = fig.subplots(1, 2)
    data = {s: _finite([r for r in rows if r.get("closed_loop.ticks")], f"closed_loop.solve_time_ms.{s}")
            for s in SOLVE_STATS}
    allv = np.concatenate([v for v in data.values() if len(v)]) if any(len(v) for v in data.values()) else np.zeros(0)
    if len(allv):
        lo, hi = max(allv.min(), 1e-2), max(allv.max(), period_ms)
        bins = np.geomspace(lo * 0.9, hi * 1.1, 30)
        for (s, v), c in zip(data.items(), ("tab:blue", "tab:orange", "tab:red")):
            if len(v):
                ax_h.hist(v, bins=bins, histtype="step", lw=1.5, color=c, label=f"per-run {s}")
                _cdf(ax_c, v, color=c, label=f"per-run {s}")
    for ax in (ax_h, ax_c):
        ax.axvline(period_ms, color="k", ls="--", lw=1, label=f"control period {period_ms:.0f} ms")
        _log_x(ax)
        ax.set_xlabel("NMPC solve time [ms]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    ax_h.set_ylabel("runs")
    ax_c.set_ylabel("share of runs <= x")
    ax_c.set_ylim(0, 1.02)
    fig.suptitle(f"{title}: closed-loop solve times over {len(data['median'])} runs (wall time, load-dependent)",
                 fontsize=11)
    fig.savefig(path, dpi=110)
