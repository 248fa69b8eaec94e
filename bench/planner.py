"""Planner benchmark: every scenario in scenarios/, a grid of start poses each, three planners side by side.

- ``paper``: the paper's planner, as the paper describes it (reverse only, its own primitives and budget);
- ``reverse``: the default Hybrid A* in reverse gear only (``allow_forward: false``);
- ``forward``: the default Hybrid A* with both gears (``allow_forward: true``).

The default planner's time is split into the search and the trajectory refinement after it (the paper's
planner is not refined); plan quality (length, clearance, hitch, steer rate, goal error) is of the plan
the rig drives, the refined one where refinement succeeded.

    python bench/planner.py [--scenarios DIR] [--paper-budget S] [--out bench/results]

Writes bench/results/planner.json and planner.md with the command that ran, the commit and the load
average before and after. Times are wall-clock on this machine, sequential (one plan at a time), so the two
algorithms see the same load; medians are reported because machines are noisy. Expansions, lengths and
goal errors do not depend on the load unless a time budget cuts a search short.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack.core.map_context import MapContext
from stack.core.plan import PlanningFailed
from stack.metrics import plan_metrics
from stack.planning import PlannerCache, clearance_cap, plan
from stack.scenario import ScenarioError, load, parse

# Start grids: four aisle positions times three lateral offsets with headings, per shipped scenario.
GRIDS = {
    "perpendicular": [(x, y, yaw) for x in (8.0, 11.0, 14.0, 17.0) for y, yaw in ((3.5, 0.0), (5.0, 5.0), (6.5, -5.0))],
    "parallel": [(x, y, yaw) for x in (12.0, 15.0, 18.0, 21.0) for y, yaw in ((4.2, 0.0), (5.0, 5.0), (5.8, -5.0))],
    "bay_narrow_lane": [(x, y, yaw) for x in (8.0, 11.0, 14.0, 17.0)
                        for y, yaw in ((1.5, 0.0), (3.0, 5.0), (4.5, -5.0))],
    # Facing away from the bay, past it: reverse gear alone cannot get there.
    "three_point": [(x, y, 180.0) for x in (6.0, 10.0, 14.0, 18.0) for y in (3.0, 4.5, 6.0)],
}

VARIANTS = (("paper", "paper", None), ("reverse", "hybrid_astar", False), ("forward", "hybrid_astar", True))
"""(label, algorithm, allow_forward: None keeps the paper planner's own)."""

PAPER_ON_PARALLEL = (
    "The paper's planner on `parallel` is its honest result: it has no clearance-aware cost, no goal connection "
    "beyond its own and a fixed set of three primitives, and the kerbside gap needs a long S-curve of the trailer "
    "that its primitive set reaches only by chance within its {budget:.0f} s wall-time budget (so the count "
    "depends on the machine's speed as well as on the start). The default planner finds every start. On "
    "`three_point` (facing away from the bay) reverse gear alone finds only long loops round the aisle, after "
    "thousands of expansions, and the refinement keeps those whose replay by the plant stays within 2 cm of its "
    "solution (reversing a trailer is unstable, so over a long reverse drive the two integrations part); both "
    "gears pull forward and reverse in.")


NARROW_BAY_WIDTHS = (3.0, 2.6, 2.4)
"""Bay widths [m] for the 2.0 m trailer: the shipped perpendicular bay with both neighbours moved inwards."""


def narrowed_perpendicular(path: Path, width: float):
    """``perpendicular.yaml`` with its two neighbouring cars moved to leave a bay ``width`` wide (as
    tests/planning/test_hybrid_astar.py builds it)."""
    import yaml

    data = yaml.safe_load(path.read_text())
    left, right = data["map"]["obstacles"][0]["box"], data["map"]["obstacles"][1]["box"]
    half_car = 0.5 * right[3]  # the boxes are turned 90 deg, so their 'width' runs along x
    left[0], right[0] = -(0.5 * width + half_car), 0.5 * width + half_car
    return parse(data, f"<perpendicular, {width} m bay>", f"bay_{width:.1f}m")


def bench_narrow(path: Path, budget: float, cache: PlannerCache) -> list[dict]:
    """The shipped start into ever narrower bays, reverse gear only (the search alone; each map is new, so the
    2-D cost-to-go is built inside the timed search)."""
    rows = []
    for width in NARROW_BAY_WIDTHS:
        sc = narrowed_perpendicular(path, width)
        world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
        cfg = dataclasses.replace(sc.planner, time_budget=budget, refine=dataclasses.replace(sc.planner.refine,
                                                                                            enabled=False))
        row = {"width_m": width}
        try:
            pl = plan(world, sc.vehicle, sc.start, sc.goal, cfg, cache=cache)
            row.update(found=True, planning_time_s=pl.stats.planning_time_s, expansions=pl.stats.expansions)
        except PlanningFailed as e:
            row.update(found=False, reason=e.reason, planning_time_s=e.stats.planning_time_s,
                       expansions=e.stats.expansions)
        print(f"  narrow bay {width:.1f} m: {'ok' if row['found'] else row['reason']} {row['planning_time_s']:.2f} s",
              file=sys.stderr)
        rows.append(row)
    return rows


def bay_variants(path: Path) -> list[tuple[str, object, list]]:
    """``bay_narrow_lane.yaml`` varied within its class (a 3.5 m bay off a lane about 11 m wide), each with its
    12-start grid: mirrored (the lane runs the other way), and with the lane 1 m narrower."""
    import copy

    import yaml

    base = yaml.safe_load(path.read_text())
    grid = GRIDS["bay_narrow_lane"]
    mirrored = copy.deepcopy(base)
    x0, y0, x1, y1 = mirrored["map"]["bounds"]
    mirrored["map"]["bounds"] = [-x1, y0, -x0, y1]
    for o in mirrored["map"]["obstacles"]:
        o["box"][0] = -o["box"][0]
    mirrored["start"].update(x=-mirrored["start"]["x"], yaw_deg=180.0 - mirrored["start"]["yaw_deg"])
    narrow_lane = copy.deepcopy(base)
    kerb = narrow_lane["map"]["obstacles"][5]["box"]  # the far side of the lane
    kerb[1] -= 1.0
    return [("mirrored", parse(mirrored, "<bay_narrow_lane, mirrored>", "bay_mirrored"),
             [(-x, y, 180.0 - yaw) for x, y, yaw in grid]),
            ("lane 10 m", parse(narrow_lane, "<bay_narrow_lane, 10 m lane>", "bay_lane_10m"), grid)]


def bench_bay_variants(path: Path, budget: float, cache: PlannerCache, repeats: int) -> list[dict]:
    """The default planner in reverse gear, the search alone, over :func:`bay_variants`: median and max."""
    rows = []
    for label, sc, grid in bay_variants(path):
        world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
        cfg = dataclasses.replace(sc.planner, time_budget=budget,
                                  refine=dataclasses.replace(sc.planner.refine, enabled=False))
        times, expansions, found = [], [], 0
        for x, y, yaw in grid:
            start = dataclasses.replace(sc.start, x=x, y=y, yaw=math.radians(yaw), hitch=0.0)
            runs = []
            for _ in range(repeats):
                try:
                    pl = plan(world, sc.vehicle, start, sc.goal, cfg, cache=cache)
                    runs.append(pl.stats.planning_time_s)
                except PlanningFailed as e:
                    runs.append(e.stats.planning_time_s)
                    pl = None
            found += pl is not None
            times.append(float(np.median(runs)))
            expansions.append(pl.stats.expansions if pl is not None else None)
        rows.append({"variant": label, "found": f"{found}/{len(grid)}", "time_median_s": float(np.median(times)),
                     "time_max_s": float(max(times)), "expansions_max": max(e or 0 for e in expansions)})
        print(f"  bay variant {label}: {rows[-1]}", file=sys.stderr)
    return rows


def default_grid(sc) -> list[tuple[float, float, float]]:
    """Around the scenario's own start for scenarios without a grid of their own."""
    s = sc.start
    return [(s.x + dx, s.y + dy, math.degrees(s.yaw) + dyaw)
            for dx in (-2.0, 0.0, 2.0, 4.0) for dy, dyaw in ((0.0, 0.0), (0.5, 5.0), (-0.5, -5.0))]


def search_time(world: MapContext, sc, start, cfg, cache: PlannerCache, first: float, repeats: int) -> tuple[float, list]:
    """The median search time of ``repeats`` searches from ``start``, ``first`` the one already taken (the others
    without refinement, which does not change the search): one search per start put the machine's moments into
    the table's maximum."""
    times = [first]
    search_only = dataclasses.replace(cfg, refine=dataclasses.replace(cfg.refine, enabled=False))
    for _ in range(repeats - 1):
        try:
            times.append(plan(world, sc.vehicle, start, sc.goal, search_only, cache=cache).stats.planning_time_s)
        except PlanningFailed as e:
            times.append(e.stats.planning_time_s)
    return float(np.median(times)), [round(t, 4) for t in times]


def bench_one(sc, world: MapContext, label: str, algorithm: str, allow_forward: bool | None, budget: float,
              cache: PlannerCache, repeats: int = 1) -> list[dict]:
    cfg = dataclasses.replace(sc.planner, algorithm=algorithm, time_budget=budget)
    if allow_forward is not None:
        cfg = dataclasses.replace(cfg, allow_forward=allow_forward)
    rows = []
    for x, y, yaw in GRIDS.get(sc.name) or default_grid(sc):
        start = dataclasses.replace(sc.start, x=x, y=y, yaw=math.radians(yaw), hitch=0.0)
        row = {"scenario": sc.name, "algorithm": label, "start": [x, y, yaw]}
        try:
            pl = plan(world, sc.vehicle, start, sc.goal, cfg, cache=cache)
            m = plan_metrics(pl, sc.goal, sc.vehicle, world.checker)
            row.update(found=True, **{k: m[k] for k in ("planning_time_s", "expansions", "length_m", "gear_changes",
                                                        "max_abs_hitch_deg", "min_clearance_m", "max_steer_rate_deg_s",
                                                        "goal_position_error_m", "goal_yaw_error_deg", "refined")})
            # The solve alone: building (compiling, once per machine) a solver for a new shape is reported apart.
            row["refine_build_s"] = m.get("refine_build_s", 0.0)
            row["refine_time_s"] = m.get("refine_time_s", 0.0) - row["refine_build_s"]
            row["refine_reason"] = m.get("refine_reason")
            row["hitch_violation"] = m["max_abs_hitch_deg"] > math.degrees(sc.vehicle.max_hitch) + 1e-9
            row["collision"] = m["min_clearance_m"] < 0.0
        except PlanningFailed as e:
            row.update(found=False, reason=e.reason, planning_time_s=e.stats.planning_time_s,
                       expansions=e.stats.expansions)
        if repeats > 1:
            row["planning_time_s"], row["planning_time_runs_s"] = search_time(world, sc, start, cfg, cache,
                                                                             row["planning_time_s"], repeats)
        rows.append(row)
        print(f"  {label:8s} {sc.name:16s} start {x:6.1f} {y:5.1f} {yaw:5.1f}: "
              f"{'ok' if row['found'] else row['reason']:>10s} {row['planning_time_s']:6.2f} s", file=sys.stderr)
    return rows


def summarise(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["found"]]
    times = np.array([r["planning_time_s"] for r in rows])

    def med(key):
        return float(np.median([r[key] for r in ok])) if ok else float("nan")

    def mx(key):
        return float(np.max([r[key] for r in ok])) if ok else float("nan")

    refine = np.array([r.get("refine_time_s", 0.0) for r in ok]) if ok else np.zeros(1)
    return {
        "success": f"{len(ok)}/{len(rows)}",
        "refined": f"{sum(bool(r.get('refined')) for r in ok)}/{len(ok)}",
        "time_median_s": float(np.median(times)), "time_max_s": float(np.max(times)),
        "refine_median_s": float(np.median(refine)), "refine_max_s": float(np.max(refine)),
        "refine_build_total_s": float(sum(r.get("refine_build_s", 0.0) for r in ok)),
        "max_steer_rate_deg_s": mx("max_steer_rate_deg_s"),
        "time_median_found_s": float(np.median([r["planning_time_s"] for r in ok])) if ok else float("nan"),
        "expansions_median": float(np.median([r["expansions"] for r in rows])),
        "length_median_m": med("length_m"), "gear_changes_max": mx("gear_changes"),
        "max_abs_hitch_deg": mx("max_abs_hitch_deg"),
        "min_clearance_m": float(np.min([r["min_clearance_m"] for r in ok])) if ok else float("nan"),
        "final_position_error_max_m": mx("goal_position_error_m"), "final_yaw_error_max_deg": mx("goal_yaw_error_deg"),
        "collisions": sum(r.get("collision", False) for r in ok),
        "hitch_violations": sum(r.get("hitch_violation", False) for r in ok),
    }


def markdown(summary: dict, meta: dict, narrow: list[dict] | None = None, variants: list[dict] | None = None) -> str:
    cols = [("success", "{}"), ("time_median_s", "{:.3f}"), ("time_max_s", "{:.3f}"), ("refined", "{}"),
            ("refine_median_s", "{:.3f}"), ("refine_max_s", "{:.3f}"), ("refine_build_total_s", "{:.1f}"), ("max_steer_rate_deg_s", "{:.1f}"),
            ("expansions_median", "{:.0f}"),
            ("length_median_m", "{:.1f}"), ("gear_changes_max", "{:.0f}"), ("max_abs_hitch_deg", "{:.1f}"),
            ("min_clearance_m", "{:.3f}"), ("final_position_error_max_m", "{:.3f}"),
            ("final_yaw_error_max_deg", "{:.2f}"), ("collisions", "{}"), ("hitch_violations", "{}")]
    head = "| scenario | planner | " + " | ".join(c for c, _ in cols) + " |"
    lines = ["# Planner benchmark", "", f"{meta['when']}, {meta['machine']}, commit {meta['commit']}, load average "
             f"{meta['load_before']} before and {meta['load_after']} after (1, 5, 15 min).", "",
             f"Command: `{meta['command']}`", "",
             f"Before the table, one untimed search per variant from the first scenario's own start loaded the "
             f"compiled code that every search of a process reuses (numba's loops from their on-disk cache, the "
             f"CasADi kernels from the user's): {meta.get('warm_up_s', float('nan')):.2f} s, paid once by a "
             f"process such as `stack-run`.", "",
             f"Search times over all 12 starts, each the median of {meta.get('repeats', 1)} searches from that start for "
             "the default planner (one for the paper's) (failures count with the time they took); refinement times "
             "separately, "
             "over the plans found and without building their solvers (`refine_build_total_s`: building, or compiling "
             "once per machine, the solver of each new problem shape; 0 when the compiled cache already has them); "
             "clearance is the exact footprint clearance of both bodies over the whole plan, "
             "the steer rate the fastest the plan asks of the actuator (limit "
             f"{meta['max_steer_rate_deg_s']:.0f} deg/s); errors are of the trailer axle to the goal. Planners: "
             "`paper` the paper's, `reverse` the default in reverse gear only, `forward` the default with both gears "
             "(`planner.allow_forward`).", "", PAPER_ON_PARALLEL.format(budget=meta["paper_budget_s"]),
             "", head, "|" + "---|" * (len(cols) + 2)]
    for key, s in summary.items():
        scen, alg = key.split("/")
        lines.append(f"| {scen} | {alg} | " + " | ".join(fmt.format(s[c]) for c, fmt in cols) + " |")
    if narrow:
        lines += ["", "Narrow bays: `perpendicular` from its shipped start, both neighbours moved inwards to leave the "
                  "width given for the 2.0 m trailer; the default planner in reverse gear, the search alone.", "",
                  "| bay width [m] | found | search time [s] | expansions |", "|---|---|---|---|"]
        lines += [f"| {r['width_m']:.1f} | {'yes' if r['found'] else r['reason']} | {r['planning_time_s']:.3f} | "
                  f"{r['expansions']} |" for r in narrow]
    if variants:
        lines += ["", "The 3.5 m bay's class beyond the shipped file: `bay_narrow_lane` mirrored (the lane runs the "
                  "other way, the starts mirrored) and with its lane 1 m narrower; the default planner in reverse "
                  "gear, the search alone, each start the median of its searches.", "",
                  "| variant | found | time_median_s | time_max_s | expansions_max |", "|---|---|---|---|---|"]
        lines += [f"| {r['variant']} | {r['found']} | {r['time_median_s']:.3f} | {r['time_max_s']:.3f} | "
                  f"{r['expansions_max']} |" for r in variants]
    return "\n".join(lines) + "\n"


def warm_up(paths: list[Path], cache: PlannerCache) -> float:
    """Plan each shipped scenario's own start once with each variant, untimed in the table: the first searches of
    a process load the compiled code (numba's loops from their on-disk cache, the CasADi kernels from the
    user's), which every later search in the process reuses. Returns how long that took [s]."""
    t0 = time.perf_counter()
    for path in paths:
        sc = load(path)
        world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
        for _, algorithm, allow_forward in VARIANTS[1:]:
            cfg = dataclasses.replace(sc.planner, algorithm=algorithm, allow_forward=allow_forward,
                                      refine=dataclasses.replace(sc.planner.refine, enabled=False))
            try:
                plan(world, sc.vehicle, sc.start, sc.goal, cfg, cache=cache)
            except PlanningFailed:
                pass
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="scenarios")
    ap.add_argument("--paper-budget", type=float, default=10.0, help="time budget of the paper planner [s]")
    ap.add_argument("--budget", type=float, default=30.0, help="time budget of the default planner [s]")
    ap.add_argument("--repeats", type=int, default=3,
                    help="searches per start of the default planner, the median reported (default 3; the paper's "
                         "planner, 10 s a failure, runs once)")
    ap.add_argument("--out", default="bench/results")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, summary, narrow, variants = [], {}, [], []
    cache = PlannerCache.default(lambda s: print(s, file=sys.stderr))
    load_before = load_average()
    paths = []
    for path in sorted(Path(args.scenarios).glob("*.yaml")):
        try:
            load(path)
            paths.append(path)
        except ScenarioError as e:
            print(f"skipping {e}", file=sys.stderr)
    warm = warm_up(paths[:1], cache)
    for path in paths:
        sc = load(path)
        world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
        for label, algorithm, allow_forward in VARIANTS:
            budget = args.paper_budget if algorithm == "paper" else args.budget
            r = bench_one(sc, world, label, algorithm, allow_forward, budget, cache,
                          1 if algorithm == "paper" else args.repeats)
            rows += r
            summary[f"{sc.name}/{label}"] = summarise(r)
        if sc.name == "perpendicular":
            narrow = bench_narrow(path, args.budget, cache)
        if sc.name == "bay_narrow_lane":
            variants = bench_bay_variants(path, args.budget, cache, args.repeats)
    meta = {"paper_budget_s": args.paper_budget, "warm_up_s": round(warm, 2), "repeats": args.repeats, "when": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {platform.python_version()}",
            "command": command(), "argv": sys.argv, "commit": git_commit(), "load_before": load_before,
            "load_after": load_average(), "max_steer_rate_deg_s": math.degrees(sc.vehicle.max_steer_rate)}
    (out / "planner.json").write_text(json.dumps({"meta": meta, "summary": summary, "runs": rows,
                                                  "narrow_bays": narrow, "bay_variants": variants}, indent=2) + "\n")
    (out / "planner.md").write_text(markdown(summary, meta, narrow, variants))
    print(markdown(summary, meta, narrow, variants))
    return 0


if __name__ == "__main__":
    sys.exit(main())
