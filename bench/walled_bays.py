"""Backing up to something, on layouts that are not shipped: bays, narrow bays, 60 deg bays and alley docks with a
wall 0.2-0.4 m behind the goal, and a kerbside gap ending 0.3 m from the parked car behind.

    python bench/walled_bays.py [--workers 2] [--out bench/results]

Per layout and start (:func:`drivable_grid.one_start`): (1) every disturbance off: how far the open-loop replay ends
from the plan's end, and the plan's fastest steering; (2) the default disturbances (seed 0): closed-loop success and
its minimum clearance; and here (3) the default disturbances with the model error off: the final trailer pose error
(what the tracker makes of a wall behind the goal, apart from the geometry it does not know). Writes
walled_bays.json and walled_bays.md. Refinement times ran as many at a time as there are workers.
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

from drivable_grid import one_start
from provenance import command, git_commit, load_average
from stack.core.config import ModelError
from stack.pipeline import run_scenario
from stack.scenario import parse

ROOT = Path(__file__).resolve().parents[1]
WALL = 0.3
"""[m] Thickness of every wall."""


def _rotated(theta: float, goal: tuple[float, float], u: float, v: float, length: float, width: float) -> list:
    """A box centred at bay coordinates (u along the bay's axis, out of it; v across) as a scenario box."""
    c, s = math.cos(theta), math.sin(theta)
    return [goal[0] + c * u - s * v, goal[1] + s * u + c * v, length, width, math.degrees(theta)]


def bay(name: str, width: float, gap: float, yaw_deg: float = 90.0, mouth: float = 2.9,
        starts=((8.0, 0.0), (11.0, 5.0), (14.0, -5.0))) -> list[tuple[str, dict]]:
    """A walled bay ``width`` wide (inner faces), its end wall ``gap`` behind the trailer's rear face at the goal,
    its mouth ``mouth`` ahead of the goal's trailer axle, facing a yard 11 m deep; one scenario per start
    ``(x, yaw_deg)`` in the yard's middle."""
    p_rear = 1.0  # trailer axle to rear face, the default rig
    theta, goal = math.radians(yaw_deg), (0.0, -5.4)
    end = -p_rear - gap
    side_len = mouth - end
    obstacles = [{"box": _rotated(theta, goal, end - WALL / 2, 0.0, WALL, width + 2 * WALL)}]
    for side in (-1, 1):
        obstacles.append({"box": _rotated(theta, goal, end + side_len / 2, side * (width + WALL) / 2, side_len, WALL)})
    mouth_y = goal[1] + math.sin(theta) * mouth  # the yard starts at the mouth's far edge (the bay's axis up)
    top = mouth_y + 11.0
    obstacles.append({"box": [6.0, top + 1.0, 44.0, 2.0, 0.0]})
    out = []
    for i, (x, yaw) in enumerate(starts):
        out.append((f"{name}-{i}", {
            "name": name, "map": {"bounds": [-16.0, -10.0, 28.0, top + 2.0], "resolution": 0.1,
                                  "obstacles": obstacles},
            "start": {"x": x, "y": mouth_y + 5.5, "yaw_deg": yaw, "hitch_deg": 0.0},
            "goal": {"x": goal[0], "y": goal[1], "yaw_deg": yaw_deg, "tolerance": {"position": 0.3, "yaw_deg": 5.0}}}))
    return out


def kerbside(gap: float) -> list[tuple[str, dict]]:
    """The shipped kerbside gap with the goal moved back until the trailer's rear face is ``gap`` from the parked
    car behind."""
    car_front = -4.6 + 2.4
    goal_x = car_front + gap + 1.0
    obstacles = [{"box": [-4.6, 1.2, 4.8, 1.9, 0]}, {"box": [-10.2, 1.2, 4.8, 1.9, 0]},
                 {"box": [13.0, 1.2, 4.8, 1.9, 0]}, {"box": [19.0, 1.2, 5.2, 2.0, 0]},
                 {"box": [8.0, 8.6, 44.0, 0.8, 0]}]
    return [(f"kerbside_{gap}-{i}", {
        "name": "kerbside", "map": {"bounds": [-14.0, 0.0, 30.0, 9.0], "resolution": 0.1, "obstacles": obstacles},
        "start": {"x": x, "y": y, "yaw_deg": 0.0, "hitch_deg": 0.0},
        "goal": {"x": goal_x, "y": 1.4, "yaw_deg": 0.0, "tolerance": {"position": 0.3, "yaw_deg": 5.0}}})
        for i, (x, y) in enumerate(((12.0, 4.6), (14.0, 4.2), (10.0, 5.0)))]


def layouts() -> list[tuple[str, dict]]:
    """Every layout and start of the benchmark."""
    out = []
    for width, gap in ((3.5, 0.2), (3.5, 0.4), (3.0, 0.3)):
        out += bay(f"bay_{width}_{gap}", width, gap)
    out += bay("angled_60_0.3", 3.5, 0.3, yaw_deg=60.0)
    out += bay("alley_dock_0.25", 3.2, 0.25, mouth=8.0, starts=((9.0, 0.0), (12.0, 0.0), (15.0, 5.0)))
    out += kerbside(0.3)
    return out


def one(task) -> dict:
    """:func:`drivable_grid.one_start`, then the default disturbances with the model error off."""
    name, data = task
    row = one_start((name.rsplit("-", 1)[0], int(name.rsplit("-", 1)[1]), data))
    if not row.get("plan_found"):
        return row
    sc = parse(data)
    sc = dataclasses.replace(sc, disturbances=dataclasses.replace(sc.disturbances, model_error=ModelError(0, 0, 0, 0)))
    cl = run_scenario(sc, 0, []).metrics["runs"]["closed_loop"]
    row.update(exact_geometry_success=bool(cl["reached_goal"] and not cl["collision"] and not cl["jackknife"]),
               exact_geometry_final_m=cl["final_position_error_m"], exact_geometry_final_deg=cl["final_yaw_error_deg"],
               exact_geometry_min_clearance_m=cl["min_clearance_m"])
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    tasks = layouts()
    load_before, t0 = load_average(), time.perf_counter()
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for i, row in enumerate(pool.map(one, tasks), 1):
            rows.append(row)
            print(f"  {i}/{len(tasks)} {row['grid']}-{row['index']}: refined {row.get('refined')} "
                  f"{row.get('outcome', row.get('reason'))}, exact geometry final "
                  f"{row.get('exact_geometry_final_m', float('nan')):.3f} m", file=sys.stderr, flush=True)
    lines = ["# Backing up to a wall: unshipped bays, narrow bays, 60 deg bays, alley docks, a kerbside gap", "",
             f"{time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, command `{command()}`, {args.workers} "
             f"workers, load average {load_before} before and {load_average()} after, "
             f"{time.perf_counter() - t0:.0f} s.", "",
             "Per start: refined or why not; the plan's fastest steering (the actuator's limit is 35 deg/s); with "
             "every disturbance off, how far the open-loop replay ends from the plan's end; at the default "
             "disturbances (seed 0) the closed loop's outcome and minimum clearance of the exact footprints; with "
             "the model error off as well, the closed loop's final trailer pose error and minimum clearance.", "",
             "| layout | start | refined | refine s | max steer rate deg/s | calm replay miss m | closed loop | "
             "min clearance m | no model error: final m / deg | min clearance m |", "|" + "---|" * 10]
    for r in rows:
        if not r.get("plan_found"):
            lines.append(f"| {r['grid']} | {r['index']} | no plan: {r.get('reason')} |" + " |" * 7)
            continue
        lines.append(f"| {r['grid']} | {r['index']} | {'yes' if r['refined'] else 'no: ' + str(r['refine_reason'])} | "
                     f"{r['refine_time_s']:.2f} | {r['max_steer_rate_deg_s']:.1f} | {r['calm_replay_miss_m']:.4f} | "
                     f"{r['outcome']} | {r['min_clearance_m']:.3f} | {r['exact_geometry_final_m']:.3f} / "
                     f"{r['exact_geometry_final_deg']:.2f} | {r['exact_geometry_min_clearance_m']:.3f} |")
    ok = [r for r in rows if r.get("plan_found")]
    if ok:
        finals = np.array([r["exact_geometry_final_m"] for r in ok])
        yaws = np.array([r["exact_geometry_final_deg"] for r in ok])
        lines += ["", f"Plans {len(ok)}/{len(rows)}, refined {sum(r['refined'] for r in ok)}; closed loop at the goal "
                      f"{sum(r['success'] for r in ok)}/{len(ok)}, min clearance {min(r['min_clearance_m'] for r in ok):.3f}"
                      f" m; calm replay miss max {max(r['calm_replay_miss_m'] for r in ok):.4f} m; max steer rate "
                      f"{max(r['max_steer_rate_deg_s'] for r in ok):.1f} deg/s; refinement median "
                      f"{np.median([r['refine_time_s'] for r in ok]):.2f} s, max "
                      f"{max(r['refine_time_s'] for r in ok):.2f} s; without model error: final p99 "
                      f"{np.percentile(finals, 99):.3f} m / {np.percentile(yaws, 99):.2f} deg, all at the goal: "
                      f"{sum(r['exact_geometry_success'] for r in ok)}/{len(ok)}."]
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "walled_bays.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    (args.out / "walled_bays.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
