"""Drivable-plans targets over the shipped start grids: the replay with nothing disturbing it, then both runs at
default disturbances, for every start of every grid in scenarios/sweeps/*_start_grid.yaml.

    python bench/drivable_grid.py [--workers 2] [--grids parallel perpendicular bay_narrow_lane three_point] [--out bench/results]

Per start: (1) every disturbance off (model error too): how far the open-loop replay ends from the plan's end,
and the plan's fastest steering; (2) the scenario's default disturbances (seed 0): closed-loop success (goal,
no collision, no jackknife), minimum clearance, settled cross-track RMS, final trailer pose error, and what the
replay did. Writes drivable_grid.json and drivable_grid.md; the figures are deterministic, only the timings
(refinement) depend on the load.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack.core.config import DisturbanceConfig, ModelError, SensorsConfig
from stack.core.kinematics import trailer_axle
from stack import pipeline
from stack.control import OpenLoopReplay
from stack.core.plan import PlanningFailed
from stack.pipeline import build_map, run_scenario
from stack.planning import plan as run_planner
from stack.scenario import load, parse
from stack.sweep.expand import expand
from stack.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
NOTHING = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                            process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                            initial_yaw_offset=0.0, model_error=ModelError(0.0, 0.0, 0.0, 0.0))


def one_start(args) -> dict:
    """Both experiments for one start of one grid, on one plan (the planner is deterministic)."""
    grid, index, scenario_dict = args
    sc = parse(scenario_dict)
    row = {"grid": grid, "index": index, "start": [sc.start.x, sc.start.y, math.degrees(sc.start.yaw)]}
    try:
        planned = run_planner(build_map(sc), sc.vehicle, sc.start, sc.goal, sc.planner)
    except PlanningFailed as e:
        return {**row, "plan_found": False, "reason": e.reason}
    pipeline.run_planner = lambda *a, **k: planned  # this worker's runs of this start share the plan
    calm = run_scenario(dataclasses.replace(sc, disturbances=NOTHING, sensors=SensorsConfig.exact()), 0, [],
                        make_tracker=lambda ref, *a: OpenLoopReplay(ref))  # only the replay matters here
    plan, replay = calm.plan, calm.results["open_loop"]
    miss = trailer_axle(replay.x[-1], sc.vehicle) - trailer_axle(plan.x[-1], sc.vehicle)
    row.update(plan_found=True, refined=bool(plan.refine and plan.refine.refined),
               refine_reason=plan.refine.reason if plan.refine else None,
               refine_time_s=plan.refine.time_s if plan.refine else 0.0,
               max_steer_rate_deg_s=calm.metrics["plan"]["max_steer_rate_deg_s"],
               calm_replay_outcome=replay.outcome, calm_replay_miss_m=float(np.hypot(*miss)),
               calm_replay_miss_deg=math.degrees(abs(replay.x[-1, 3] - plan.x[-1, 3])))
    out = run_scenario(sc, 0, [])
    cl, ol = out.metrics["runs"]["closed_loop"], out.metrics["runs"]["open_loop"]
    row.update(success=bool(cl["reached_goal"] and not cl["collision"] and not cl["jackknife"]),
               outcome=cl["outcome"], min_clearance_m=cl["min_clearance_m"],
               rms_settled_m=cl["rms_cross_track_settled_m"], final_position_m=cl["final_position_error_m"],
               final_yaw_deg=cl["final_yaw_error_deg"], replans=cl["replans"], replay_outcome=ol["outcome"],
               replay_success=bool(ol["reached_goal"] and not ol["collision"] and not ol["jackknife"]))
    return row


def summarise(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("plan_found")]
    refined = [r for r in ok if r["refined"]]

    def pct(key, q, among=ok):
        v = [r[key] for r in among if r.get(key) is not None and np.isfinite(r[key])]
        return float(np.percentile(v, q)) if v else float("nan")

    return {"starts": len(rows), "plans": len(ok), "refined": len(refined),
            "calm_replay_miss_max_m": pct("calm_replay_miss_m", 100, refined),
            "calm_replay_miss_max_deg": pct("calm_replay_miss_deg", 100, refined),
            "max_steer_rate_deg_s": pct("max_steer_rate_deg_s", 100, refined),
            "closed_loop_success": sum(r.get("success", False) for r in ok),
            "min_clearance_m": pct("min_clearance_m", 0), "rms_settled_median_m": pct("rms_settled_m", 50),
            "final_position_p99_m": pct("final_position_m", 99), "final_yaw_p99_deg": pct("final_yaw_deg", 99),
            "replans": sum(r.get("replans", 0) for r in ok), "replay_success": sum(r.get("replay_success", False) for r in ok),
            "replay_outcomes": {o: sum(r.get("replay_outcome") == o for r in ok)
                                for o in sorted({r.get("replay_outcome") for r in ok})},
            "refine_median_s": pct("refine_time_s", 50), "refine_max_s": pct("refine_time_s", 100)}


def markdown(summary: dict, meta: dict) -> str:
    cols = [("starts", "{}"), ("plans", "{}"), ("refined", "{}"), ("calm_replay_miss_max_m", "{:.4f}"),
            ("calm_replay_miss_max_deg", "{:.3f}"), ("max_steer_rate_deg_s", "{:.1f}"), ("closed_loop_success", "{}"),
            ("min_clearance_m", "{:.3f}"), ("rms_settled_median_m", "{:.3f}"), ("final_position_p99_m", "{:.3f}"),
            ("final_yaw_p99_deg", "{:.2f}"), ("replans", "{}"), ("replay_success", "{}"), ("replay_outcomes", "{}"),
            ("refine_median_s", "{:.2f}"), ("refine_max_s", "{:.2f}")]
    lines = ["# Drivable plans and a safe closed loop over the start grids", "",
             f"{meta['when']}, commit {meta['commit']}, command `{meta['command']}`, {meta['workers']} workers, load "
             f"average {meta['load_before']} before and {meta['load_after']} after.", "",
             "`calm_*`: every disturbance off (model error too), the open-loop replay against the plan's end. The "
             "rest at the scenario's default disturbances, seed 0: closed-loop success (goal, no collision, no "
             "jackknife), its minimum clearance, median settled cross-track RMS, p99 final trailer pose error, "
             "replans, and what the open-loop replay did under the same disturbances. Refinement times ran "
             f"{meta['workers']} at a time.", "",
             "| grid | " + " | ".join(c for c, _ in cols) + " |", "|" + "---|" * (len(cols) + 1)]
    for grid, s in summary.items():
        lines.append(f"| {grid} | " + " | ".join(fmt.format(s[c]) for c, fmt in cols) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--grids", nargs="+", default=["parallel", "perpendicular", "bay_narrow_lane", "three_point"])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    tasks = []
    for grid in args.grids:
        spec = load_sweep(ROOT / "scenarios" / "sweeps" / f"{grid}_start_grid.yaml")
        tasks += [(grid, r.index, r.scenario_dict()) for r in expand(spec, load(spec.scenario))]
    load_before, t0 = load_average(), time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = []
        for i, row in enumerate(pool.map(one_start, tasks), 1):
            rows.append(row)
            print(f"  {i}/{len(tasks)} {row['grid']} {row['index']}: {row.get('outcome', row.get('reason'))} "
                  f"calm miss {row.get('calm_replay_miss_m', float('nan')):.4f} m", file=sys.stderr, flush=True)
    summary = {g: summarise([r for r in rows if r["grid"] == g]) for g in args.grids}
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(), "command": command(),
            "workers": args.workers, "load_before": load_before, "load_after": load_average(),
            "wall_s": time.perf_counter() - t0}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "drivable_grid.json").write_text(json.dumps({"meta": meta, "summary": summary, "runs": rows},
                                                            indent=1, default=float) + "\n")
    (args.out / "drivable_grid.md").write_text(markdown(summary, meta))
    print(markdown(summary, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
