"""The stress campaign: every scenario class at 1x, 2x and 3x the default disturbances, with seeds, supervised by the
safety layer; outcomes per class and level with Wilson intervals, and the minimum clearance's p99.

    python bench/stress.py [--layouts unshipped|shipped] [--levels 1 2 3] [--seeds 3] [--starts 3]
                           [--workers 2 | --dask-local] [--out bench/results/stress]

``--layouts shipped``: each shipped scenario, from ``--starts`` starts of its start grid (spread over the grid)
and, for the scenarios with moving obstacles, its own start. ``--layouts unshipped`` (the default, where the
targets are measured): the layouts of :mod:`walled_bays` (bays, narrow bays, 60 deg bays, alley docks and a kerbside
gap, each with a wall or a parked car 0.2-0.4 m behind the goal), a kerbside gap with a long trailer, and an
unshipped garage yard. A level multiplies every disturbance (:meth:`DisturbanceConfig.scaled`, and the sensors' noise and bias,
:meth:`SensorsConfig.scaled`): biases, noise,
offsets and the model error. At 1x each run also goes without the safety layer, so that a stop in a run that
would have reached the goal cleanly without it (a false stop) is counted.

The runs go through the sweep's own worker (:func:`stack.sweep.execute.execute`) on a process pool or a Dask
LocalCluster, so each worker plans a layout once and reuses the plan for its seeds and levels. Writes
``records.jsonl``, ``stress.json`` and ``stress.md`` into ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from provenance import command, git_commit, load_average
from stack.scenario import load, parse, to_dict
from stack.sweep.execute import Task, run_all
from stack.sweep.executors import dask_local, process_pool
from stack.sweep.expand import Run, expand, run_key, set_path
from stack.sweep.report import Rate
from stack.sweep.spec import load_sweep
from walled_bays import bay, kerbside

ROOT = Path(__file__).resolve().parents[1]
OUTCOMES = ("goal", "stopped_safe", "collision", "missed")
"""The campaign's outcomes: 'missed' is every other end (the time limit, a jackknife, a tracker that gave up, no
plan)."""
START_IN_CONTACT = "start_in_contact"
"""A run whose disturbed start (the initial offsets scaled with the level) already touches something: no
controller's doing, so it is left out of the rates and counted apart."""
MOVING = ("aisle_crossing", "passing_car")
"""Shipped scenarios with moving obstacles: run from their own start."""


def unshipped() -> list[tuple[str, dict]]:
    """(class, scenario dict) of layouts that are not shipped, of the shipped classes."""
    out = [("bay", data) for _, data in bay("bay", 3.5, 0.4)]
    out += [("narrow_bay", data) for _, data in bay("narrow_bay", 3.0, 0.3)]
    out += [("angled_bay", data) for _, data in bay("angled_60", 3.5, 0.3, yaw_deg=60.0)]
    out += [("alley_dock", data) for _, data in bay("alley_dock", 3.2, 0.25, mouth=8.0,
                                                    starts=((9.0, 0.0), (12.0, 0.0), (15.0, 5.0)))]
    out += [("kerbside", data) for _, data in kerbside(0.3)]
    for _, data in kerbside(0.4)[:2]:  # the kerbside gap with a long trailer
        long = dict(data, name="kerbside_long", vehicle={"trailer_wheelbase": 3.6, "trailer_front": 2.6,
                                                         "trailer_rear": 1.2})
        long["goal"] = dict(data["goal"], x=data["goal"]["x"] + 0.2)
        out.append(("kerbside_long", long))
    return out


def shipped(starts: int) -> list[tuple[str, dict]]:
    """(class, scenario dict) of every shipped scenario: ``starts`` starts spread over its start grid, or its own."""
    out = []
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        grid = ROOT / "scenarios" / "sweeps" / f"{path.stem}_start_grid.yaml"
        base = load(path)
        if grid.exists():
            runs = expand(load_sweep(grid), base)
            pick = np.unique(np.linspace(0, len(runs) - 1, starts).round().astype(int))
            out += [(path.stem, runs[i].scenario_dict()) for i in pick]
        elif path.stem in MOVING:
            out.append((path.stem, to_dict(base)))
    return out


def tasks(layouts: list[tuple[str, dict]], levels: list[float], seeds: int,
          settings: tuple[tuple[str, object], ...] = ()) -> list[tuple[dict, Task]]:
    """(what the run is, its task) for every layout, level and seed, with the scenario keys ``settings`` set (key
    path, value); at 1x also without the safety layer."""
    out = []
    for layout, (cls, data) in enumerate(layouts):
        resolved = to_dict(parse(data, f"{cls} layout {layout}"))
        for path, value in settings:
            set_path(resolved, path, value)
        sc = parse(resolved, f"{cls} layout {layout} with {dict(settings)}")
        for level in levels:
            for safety in ((True, False) if level == 1.0 else (True,)):
                d = to_dict(dataclasses.replace(sc, disturbances=sc.disturbances.scaled(level),
                                                sensors=sc.sensors.scaled(level),
                                                safety=dataclasses.replace(sc.safety, enabled=safety)))
                for seed in range(seeds):
                    meta = {"class": cls, "layout": layout, "level": level, "seed": seed, "safety": safety}
                    run = Run(len(out), run_key(d, seed), tuple(meta.items()), seed, json.dumps(d, sort_keys=True))
                    out.append((meta, Task(run, f"stress {cls} {layout} x{level:g} seed {seed}")))
    return out


def outcome(metrics: dict | None) -> str:
    """A closed-loop run's campaign outcome."""
    if not metrics or not metrics.get("plan", {}).get("found"):
        return "missed"
    cl = metrics["runs"]["closed_loop"]
    if cl.get("collision") and cl.get("duration_s", 1.0) == 0.0:
        return START_IN_CONTACT
    if cl.get("collision"):
        return "collision"
    if cl["outcome"] == "stopped_safe":
        return "stopped_safe"
    return "goal" if cl.get("reached_goal") and not cl.get("jackknife") else "missed"


def summarise(rows: list[dict]) -> dict:
    """Per class and level (and over all classes): outcome rates, the minimum clearance's p99 and minimum, stops,
    and at 1x the false stops."""
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for r in rows:
        if r["safety"]:
            groups[(r["class"], r["level"])].append(r)
            groups[("all", r["level"])].append(r)
    unsupervised = {(r["layout"], r["seed"]): r for r in rows if not r["safety"]}
    out = {}
    for (cls, level), every in sorted(groups.items(), key=lambda kv: (kv[0][0] == "all", kv[0])):
        rs = [r for r in every if r["outcome"] != START_IN_CONTACT]
        n = len(rs)
        clear = np.array([r["min_clearance_m"] for r in rs if r["min_clearance_m"] is not None])
        entry = {"runs": n, **{o: sum(r["outcome"] == o for r in rs) for o in OUTCOMES},
                 # The p99 of the worst cases: the clearance 99 % of runs keep at least (the 1st percentile).
                 "min_clearance_p01_m": float(np.percentile(clear, 1)) if clear.size else None,
                 "min_clearance_min_m": float(clear.min()) if clear.size else None,
                 "stops": sum(r["stops"] for r in rs), "start_in_contact": len(every) - n}
        if level == 1.0:
            twins = [(r, unsupervised.get((r["layout"], r["seed"]))) for r in rs]
            clean = [(r, u) for r, u in twins if u is not None and u["outcome"] == "goal"]
            entry["clean_without_safety"] = len(clean)
            entry["false_stops"] = sum(r["stops"] > 0 for r, _ in clean)
            entry["unsupervised"] = {o: sum(u is not None and u["outcome"] == o for _, u in twins) for o in OUTCOMES}
        out[f"{cls} x{level:g}"] = entry
    return out


def row(meta: dict, record: dict) -> dict:
    """What the campaign keeps of one run's record."""
    m = record.get("metrics")
    cl = (m or {}).get("runs", {}).get("closed_loop", {})
    return {**meta, "status": record.get("status"), "error": record.get("error"), "outcome": outcome(m),
            "loop_outcome": cl.get("outcome"), "min_clearance_m": cl.get("min_clearance_m"),
            "stops": int(cl.get("safety_stops") or 0), "stopped_reason": cl.get("stopped_reason"),
            "hit": cl.get("hit"), "final_position_error_m": cl.get("final_position_error_m"),
            "duration_s": cl.get("duration_s"),
            "wall_s": record.get("wall_s")}


def markdown(summary: dict, meta: dict) -> str:
    """stress.md."""
    lines = ["# Stress campaign: outcomes per class and disturbance level, supervised by the safety layer", "",
             f"{meta['when']}, commit {meta['commit']}, command `{meta['command']}`, {meta['executor']}, "
             f"load average {meta['load_before']} before and {meta['load_after']} after, {meta['wall_s']:.0f} s.", "",
             "A level multiplies every default disturbance (biases, noise, offsets, the model error). Outcomes of "
             "the closed loop, each with its 95 % Wilson interval: goal (reached, no contact), stopped_safe (the "
             "safety layer stopped it before contact and no plan went on), collision (the plant's verdict: any "
             "contact), missed (time limit, jackknife, controller failure, no plan). Min clearance: the true "
             "bodies' least exact clearance in a run, its p99 worst case (the value 99 % of runs keep at least, the "
             "1st percentile) and the least of all. A false stop is "
             "a stop in a 1x run that reached the goal cleanly without the safety layer. Runs whose disturbed start "
             "already touches something (the scaled initial offset) are left out and counted apart.", "",
             "| class x level | runs | goal | stopped_safe | collision | missed | min clearance p99 worst / least [m] | "
             "stops | false stops at 1x | start in contact |", "|" + "---|" * 10]
    for key, e in summary.items():
        cells = [Rate(e[o], e["runs"]).text() for o in OUTCOMES]
        p01 = "-" if e["min_clearance_p01_m"] is None else f"{e['min_clearance_p01_m']:.3f} / {e['min_clearance_min_m']:.3f}"
        false = f"{e['false_stops']} of {e['clean_without_safety']} clean" if "false_stops" in e else "-"
        lines.append(f"| {key} | {e['runs']} | " + " | ".join(cells) + f" | {p01} | {e['stops']} | {false} | "
                     f"{e['start_in_contact']} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", choices=("unshipped", "shipped"), default="unshipped")
    ap.add_argument("--levels", type=float, nargs="+", default=[1.0, 2.0, 3.0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--starts", type=int, default=3, help="starts per shipped start grid")
    ap.add_argument("--classes", nargs="+", help="only these classes")
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                    help="scenario keys to set in every run, e.g. safety.length_uncertainty=0.25 (YAML values)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster instead of a process pool")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "stress")
    ap.add_argument("--summarise", action="store_true",
                    help="only write stress.md and stress.json again from --out's records.jsonl")
    args = ap.parse_args()
    if args.summarise:
        rows = [json.loads(line) for line in (args.out / "records.jsonl").read_text().splitlines() if line]
        meta = json.loads((args.out / "stress.json").read_text())["meta"]
        return _write(args.out, summarise(rows), meta)
    layouts = unshipped() if args.layouts == "unshipped" else shipped(args.starts)
    if args.classes:
        layouts = [(c, d) for c, d in layouts if c in args.classes]
    settings = tuple((k, yaml.safe_load(v)) for k, v in (item.split("=", 1) for item in args.set))
    todo = tasks(layouts, args.levels, args.seeds, settings)
    metas = {t.run.index: meta for meta, t in todo}
    args.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    load_before, t0 = load_average(), time.perf_counter()
    with (args.out / "records.jsonl").open("w") as f:
        def keep(record: dict) -> None:
            r = row(metas[record["index"]], record)
            rows.append(r)
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(f"  {len(rows)}/{len(todo)} {r['class']} {r['layout']} x{r['level']:g} seed {r['seed']}"
                  f"{'' if r['safety'] else ' (no safety)'}: {r['outcome']}, min clearance "
                  f"{r['min_clearance_m'] if r['min_clearance_m'] is None else round(r['min_clearance_m'], 3)}, "
                  f"{r['stops']} stops", file=sys.stderr, flush=True)

        pool_of = dask_local if args.dask_local else process_pool
        with pool_of(args.workers) as pool:
            run_all([t for _, t in todo], pool.executor, pool.slots, keep)
        executor = pool.description
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(), "command": command(), "settings": args.set,
            "executor": executor, "load_before": load_before, "load_after": load_average(),
            "wall_s": time.perf_counter() - t0}
    return _write(args.out, summarise(rows), meta)


def _write(out: Path, summary: dict, meta: dict) -> int:
    """stress.json and stress.md into ``out``; the table on stdout."""
    (out / "stress.json").write_text(json.dumps({"meta": meta, "summary": summary}, indent=1) + "\n")
    text = markdown(summary, meta)
    (out / "stress.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
