"""Running sweep runs: the worker side (one run, as stack-run does it) and the driver loop over an executor.

The worker function :func:`execute` is what an executor ships: a plain top-level function of a frozen
:class:`Task`, returning a JSON-ready record, so it pickles for a process pool and for Dask alike. The driver
:func:`run_all` keeps a bounded number of runs in flight and hands every record to a callback the moment it
arrives (the caller appends it to disk), so nothing is lost to an interrupt but the runs still in progress.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import signal
import socket
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable


from stack.control import NmpcTracker, build_tracker_problem
from stack.control.prediction import slots_for
from stack.core.bounded_cache import BoundedCache
from stack.core.config import PlannerConfig
from stack.pipeline import Outcome, Prepared, prepare, run_scenario
from stack.planning import PlannerCache
from stack.run_folder import run_into_folder
from stack.scenario import Scenario, parse
from stack.sinks.files import json_ready
from stack.sweep.expand import Run

RUN_LABELS = ("open_loop", "closed_loop")


@dataclass(frozen=True, slots=True)
class Task:
    """What a worker needs for one run."""

    run: Run
    """The run."""
    source: str
    """Where the run comes from (sweep file and run index), for messages."""
    folder: str | None = None
    """With full logs: the run folder to write (created by the worker; must not exist); None: metrics only."""


# --- CasADi problems built once per worker --------------------------------------------------------------------
#
# The NMPC's CasADi problem depends only on the vehicle and the controller config (the map enters as parameters),
# so a worker builds it once and reuses it for every run with the same pair; the planner's cache (search kernels,
# refinement solvers, each keyed by what it is built from) is kept the same way.
#
# This is the one piece of process state in the sweep package, on purpose: "once per worker" needs a place that
# outlives a task. It is per thread (a CasADi solver object is not to be shared between threads), bounded, and
# holds only values built deterministically from hashable frozen configs (and plans no wall-time budget cut),
# so it changes no result.
_PROBLEMS = threading.local()
PROBLEM_CACHE_SIZE = 8
"""Distinct (vehicle, controller) pairs kept per worker thread (a controller.horizon sweep makes a few)."""


def cached(key: Any, build: Callable[[], Any]) -> Any:
    """``build()``'s value for ``key`` from this thread's cache (built on first use, least recently used dropped)."""
    cache = getattr(_PROBLEMS, "cache", None)
    if cache is None:
        cache = _PROBLEMS.cache = BoundedCache(PROBLEM_CACHE_SIZE)
    return cache.get(key, build)


def reusing_tracker(reference, vehicle, cfg, world) -> NmpcTracker:
    """The pipeline's tracker, on this worker's cached problem for ``(vehicle, cfg)``; ``world`` a MapContext."""
    moving = world.world.moving
    slots = slots_for(moving)
    problem = cached((vehicle, cfg, slots), lambda: build_tracker_problem(vehicle, cfg, moving_slots=slots))
    return NmpcTracker(reference, vehicle, cfg, world.obstacles, problem=problem, moving=moving)


PLANNING_KEYS = ("map", "vehicle", "planner", "start", "goal")
"""The parts of a scenario its map and plan depend on (:func:`stack.pipeline.prepare`): runs that agree on them
(a Monte Carlo over disturbance seeds) share one plan."""
PREPARED_CACHE_SIZE = 2
"""Plans kept per worker thread, apart from the problems: a start grid plans anew each run and must not push the
compiled problems out."""


def prepared_for(sc: Scenario, scenario: dict, planner: PlannerCache) -> Prepared:
    """``sc``'s map and plan, from this thread's cache when an earlier run had the same :data:`PLANNING_KEYS` in its
    file-format ``scenario``; the metrics then report the planning time of the run that planned it.

    Only a plan that would come out the same if planned again is kept (:func:`repeatable`): the planner is
    deterministic, but its wall-time budgets are not, and a search or a refinement they cut on a busy moment
    must not be handed to every later seed.
    """
    store = getattr(_PROBLEMS, "prepared", None)
    if store is None:
        store = _PROBLEMS.prepared = BoundedCache(PREPARED_CACHE_SIZE)
    key = json.dumps({k: scenario.get(k) for k in PLANNING_KEYS}, sort_keys=True)
    return store.get(key, lambda: prepare(sc, planner), lambda prepared: repeatable(prepared, sc.planner))


def repeatable(prepared: Prepared, cfg: PlannerConfig) -> bool:
    """Whether no wall-time budget of ``cfg`` can have cut ``prepared``'s planning: the search ended within its
    time budget, and the whole refinement took less than the cap of one of its solves."""
    if prepared.plan is None:
        return prepared.failure.stats.planning_time_s < cfg.time_budget
    refine = prepared.plan.refine
    return prepared.plan.stats.planning_time_s < cfg.time_budget and (refine is None
                                                                      or refine.time_s < cfg.refine.time_budget)


def _run(sc: Scenario, scenario: dict, seed: int, folder: Path | None) -> Outcome | None:
    """Metrics only (no sinks) or, with a folder, the run folder stack-run writes; ``scenario`` is ``sc`` in file
    format."""
    # The planner's kernels and solvers are keyed by what they are built from, so one cache serves every run.
    planner = cached(("planner cache",), PlannerCache.default)

    # Called where the run plans (a run folder's resolved scenario is written first, as stack-run writes it).
    def preparer(sc: Scenario, cache: PlannerCache) -> Prepared:
        return prepared_for(sc, scenario, cache)

    if folder is None:
        return run_scenario(sc, seed, [], make_tracker=reusing_tracker, planner_cache=planner, preparer=preparer)
    folder.mkdir(parents=True, exist_ok=False)
    return run_into_folder(folder, sc, seed, make_tracker=reusing_tracker, planner_cache=planner, preparer=preparer)


def success(metrics: dict, label: str) -> bool:
    """A run of ``label`` succeeded: a plan, the goal reached, no collision and no jackknife."""
    if not metrics.get("plan", {}).get("found"):
        return False
    m = metrics.get("runs", {}).get(label)
    return bool(m) and bool(m.get("reached_goal")) and not m.get("collision") and not m.get("jackknife")


def base_record(task: Task) -> dict:
    """The fields every record has, whatever happened to the run."""
    r = task.run
    start = r.scenario_dict()["start"]
    return {"index": r.index, "key": r.key, "seed": r.seed, "params": {p: v for p, v in r.params},
            "start": {k: start[k] for k in ("x", "y", "yaw_deg", "hitch_deg")}}


def error_record(task: Task, message: str, wall_s: float = 0.0) -> dict:
    """A run that raised instead of producing metrics."""
    return {**base_record(task), "status": "error", "error": message, "metrics": None, "wall_s": wall_s,
            "worker": None, "folder": task.folder}


def execute(task: Task) -> dict:
    """One run, on the worker: parse the scenario, run it as stack-run would, return its record."""
    started = time.perf_counter()
    record = base_record(task)
    record["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    record["folder"] = task.folder
    try:
        scenario = task.run.scenario_dict()
        sc = parse(scenario, task.source, default_name="scenario")
        out = _run(sc, scenario, task.run.seed, Path(task.folder) if task.folder else None)
        if out is None or out.interrupted:
            record.update(status="interrupted", error=None, metrics=None)
        else:
            record.update(status="ok", error=None, metrics=json_ready(out.metrics))
    except Exception as e:  # noqa: BLE001 - one broken run must not end the sweep; its record says what broke
        last = traceback.format_exception_only(type(e), e)[-1].strip()
        record.update(status="error", error=last, metrics=None)
    record["wall_s"] = time.perf_counter() - started
    return record


def ignore_sigint() -> None:
    """Pool initializer: Ctrl-C is the driver's to handle (it cancels and drains), not each worker's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_all(tasks: Iterable[Task], executor: cf.Executor, slots: int, on_record: Callable[[dict], None],
            on_interrupt: Callable[[int], None] = lambda n: None, fn: Callable[[Task], dict] = execute,
            on_abandon: Callable[[], None] = lambda: None) -> bool:
    """Run ``tasks`` on ``executor``, at most ``2 * slots`` in flight; every record goes to ``on_record`` as it arrives.

    Returns True when every task ran. On KeyboardInterrupt the queued tasks are cancelled, ``on_interrupt`` hears
    how many are still running, those are waited for and recorded, and the function returns False. A second
    interrupt while waiting abandons them: ``on_abandon`` is called (to stop the executor's workers) and the
    function returns False at once. A failure of the executor itself (a dead process pool) propagates.
    """
    todo = iter(tasks)
    window = max(2, 2 * slots)
    inflight: dict[cf.Future, Task] = {}

    def fill() -> None:
        while len(inflight) < window:
            t = next(todo, None)
            if t is None:
                return
            inflight[executor.submit(fn, t)] = t

    def collect(done) -> None:
        for f in done:
            task = inflight.pop(f)
            if f.cancelled():
                continue
            exc = f.exception()
            if exc is None:
                record = f.result()
                if record.get("status") != "interrupted":  # half a run is no result; --resume runs it again
                    on_record(record)
            elif isinstance(exc, cf.BrokenExecutor):
                raise exc
            else:
                # The executor lost the task (a Dask worker died, a result did not unpickle): record it as an
                # error so the sweep goes on and --resume retries it.
                on_record(error_record(task, f"{type(exc).__name__}: {exc}"))

    try:
        fill()
        while inflight:
            done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
            collect(done)
            fill()
        return True
    except KeyboardInterrupt:
        # The oldest `slots` tasks are the ones the workers are on (executors start tasks in submission order);
        # they are kept. Cancelling only what cancel() accepts would not do: a Dask future reports "pending"
        # until its result arrives, so cancel() succeeds on a run in progress and would throw its work away.
        for f in list(inflight)[slots:]:
            f.cancel()
        running = [f for f in inflight if not f.cancelled()]
        on_interrupt(len(running))
        try:
            for f in cf.as_completed(running):
                collect([f])
        except KeyboardInterrupt:
            on_abandon()
        return False
