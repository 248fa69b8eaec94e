"""The worker function and the driver loop in this process: solver reuse, failed runs, the in-flight window, interrupts."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import threading
import time

import pytest

from stack.scenario import load, parse, to_dict
from stack.sweep import execute as ex
from stack.sweep.executors import process_pool
from stack.sweep.expand import Run, expand
from stack.sweep.spec import load_sweep
from stack.sweep.table import row

START = {"x": 0.0, "y": 0.0, "yaw_deg": 0.0, "hitch_deg": 0.0}


def fake_task(i: int) -> ex.Task:
    """A task whose run only the fake worker functions below look at."""
    return ex.Task(Run(i, f"k{i}", (("seed", i),), i, json.dumps({"start": START})), f"test run {i}")


def fake_record(task: ex.Task, status: str = "ok") -> dict:
    return {**ex.base_record(task), "status": status, "error": None, "metrics": {}, "wall_s": 0.0, "worker": "w",
            "folder": None}


def in_fresh_thread(fn, *args):
    """``fn(*args)`` on a new thread, so it starts with an empty per-thread problem cache."""
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(fn, *args).result()


def test_worker_builds_the_nmpc_problem_once_and_reuse_changes_no_result(monkeypatch, small_sweep, pool_sweep,
                                                                         read_rows, comparable):
    builds = []
    real = ex.build_tracker_problem

    def counting(vehicle, cfg, **kwargs):
        builds.append((vehicle, cfg))
        return real(vehicle, cfg, **kwargs)

    monkeypatch.setattr(ex, "build_tracker_problem", counting)
    spec = load_sweep(small_sweep)
    runs = expand(spec, load(spec.scenario))
    task = ex.Task(runs[1], "small run 1")

    def twice():
        return ex.execute(task), ex.execute(task)

    fresh, reused = in_fresh_thread(twice)
    assert fresh["status"] == reused["status"] == "ok", (fresh["error"], reused["error"])
    assert len(builds) == 1  # the second run took the first run's problem
    # A problem that kept state from the run before (a warm start, multipliers) would show here.
    assert comparable([row(reused)]) == comparable([row(fresh)])
    # ... and the in-process run is the run the pool made of the same task.
    pool_row = next(r for r in read_rows(pool_sweep[0]) if r["key"] == runs[1].key)
    assert comparable([row(fresh)]) == comparable([pool_row])


def test_runs_of_one_planning_problem_share_one_plan_and_sharing_changes_no_result(monkeypatch, small_sweep,
                                                                                  pool_sweep, read_rows, comparable):
    plans = []
    real = ex.prepare

    def counting(sc, planner):
        plans.append((sc.start.x, sc.start.y))
        return real(sc, planner)

    monkeypatch.setattr(ex, "prepare", counting)
    spec = load_sweep(small_sweep)
    runs = expand(spec, load(spec.scenario))  # two starts times two seeds
    by_start = sorted(runs, key=lambda r: (r.scenario_dict()["start"]["x"], r.seed))
    records = in_fresh_thread(lambda: [ex.execute(ex.Task(r, f"small run {r.index}")) for r in by_start])
    assert all(r["status"] == "ok" for r in records), [r["error"] for r in records]
    assert len(plans) == 2 and plans[0] != plans[1]  # one plan per start: the second seed took the first's
    # A shared plan drives as a fresh one would: the rows equal those of the pool sweep of the same runs.
    pool_rows = {r["key"]: r for r in read_rows(pool_sweep[0])}
    assert comparable([row(r) for r in records]) == comparable([pool_rows[r.key] for r in by_start])


@pytest.mark.parametrize("cut", ["search", "refinement", None])
def test_a_plan_a_wall_time_budget_may_have_cut_is_planned_again_by_the_next_run(monkeypatch, small_sweep, cut):
    import dataclasses

    from stack.planning import PlannerCache

    spec = load_sweep(small_sweep)
    run = expand(spec, load(spec.scenario))[0]
    sc = parse(run.scenario_dict(), "test", default_name="scenario")
    real, calls = ex.prepare, []

    def timed(sc, planner):  # the plan as if the search or a refinement solve had used its whole time budget
        calls.append(1)
        prepared = real(sc, planner)
        plan = prepared.plan
        if cut == "search":
            plan = dataclasses.replace(plan, stats=dataclasses.replace(plan.stats,
                                                                       planning_time_s=sc.planner.time_budget))
        elif cut == "refinement":
            plan = dataclasses.replace(plan, refine=dataclasses.replace(plan.refine,
                                                                        time_s=sc.planner.refine.time_budget))
        return dataclasses.replace(prepared, plan=plan)

    monkeypatch.setattr(ex, "prepare", timed)
    planner = PlannerCache()
    in_fresh_thread(lambda: [ex.prepared_for(sc, run.scenario_dict(), planner) for _ in range(2)])
    assert len(calls) == (1 if cut is None else 2)


def test_problem_cache_is_per_thread_and_bounded():
    def fill():
        built = []
        for k in list(range(ex.PROBLEM_CACHE_SIZE + 1)) + [0, ex.PROBLEM_CACHE_SIZE]:
            ex.cached(("test", k), lambda k=k: built.append(k) or k)
        return built

    # Key 0 was dropped when the cache overflowed (built again), the newest key was still there.
    assert in_fresh_thread(fill) == list(range(ex.PROBLEM_CACHE_SIZE + 1)) + [0]
    # Another thread starts empty.
    assert in_fresh_thread(lambda: ex.cached(("test", 0), lambda: "new")) == "new"


def test_a_run_that_raises_becomes_an_error_record(small_sweep):
    spec = load_sweep(small_sweep)
    d = to_dict(load(spec.scenario))
    d["controller"]["horizon"] = 1  # rejected by the scenario reader, inside the worker
    task = ex.Task(Run(0, "bad", (), 0, json.dumps(d)), "bad run")
    rec = ex.execute(task)
    assert rec["status"] == "error" and rec["metrics"] is None
    assert "controller.horizon" in rec["error"] and "\n" not in rec["error"]
    assert rec["key"] == "bad" and rec["start"] == {k: d["start"][k] for k in START}
    assert rec["worker"] and rec["wall_s"] >= 0


def test_run_all_delivers_every_record_and_keeps_the_window():
    lock = threading.Lock()
    running, peak = [0], [0]

    def fn(task):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        threading.Event().wait(0.01)
        with lock:
            running[0] -= 1
        return fake_record(task)

    got = []
    with cf.ThreadPoolExecutor(max_workers=8) as pool:
        assert ex.run_all((fake_task(i) for i in range(20)), pool, 2, got.append, fn=fn) is True
    assert sorted(r["index"] for r in got) == list(range(20))
    assert 1 <= peak[0] <= 4  # at most 2 * slots in flight, although the pool has 8 threads


def test_run_all_records_lost_tasks_as_errors_and_drops_interrupted_runs():
    def fn(task):
        if task.run.index == 1:
            raise ValueError("boom")
        return fake_record(task, "interrupted" if task.run.index == 2 else "ok")

    got = []
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        assert ex.run_all((fake_task(i) for i in range(4)), pool, 1, got.append, fn=fn) is True
    by_index = {r["index"]: r for r in got}
    assert sorted(by_index) == [0, 1, 3]  # half a run is no result: run 2 is left for --resume
    assert by_index[1]["status"] == "error" and by_index[1]["error"] == "ValueError: boom"
    assert by_index[1]["key"] == "k1" and by_index[1]["metrics"] is None


def test_run_all_lets_a_broken_executor_end_the_sweep():
    def fn(task):
        raise cf.BrokenExecutor("pool died")

    with cf.ThreadPoolExecutor(max_workers=1) as pool, pytest.raises(cf.BrokenExecutor):
        ex.run_all((fake_task(i) for i in range(3)), pool, 1, lambda r: None, fn=fn)


def test_run_all_on_interrupt_cancels_the_queue_and_records_the_runs_in_progress():
    started = []
    one_started, release = threading.Event(), threading.Event()

    def fn(task):
        started.append(task.run.index)
        if task.run.index == 0:
            one_started.wait(10)  # run 0 ends only once run 1 runs, so run 1 is in progress at the interrupt
        else:
            one_started.set()
            release.wait(10)
        return fake_record(task)

    got, heard = [], []

    def on_record(rec):
        got.append(rec)
        if len(got) == 1:
            release.set()
            raise KeyboardInterrupt  # Ctrl-C while the first record is being handled

    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        done = ex.run_all((fake_task(i) for i in range(50)), pool, 1, on_record, heard.append, fn=fn)
    assert done is False
    assert heard == [1]  # run 1 was in progress
    assert len(started) < 50  # the rest were never started
    assert sorted(r["index"] for r in got) == sorted(started)  # every started run was waited for and recorded


class PendingWhileRunning(cf.Executor):
    """Like Dask's executor: a future stays pending until its result arrives, so cancel() succeeds mid-run."""

    def __init__(self, threads: int):
        self._pool = cf.ThreadPoolExecutor(max_workers=threads)

    def submit(self, fn, *args, **kwargs):
        out = cf.Future()

        def copy(inner):
            if out.cancelled():
                return
            if inner.exception() is not None:
                out.set_exception(inner.exception())
            else:
                out.set_result(inner.result())

        self._pool.submit(fn, *args, **kwargs).add_done_callback(copy)
        return out

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)


def test_run_all_on_interrupt_waits_for_the_runs_in_progress_also_when_futures_do_not_say_so():
    slots = 2
    all_started = threading.Barrier(2 * slots)  # runs 0-3 (the window) all on a thread before run 0 ends
    release, release_last = threading.Event(), threading.Event()

    def fn(task):
        if task.run.index < 2 * slots:
            all_started.wait(10)
        if task.run.index == 2 * slots - 1:
            release_last.wait(10)  # run 3 is still on its thread when the interrupt cancels it
        elif task.run.index > 0:
            release.wait(10)
        return fake_record(task)

    got, heard = [], []

    def on_record(rec):
        got.append(rec)
        if len(got) == 1:
            release.set()
            raise KeyboardInterrupt

    pool = PendingWhileRunning(2 * slots)
    try:
        done = ex.run_all((fake_task(i) for i in range(20)), pool, slots, on_record, heard.append, fn=fn)
    finally:
        release.set()
        release_last.set()
        pool.shutdown()
    assert done is False
    # Runs 1 and 2 (the oldest in flight, the ones `slots` workers are on) were waited for; run 3 was cancelled.
    assert heard == [slots]
    assert sorted(r["index"] for r in got) == [0, 1, 2]


def test_a_second_interrupt_abandons_the_runs_in_progress():
    all_started = threading.Barrier(4)
    one, rest = threading.Event(), threading.Event()

    def fn(task):
        all_started.wait(10)
        if task.run.index == 1:
            one.wait(10)
        elif task.run.index > 1:
            rest.wait(10)  # still running when the second interrupt comes
        return fake_record(task)

    got, heard, abandoned = [], [], []

    def on_record(rec):
        got.append(rec)
        if len(got) == 1:
            one.set()
        raise KeyboardInterrupt  # the first record: Ctrl-C; the second (run 1, while waiting): Ctrl-C again

    with cf.ThreadPoolExecutor(max_workers=4) as pool:
        try:
            done = ex.run_all((fake_task(i) for i in range(10)), pool, 2, on_record, heard.append, fn=fn,
                              on_abandon=lambda: abandoned.append(len(got)))
        finally:
            rest.set()
    assert done is False
    assert heard == [3]  # runs 1, 2 and 3 were running (a thread pool's futures say so)
    assert abandoned == [2]  # called once, on the second interrupt, without waiting for runs 2 and 3
    assert [r["index"] for r in got] == [0, 1]


def test_process_pool_abandon_stops_a_running_task():
    with process_pool(1) as pool:
        pid = pool.executor.submit(os.getpid).result(timeout=120)  # the worker is up and idle
        f = pool.executor.submit(time.sleep, 60)
        while not f.running():
            time.sleep(0.05)
        pool.abandon()
        with pytest.raises(cf.process.BrokenProcessPool):  # not 60 s later with a result
            f.result(timeout=120)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
