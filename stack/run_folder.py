"""A run folder: one scenario run with every file stack-run writes, whoever asks for it (stack-run, stack-sweep).

Files: ``scenario.resolved.yaml`` (first, so even a run that dies in planning says what it was), the sinks'
``open_loop.csv`` / ``closed_loop.csv``, ``recording.rrd`` and ``recording.mcap`` (closed whatever happens),
``metrics.json`` (always, marked ``interrupted`` when cut short), then ``plan.csv`` and ``summary.png`` for a
run that was not interrupted. No printing here; the callers report.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
from pathlib import Path
from typing import Callable

from stack.core.kinematics import trailer_axle
from stack.pipeline import Outcome, Preparer, TrackerFactory, run_scenario
from stack.planning import PlannerCache
from stack.scenario import Scenario, ScenarioError, dump
from stack.sinks.csv_sink import CsvSink
from stack.sinks.files import PLAN_FILE_COLUMNS, plan_table, write_csv, write_json, write_text
from stack.sinks.live import LiveConfig, LiveSession
from stack.sinks.mcap_sink import McapSink
from stack.sinks.rerun_sink import RerunSink, recording_id
from stack.sinks.summary_plot import write_summary_png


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
    raise ScenarioError(str(base / name), "", "could not create a fresh run folder")


def write_outputs(folder: Path, sc: Scenario, out: Outcome) -> None:
    """``plan.csv`` (when there is a plan) and ``summary.png`` of a finished run."""
    if out.plan is not None:
        write_csv(folder / "plan.csv", PLAN_FILE_COLUMNS, plan_table(out.plan, sc.vehicle))
        if out.plan.search is not None:
            write_csv(folder / "plan_search.csv", PLAN_FILE_COLUMNS, plan_table(out.plan.search, sc.vehicle))
    runs = {label: {"t": r.t, "x": r.x, "u": r.u_applied, "trailer_xy": trailer_axle(r.x, out.rig), "e_ct": r.e_ct,
                    "moving_clearance": r.moving_clearance}
            for label, r in out.results.items() if len(r.t)}
    tree = out.plan.explored if out.plan is not None else out.failure.explored
    write_summary_png(folder / "summary.png", f"{sc.name}: {sc.planner.algorithm} planner", sc.world, out.map.grid,
                      out.map.inflated, sc.vehicle, out.plan, tree, (sc.goal.x, sc.goal.y, sc.goal.yaw), runs, out.rig)


def run_into_folder(folder: Path, sc: Scenario, seed: int, *, progress: Callable[[str], None] = lambda s: None,
                    stop: Callable[[], bool] = lambda: False,
                    make_tracker: TrackerFactory | None = None,
                    planner_cache: PlannerCache | None = None, live: LiveSession | None = None,
                    preparer: Preparer | None = None) -> Outcome | None:
    """Run ``sc`` with every sink writing into the existing, empty ``folder``; None when interrupted in planning.

    A KeyboardInterrupt before the tick loop polls ``stop`` (planning, set-up) ends the run with None; the
    files written so far are closed and ``metrics.json`` says it was interrupted. With ``live`` the Rerun and
    MCAP sinks also stream to its viewers (the files are the same); the caller closes it. ``preparer`` gives the
    map and plan (:data:`stack.pipeline.Preparer`).
    """
    write_text(folder / "scenario.resolved.yaml", dump(sc))
    rec_id = recording_id(sc.name, seed, _dt.datetime.now())
    live = live or LiveSession(LiveConfig())  # none: no viewer, nothing started
    sinks = [CsvSink(folder),
             RerunSink(folder / "recording.rrd", rec_id, live_urls=live.rerun_urls, notice=live.notice),
             McapSink(folder / "recording.mcap", mirror=live.foxglove)]
    out = None
    try:
        out = run_scenario(sc, seed, sinks, progress=progress, stop=stop, make_tracker=make_tracker,
                           planner_cache=planner_cache, preparer=preparer)
    except KeyboardInterrupt:
        out = None
    finally:
        metrics = out.metrics if out is not None else {"scenario": sc.name, "seed": seed, "interrupted": True}
        if out is not None and out.interrupted:
            metrics["interrupted"] = True
        for s in sinks:
            with contextlib.suppress(Exception):  # one broken sink must not keep the others from closing
                s.close(metrics)
        write_json(folder / "metrics.json", metrics)
    if out is not None and not out.interrupted:
        write_outputs(folder, sc, out)
    return out
