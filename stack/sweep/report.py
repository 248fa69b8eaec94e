"""report.md: success rates, error percentiles and solve times of a sweep, computed from its table rows.

A run succeeds for a controller when a plan was found, the run reached the goal and it neither collided nor
jackknifed. Rates count every recorded run (a run that raised counts as a failure and is listed); error
percentiles are over the runs that drove; solve times are over each closed-loop run's own median, p95 and max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.sweep.execute import RUN_LABELS

ERROR_METRICS = (
    ("rms_cross_track_m", "cross-track RMS [m]", "{:.3f}"),
    ("max_cross_track_m", "cross-track max [m]", "{:.3f}"),
    ("rms_cross_track_settled_m", "settled cross-track RMS [m] (after 3 m)", "{:.3f}"),
    ("min_clearance_m", "minimum clearance [m]", "{:.3f}"),
    ("final_position_error_m", "final position error [m]", "{:.3f}"),
    ("final_yaw_error_deg", "final yaw error [deg]", "{:.2f}"),
)
GEOMETRY_ERRORS = (
    ("hitch_offset_m", "hitch offset [m]", 1.0, "{:.3f}"),
    ("trailer_wheelbase_m", "trailer wheelbase [m]", 1.0, "{:.3f}"),
    ("axle_distance_m", "axle distance L_H + L_T [m]", 1.0, "{:.3f}"),
    ("hitch_bias_deg", "hitch sensor bias [deg]", 1.0, "{:.3f}"),
)
"""The observer's final estimates whose error against the simulated rig the report spreads (|estimated - simulated|)."""
PERCENTILES = (50, 90, 99)
SOLVE_STATS = ("median", "p95", "max")
WILSON_Z = 1.959964
"""Two-sided 95 % normal quantile."""


@dataclass(frozen=True, slots=True)
class Rate:
    """k successes out of n runs."""

    k: int
    """Successes."""
    n: int
    """Runs."""

    @property
    def fraction(self) -> float:
        """k / n (NaN without runs)."""
        return self.k / self.n if self.n else float("nan")

    def wilson(self) -> tuple[float, float]:
        """95 % Wilson score interval of the success probability (sensible at 0 and n successes, unlike k/n +- ...)."""
        if not self.n:
            return float("nan"), float("nan")
        z2, p, n = WILSON_Z**2, self.fraction, self.n
        centre = (p + z2 / (2 * n)) / (1 + z2 / n)
        half = WILSON_Z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
        return max(0.0, centre - half), min(1.0, centre + half)

    def text(self) -> str:
        """'k/n (pct %, 95 % CI lo-hi %)'."""
        if not self.n:
            return "no runs"
        lo, hi = self.wilson()
        return f"{self.k}/{self.n} ({100 * self.fraction:.1f} %, 95 % CI {100 * lo:.1f}-{100 * hi:.1f} %)"


@dataclass(frozen=True, slots=True)
class Spread:
    """Percentiles of one metric over runs."""

    n: int
    """Runs with a value."""
    p50: float
    """Median."""
    p90: float
    """90th percentile."""
    p99: float
    """99th percentile."""
    max: float
    """Largest value."""


@dataclass(frozen=True, slots=True)
class Summary:
    """The numbers of report.md."""

    runs: int
    """Recorded runs."""
    planned: int
    """Runs in the sweep."""
    errors: tuple[tuple[int, str], ...]
    """(run, message) of runs that raised."""
    plan_found: Rate
    """Plans found."""
    plan_refined: Rate
    """Plans refined into a drivable trajectory (over all recorded runs)."""
    success: dict
    """Controller label -> Rate of successful runs."""
    outcomes: dict
    """Controller label -> {outcome: count} (outcome as the loop reports it, or 'no plan' / 'error')."""
    spreads: dict
    """Controller label -> metric -> Spread."""
    solve: dict
    """Closed-loop solve time statistic (median/p95/max per run) -> Spread over runs [ms]."""
    solver_failures: int
    """Failed NMPC solves over all closed-loop runs."""
    ticks: int
    """Closed-loop control ticks over all runs (the denominator of solver_failures)."""
    geometry: dict | None = None
    """Estimate -> Spread of the observer's final |estimated - simulated| over the closed-loop runs that had one (None
    without any)."""
    rigs: dict | None = None
    """With ``vehicle.preset`` among the sweep's axes: preset -> :class:`RigSummary` of its runs (None without)."""


RIG_AXIS = "vehicle.preset"
"""The axis the report groups its results by, when the sweep varies it."""


@dataclass(frozen=True, slots=True)
class RigSummary:
    """One rig's share of a sweep that varies ``vehicle.preset``."""

    plan_found: Rate
    """Plans found."""
    plan_refined: Rate
    """Plans refined."""
    success: Rate
    """Closed-loop successes."""
    outcomes: dict
    """Closed-loop outcome -> count."""
    final_position: Spread | None
    """The closed loop's final position error [m]."""
    min_clearance: Spread | None
    """The closed loop's minimum clearance [m]."""
    least_clearance: float | None
    """The least of them [m]."""


def spread(values) -> Spread | None:
    """Percentiles of the finite values (None when there are none)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return None
    p = np.percentile(v, PERCENTILES)
    return Spread(len(v), float(p[0]), float(p[1]), float(p[2]), float(v.max()))


def outcome(row: dict, label: str) -> str:
    """What became of one controller's run: 'success', 'no plan', 'error', 'collision', 'jackknife',
    'controller failure' (the tracker gave up), 'stopped safe' (the safety layer stopped it before contact and no
    plan went on from there; never a success, never a collision) or 'missed goal'."""
    if row.get("status") != "ok":
        return "error"
    if not row.get("plan.found"):
        return "no plan"
    if row.get(f"{label}.success"):
        return "success"
    if row.get(f"{label}.collision"):
        return "collision"
    if row.get(f"{label}.jackknife"):
        return "jackknife"
    if row.get(f"{label}.outcome") == "controller_failure":
        return "controller failure"
    if row.get(f"{label}.outcome") == "stopped_safe":
        return "stopped safe"
    return "missed goal"


def summarise(rows: list[dict], planned: int) -> Summary:
    """The report's numbers from table rows."""
    n = len(rows)
    ok = [r for r in rows if r.get("status") == "ok"]
    errors = tuple((r["run"], r.get("error") or r.get("status")) for r in rows if r.get("status") != "ok")
    success, outcomes, spreads = {}, {}, {}
    for label in RUN_LABELS:
        success[label] = Rate(sum(bool(r.get(f"{label}.success")) for r in ok), n)
        counts: dict[str, int] = {}
        for r in rows:
            o = outcome(r, label)
            counts[o] = counts.get(o, 0) + 1
        outcomes[label] = dict(sorted(counts.items(), key=lambda kv: -kv[1]))
        spreads[label] = {m: spread(r.get(f"{label}.{m}") for r in ok) for m, _, _ in ERROR_METRICS}
    solve = {s: spread(r.get(f"closed_loop.solve_time_ms.{s}") for r in ok if r.get("closed_loop.ticks"))
             for s in SOLVE_STATS}
    failures = sum(int(r.get("closed_loop.solver_failures") or 0) for r in ok)
    ticks = sum(int(r.get("closed_loop.ticks") or 0) for r in ok)
    geometry = {key: spread(abs(r[f"geometry.estimated.{key}"] - r[f"geometry.simulated.{key}"]) for r in ok
                            if r.get(f"geometry.estimated.{key}") is not None
                            and r.get(f"geometry.simulated.{key}") is not None)
                for key, _, _, _ in GEOMETRY_ERRORS}
    return Summary(n, planned, errors, Rate(sum(bool(r.get("plan.found")) for r in ok), n),
                   Rate(sum(bool(r.get("plan.refined")) for r in ok), n), success, outcomes, spreads, solve, failures,
                   ticks, geometry if any(v is not None for v in geometry.values()) else None, _by_rig(rows))


def _by_rig(rows: list[dict]) -> dict | None:
    """Each preset's :class:`RigSummary` (in the order they first appear), or None when no row names one."""
    names = list(dict.fromkeys(r[RIG_AXIS] for r in rows if r.get(RIG_AXIS) is not None))
    if not names:
        return None
    out = {}
    for name in names:
        mine = [r for r in rows if r.get(RIG_AXIS) == name]
        ok = [r for r in mine if r.get("status") == "ok"]
        counts: dict[str, int] = {}
        for r in mine:
            o = outcome(r, "closed_loop")
            counts[o] = counts.get(o, 0) + 1
        out[name] = RigSummary(Rate(sum(bool(r.get("plan.found")) for r in ok), len(mine)),
                               Rate(sum(bool(r.get("plan.refined")) for r in ok), len(mine)),
                               Rate(sum(bool(r.get("closed_loop.success")) for r in ok), len(mine)),
                               dict(sorted(counts.items(), key=lambda kv: -kv[1])),
                               spread(r.get("closed_loop.final_position_error_m") for r in ok),
                               spread(r.get("closed_loop.min_clearance_m") for r in ok),
                               min((float(r["closed_loop.min_clearance_m"]) for r in ok
                                    if r.get("closed_loop.min_clearance_m") is not None), default=None))
    return out


def _spread_cells(s: Spread | None, fmt: str) -> list[str]:
    if s is None:
        return ["-"] * 5
    return [str(s.n)] + [fmt.format(v) for v in (s.p50, s.p90, s.p99, s.max)]


def markdown(s: Summary, meta: dict, plots: dict[str, str]) -> str:
    """report.md. ``meta``: title lines (name, files, when, executor); ``plots``: caption -> relative file name."""
    lines = [f"# Sweep {meta['name']}", ""]
    for k in ("sweep", "scenario", "axes", "when", "executor", "wall"):
        if k in meta:
            lines.append(f"- {k}: {meta[k]}")
    complete = "" if s.runs == s.planned else f" (**incomplete**: {s.planned - s.runs} not recorded yet; --resume)"
    lines += [f"- runs recorded: {s.runs} of {s.planned}{complete}", "",
              "## Success", "",
              "A controller's run succeeds when a plan was found, it reached the goal region and it neither collided "
              "nor jackknifed; rates are over all recorded runs, with a 95 % Wilson interval.", "",
              "| | rate |", "|---|---|", f"| plan found | {s.plan_found.text()} |",
              f"| plan refined (drivable) | {s.plan_refined.text()} |"]
    for label in RUN_LABELS:
        lines.append(f"| {label.replace('_', ' ')} success | {s.success[label].text()} |")
    lines += ["", "| outcome | " + " | ".join(lab.replace("_", " ") for lab in RUN_LABELS) + " |", "|---|---|---|"]
    names = list(dict.fromkeys(o for lab in RUN_LABELS for o in s.outcomes[lab]))
    for o in names:
        lines.append(f"| {o} | " + " | ".join(str(s.outcomes[lab].get(o, 0)) for lab in RUN_LABELS) + " |")
    lines += ["", "A refined plan is a trajectory the simulated rig drives exactly when nothing disturbs it (the "
                  "replay then ends where the plan does), so where it was refined, what separates the open-loop "
                  "replay from the closed loop above is the disturbances alone."]
    lines += ["", "## Tracking errors", "",
              "Percentiles over the runs that drove (a jackknifed open-loop run stops early, with its errors so far).",
              "", "| controller | metric | runs | p50 | p90 | p99 | max |", "|---|---|---|---|---|---|---|"]
    for label in RUN_LABELS:
        for m, title, fmt in ERROR_METRICS:
            lines.append(f"| {label.replace('_', ' ')} | {title} | " + " | ".join(_spread_cells(s.spreads[label][m], fmt))
                         + " |")
    lines += ["", "## NMPC solve times", "",
              "Each closed-loop run reports the median, 95th percentile and maximum of its per-tick solve times; the "
              "table gives their spread over runs [ms]. Wall times: they depend on the machine and its load.", "",
              "| per-run statistic | runs | p50 | p90 | p99 | max |", "|---|---|---|---|---|---|"]
    for st in SOLVE_STATS:
        lines.append(f"| {st} | " + " | ".join(_spread_cells(s.solve[st], "{:.1f}")) + " |")
    rate = f" ({100 * s.solver_failures / s.ticks:.2f} % of {s.ticks} ticks)" if s.ticks else ""
    lines += ["", f"Failed solves (the previous solution shifted and applied instead): {s.solver_failures}{rate}.", ""]
    if s.rigs:
        lines += ["## By rig", "",
                  "The sweep varies `vehicle.preset`: each rig's runs apart (rates over its recorded runs; the closed "
                  "loop's final position error and minimum clearance, median and least or largest).", "",
                  "| rig | plan found | refined | closed loop success | outcomes | final error p50 / max [m] | "
                  "min clearance p50 / least [m] |", "|---|---|---|---|---|---|---|"]
        for name, g in s.rigs.items():
            final = f"{g.final_position.p50:.3f} / {g.final_position.max:.3f}" if g.final_position else "-"
            clear = f"{g.min_clearance.p50:.3f} / {g.least_clearance:.3f}" if g.min_clearance else "-"
            outcomes = ", ".join(f"{o} {c}" for o, c in g.outcomes.items())
            lines.append(f"| `{name}` | {g.plan_found.text()} | {g.plan_refined.text()} | {g.success.text()} | "
                         f"{outcomes} | {final} | {clear} |")
        lines.append("")
    if s.geometry:
        lines += ["## Estimated geometry", "",
                  "The observer's estimate at the end of each closed-loop run against the simulated rig, "
                  "|estimated - simulated|.", "", "| estimate | runs | p50 | p90 | p99 | max |", "|---|---|---|---|---|---|"]
        for key, title, _, fmt in GEOMETRY_ERRORS:
            lines.append(f"| {title} | " + " | ".join(_spread_cells(s.geometry[key], fmt)) + " |")
        lines.append("")
    if plots:
        lines += ["## Plots", ""]
        for caption, file in plots.items():
            lines += [f"![{caption}]({file})", ""]
    if s.errors:
        lines += ["## Runs that raised", "", "| run | error |", "|---|---|"]
        lines += [f"| {i} | {str(msg).replace('|', '/')} |" for i, msg in s.errors[:50]]
        if len(s.errors) > 50:
            lines.append(f"| ... | {len(s.errors) - 50} more in results.csv |")
        lines.append("")
    return "\n".join(lines)
