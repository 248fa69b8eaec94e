"""A run folder: one scenario run with every file stack-run writes, whoever asks for it (stack-run, stack-sweep).

Files: ``scenario.resolved.yaml`` (first, so even a run that dies in planning says what it was), the sinks'
``open_loop.csv`` / ``closed_loop.csv``, ``recording.rrd`` and ``recording.mcap`` (closed whatever happens) and
``summary.png`` (not for an interrupted run), ``metrics.json`` (always, marked ``interrupted`` when cut short),
then ``plan.csv`` for a run that was not interrupted. The sinks are built here, or in the sink process the caller
started (:mod:`stack.sinks.sink_process`); so their libraries are imported only where they run. No printing
here; the callers report.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from stack.pipeline import Outcome, Preparer, TrackerFactory, run_scenario
from stack.planning import PlannerCache
from stack.scenario import Scenario, ScenarioError, dump
from stack.sinks.files import PLAN_FILE_COLUMNS, plan_table, write_csv, write_json, write_text
from stack.sinks.sink_process import SinkProcess

if TYPE_CHECKING:
    from stack.sinks.live import LiveSession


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


def write_plan_files(folder: Path, sc: Scenario, out: Outcome) -> None:
    """``plan.csv`` (and ``plan_search.csv`` when the plan was refined) of a finished run with a plan."""
    if out.plan is not None:
        write_csv(folder / "plan.csv", PLAN_FILE_COLUMNS, plan_table(out.plan, sc.vehicle))
        if out.plan.search is not None:
            write_csv(folder / "plan_search.csv", PLAN_FILE_COLUMNS, plan_table(out.plan.search, sc.vehicle))


def summary_title(sc: Scenario) -> str:
    """The heading of summary.png."""
    return f"{sc.name}: {sc.planner.algorithm} planner"


def run_into_folder(folder: Path, sc: Scenario, seed: int, *, progress: Callable[[str], None] = lambda s: None,
                    stop: Callable[[], bool] = lambda: False,
                    make_tracker: TrackerFactory | None = None,
                    planner_cache: PlannerCache | None = None, live: "LiveSession | None" = None,
                    preparer: Preparer | None = None, sink_process: SinkProcess | None = None,
                    background_compile: bool = False) -> Outcome | None:
    """Run ``sc`` with every sink writing into the existing, empty ``folder``; None when interrupted in planning.

    A KeyboardInterrupt before the tick loop polls ``stop`` (planning, set-up) ends the run with None; the
    files written so far are closed and ``metrics.json`` says it was interrupted. Any other exception is raised
    after the same closing, ``metrics.json`` naming it (``error``); so is a sink that failed to close after a
    run that went through. With ``live`` the Rerun and MCAP sinks also stream to its viewers (the files are the
    same); the caller closes it. ``preparer`` gives the map and plan (:data:`stack.pipeline.Preparer`). With
    ``sink_process`` (started with :data:`stack.sinks.sink_process.FOLDER_SINKS`, not yet opened) the sinks
    live there, except with ``live``, whose servers are in this process: it is then left unopened, for its
    owner to end. ``background_compile``: see :func:`stack.pipeline.run_scenario`.
    """
    write_text(folder / "scenario.resolved.yaml", dump(sc))
    sink_args = dict(folder=folder, scenario_name=sc.name, seed=seed, started=_dt.datetime.now(),
                     title=summary_title(sc))
    if sink_process is not None and live is None:
        sink_process.open(**sink_args)
        sinks = [sink_process]
    else:
        # Here, not at the top: a run whose sinks are in a sink process never imports rerun or matplotlib.
        from stack.sinks.folder_sinks import folder_sinks
        if live is not None:
            sink_args.update(live_urls=live.rerun_urls, notice=live.notice, mirror=live.foxglove)
        sinks = folder_sinks(**sink_args)
    out = None
    failure: Exception | None = None
    close_errors: list[Exception] = []
    interrupted_again = False
    try:
        out = run_scenario(sc, seed, sinks, progress=progress, stop=stop, make_tracker=make_tracker,
                           planner_cache=planner_cache, preparer=preparer, background_compile=background_compile)
    except KeyboardInterrupt:
        out = None
    except Exception as e:
        failure = e
        raise
    finally:
        if out is not None:
            metrics = out.metrics
            if out.interrupted:
                metrics["interrupted"] = True
        elif failure is not None:
            metrics = {"scenario": sc.name, "seed": seed, "error": f"{type(failure).__name__}: {failure}"}
        else:
            metrics = {"scenario": sc.name, "seed": seed, "interrupted": True}
        try:
            for s in sinks:
                try:
                    s.close(metrics)
                except KeyboardInterrupt:  # a second Ctrl-C while closing: the other sinks still close
                    interrupted_again = True
                except Exception as e:  # one broken sink must not keep the others from closing
                    close_errors.append(e)
        finally:
            write_json(folder / "metrics.json", metrics)
    if interrupted_again:
        raise KeyboardInterrupt
    if close_errors:  # the run went through, a file did not: say so (the run's own error comes first)
        raise close_errors[0]
    if out is not None and not out.interrupted:
        write_plan_files(folder, sc, out)
    return out
