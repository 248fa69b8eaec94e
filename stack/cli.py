"""``stack-run SCENARIO``: plan (and later track) one scenario and write its run folder.

The only place that knows about folders, printing and exit codes.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import sys
import traceback
from pathlib import Path

from stack.core.grid import inflate, rasterise
from stack.core.plan import PlanningFailed
from stack.core.world import FootprintChecker
from stack.metrics import failed_plan_metrics, plan_metrics
from stack.planning import plan as run_planner
from stack.scenario import ScenarioError, dump, load
from stack.sinks.files import PLAN_COLUMNS, plan_table, write_csv, write_json, write_text
from stack.sinks.summary_plot import write_summary_png

EXIT_OK, EXIT_INPUT, EXIT_NO_PLAN, EXIT_UNSAFE, EXIT_INTERRUPTED = 0, 2, 3, 4, 130


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="stack-run", description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="scenario YAML file (format v1, see docs/scenarios.md)")
    ap.add_argument("--out", metavar="DIR", help="run folder (default logs/<name>/<timestamp>/); must not exist")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    return ap


def new_run_folder(base: Path, name: str, now: _dt.datetime) -> Path:
    """``base/name/<timestamp>``, with a suffix when that folder exists, so no run overwrites another."""
    stamp = now.strftime("%Y%m%d-%H%M%S")
    for i in range(1000):
        folder = base / name / (stamp if i == 0 else f"{stamp}-{i}")
        try:
            folder.mkdir(parents=True, exist_ok=False)
            return folder
        except FileExistsError:
            continue
    raise RuntimeError(f"could not create a fresh run folder under {base / name}")


def _make_folder(args, name: str) -> Path:
    if args.out:
        folder = Path(args.out)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise ScenarioError("--out", "", f"{folder} exists and is not an empty folder; choose a new one")
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    return new_run_folder(Path("logs"), name, _dt.datetime.now())


def run(args) -> int:
    """Everything after argument parsing; returns the exit code."""
    sc = load(args.scenario)
    folder = _make_folder(args, sc.name)
    print(f"run folder: {folder}")
    write_text(folder / "scenario.resolved.yaml", dump(sc))
    world, vehicle = sc.world, sc.vehicle
    grid = rasterise(world)
    inflated = inflate(grid, vehicle.inflation_radius)
    checker = FootprintChecker.build(world, vehicle)
    goal_pose = (sc.goal.x, sc.goal.y, sc.goal.yaw)
    title = f"{sc.name}: {sc.planner.algorithm} planner"
    try:
        plan = run_planner(world, vehicle, sc.start, sc.goal, sc.planner)
    except PlanningFailed as e:
        write_json(folder / "metrics.json", {"scenario": sc.name, "plan": failed_plan_metrics(e.stats)})
        write_summary_png(folder / "summary.png", title, world, grid, inflated, vehicle, None, e.explored, goal_pose)
        print(f"no plan: {e.reason} ({e.stats.expansions} expansions, {e.stats.planning_time_s:.2f} s)",
              file=sys.stderr)
        return EXIT_NO_PLAN
    pm = plan_metrics(plan, sc.goal, vehicle, checker)
    write_csv(folder / "plan.csv", PLAN_COLUMNS, plan_table(plan, vehicle))
    write_json(folder / "metrics.json", {"scenario": sc.name, "plan": pm})
    write_summary_png(folder / "summary.png", title, world, grid, inflated, vehicle, plan, plan.explored, goal_pose)
    print(f"plan: {pm['algorithm']}, {pm['planning_time_s']:.2f} s, {pm['expansions']} expansions, "
          f"{pm['length_m']:.1f} m, goal error {pm['goal_position_error_m']:.3f} m / "
          f"{pm['goal_yaw_error_deg']:.2f} deg, min clearance {pm['min_clearance_m']:.2f} m, "
          f"max |hitch| {pm['max_abs_hitch_deg']:.1f} deg")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    args = _parser().parse_args(argv)
    try:
        return run(args)
    except ScenarioError as e:
        if args.debug:
            traceback.print_exc()
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
