"""``stack-sweep SWEEP``: many runs of one scenario, on a process pool or a Dask cluster, into one table and report.

Exit codes: 0 every run recorded, 2 invalid input (sweep file, its scenario or the command line), 5 every run
recorded but some raised an exception (see the error column), 130 interrupted (Ctrl-C or SIGTERM; --resume
continues).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import signal
import sys
import time
from pathlib import Path

from stack.console import EXIT_INTERRUPTED, ArgumentError, Parser, run_command
from stack.run_folder import new_run_folder
from stack.scenario import ScenarioError, dump, load, parse
from stack.sweep import plots, report, table
from stack.sweep.execute import Task, run_all, success
from stack.sweep.executors import dask_local, dask_scheduler, process_pool
from stack.sweep.expand import Run, expand
from stack.sweep.spec import SweepSpec, load_sweep
from stack.sweep.store import ResultWriter, read_records

EXIT_OK, EXIT_RUN_ERRORS = 0, 5
RESULTS = "results.jsonl"
PLOTS = {"start-pose success map": "success_map.png", "tracking error distributions": "errors.png",
         "NMPC solve times": "solve_times.png"}


def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog="stack-sweep", description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", help="sweep YAML file (see docs/sweeps.md)")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="worker processes (process pool or --dask-local; default: the core count)")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on the Dask cluster of this scheduler")
    where.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster on 127.0.0.1")
    ap.add_argument("--resume", action="store_true",
                    help="continue an interrupted sweep: the --out folder, or the newest one of this sweep")
    ap.add_argument("--out", metavar="DIR", help="sweep folder (default logs/sweeps/<name>/<timestamp>/); "
                                                 "must be new or empty unless --resume")
    ap.add_argument("--full-logs", action="store_true",
                    help="also write each run's stack-run folder under runs/ (default: metrics only)")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    return ap


def _folder(args, spec: SweepSpec) -> Path:
    if args.resume:
        if args.out:
            folder = Path(args.out)
            if not (folder / RESULTS).exists():
                raise ArgumentError(f"--resume: {folder} holds no {RESULTS}; nothing to resume")
            return folder
        base = Path("logs") / "sweeps" / spec.name
        earlier = sorted((p for p in base.glob("*") if (p / RESULTS).exists()), key=lambda p: p.stat().st_mtime)
        if not earlier:
            raise ArgumentError(f"--resume: no earlier sweep of '{spec.name}' under {base}; give its folder with --out")
        return earlier[-1]
    if args.out:
        folder = Path(args.out)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise ArgumentError(f"--out {folder}: exists and is not an empty folder; choose a new one "
                                 "(or add --resume to continue the sweep in it)")
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    return new_run_folder(Path("logs") / "sweeps", spec.name, _dt.datetime.now())


def _run_folder(root: Path, run: Run) -> str:
    """runs/<index>-<key>, with a suffix when an interrupted attempt left that folder (never overwrite a run)."""
    name = f"{run.index:04d}-{run.key}"
    folder = root / name
    i = 0
    while folder.exists():
        i += 1
        folder = root / f"{name}-{i}"
    return str(folder)


def _write_inputs(folder: Path, spec: SweepSpec, base, runs: tuple[Run, ...]) -> None:
    (folder / "sweep.yaml").write_text(Path(spec.source).read_text(encoding="utf-8"), encoding="utf-8")
    (folder / "scenario.base.resolved.yaml").write_text(dump(base), encoding="utf-8")
    manifest = [{"index": r.index, "key": r.key, "seed": r.seed, "params": dict(r.params)} for r in runs]
    (folder / "runs.json").write_text(json.dumps({"sweep": spec.name, "runs": manifest}, indent=1) + "\n",
                                      encoding="utf-8")


def _executor(args):
    workers = args.workers or os.cpu_count() or 1
    if args.scheduler:
        return dask_scheduler(args.scheduler)
    if args.dask_local:
        return dask_local(workers)
    return process_pool(workers)


def _axes_text(spec: SweepSpec) -> str:
    parts = [f"`{a.name}` ({len(a.values)})" for a in spec.axes]
    return f" {spec.combine} ".join(parts) if parts else "none (one run)"


def _finish(folder: Path, spec: SweepSpec, runs: tuple[Run, ...], meta: dict) -> report.Summary:
    """Table, plots and report from everything recorded so far."""
    records = read_records(folder / RESULTS)
    rows = table.rows(records.by_key, runs)
    table.write(table.to_table(rows), folder)
    summary = report.summarise(rows, len(runs))
    made = {}
    if rows:
        sc = parse(runs[0].scenario_dict(), f"{spec.source} run 0")
        title = f"{spec.name} ({sc.name})"
        plots.success_map(folder / PLOTS["start-pose success map"], rows, sc, title)
        plots.error_distributions(folder / PLOTS["tracking error distributions"], rows, sc, title)
        plots.solve_times(folder / PLOTS["NMPC solve times"], rows, 1e3 * sc.controller.dt, title)
        made = PLOTS
    (folder / "report.md").write_text(report.markdown(summary, meta, made), encoding="utf-8")
    return summary


def _check_worker_options(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise ArgumentError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler and args.workers is not None:
        raise ArgumentError("--workers does not apply to --scheduler (the cluster has its own workers)")


def _print_plan(folder: Path, spec: SweepSpec, base, runs: tuple[Run, ...], records, done: set, todo: list,
                resume: bool) -> None:
    """Where the sweep goes, how many runs it has and how many are left; warns of records it no longer has."""
    print(f"sweep folder: {folder}")
    print(f"{spec.name}: {len(runs)} runs of {base.name} ({_axes_text(spec)})"
          + (f"; {len(done)} already recorded, {len(todo)} to run" if resume else ""))
    stale = len(set(records.by_key) - {r.key for r in runs})
    if stale:
        print(f"  {stale} recorded runs are not part of this sweep any more (the sweep or its scenario changed); "
              "they are left in the file and out of the table")


def _tasks(args, spec: SweepSpec, folder: Path, todo: list[Run]):
    """One task per run still to do, with its stack-run folder when --full-logs asks for one."""
    # Absolute: the workers write these folders, and a Dask worker's working directory need not be ours.
    root = (folder / "runs").resolve()
    return (Task(r, f"{spec.source} run {r.index}", _run_folder(root, r) if args.full_logs else None)
            for r in todo)


def _run_todo(args, spec: SweepSpec, folder: Path, runs: tuple[Run, ...], records, done: set,
              todo: list[Run]) -> tuple[bool, str]:
    """Run what is left, appending each record as it arrives; returns (complete, executor description)."""
    failed = sum(not success(r["metrics"], "closed_loop") for k, r in records.by_key.items() if k in done)
    errors = 0
    tasks = _tasks(args, spec, folder, todo)
    from tqdm import tqdm

    with _executor(args) as pool, ResultWriter(folder / RESULTS) as writer, \
            tqdm(total=len(runs), initial=len(done), unit="run", desc=spec.name, disable=None,
                 dynamic_ncols=True) as bar:
        description = pool.description
        bar.write(f"running on a {description}")

        def on_record(rec: dict) -> None:
            nonlocal failed, errors
            writer.append(rec)
            if rec["status"] != "ok":
                errors += 1
            elif not success(rec["metrics"], "closed_loop"):
                failed += 1
            bar.set_postfix({"closed-loop failed": failed, "errors": errors}, refresh=False)
            bar.update(1)

        def on_interrupt(n: int) -> None:
            bar.write(f"interrupted: waiting for the {n} runs in progress (Ctrl-C again to abandon them)")

        def on_abandon() -> None:
            bar.write("interrupted again: abandoning the runs in progress (--resume runs them again)")
            pool.abandon()

        complete = run_all(tasks, pool.executor, pool.slots, on_record, on_interrupt, on_abandon=on_abandon)
    return complete, description


def _report_meta(spec: SweepSpec, base, description: str, wall: float, n_run: int, complete: bool) -> dict:
    """The report's header: what was swept, when, on what and how long this session took."""
    return {"name": spec.name, "sweep": f"`{spec.source}`", "scenario": f"`{spec.scenario}` ({base.name})",
            "axes": _axes_text(spec), "when": time.strftime("%Y-%m-%d %H:%M"), "executor": description,
            "wall": f"{wall:.1f} s for {n_run} runs this session" + ("" if complete else " (interrupted)")}


def _print_outcome(summary: report.Summary, folder: Path, wall: float, complete: bool) -> int:
    """The success rates and where the report is; returns the exit code they amount to."""
    print(f"plan found {summary.plan_found.text()}")
    for label, rate in summary.success.items():
        print(f"{label.replace('_', ' ')} success {rate.text()}")
    print(f"{'interrupted' if not complete else 'done'} in {wall:.1f} s: {folder / 'report.md'}")
    if not complete:
        print("interrupted; rerun with --resume to run the rest", file=sys.stderr)
        return EXIT_INTERRUPTED
    if summary.errors:
        print(f"{len(summary.errors)} runs raised an exception; see the error column of {folder / 'results.csv'}",
              file=sys.stderr)
        return EXIT_RUN_ERRORS
    return EXIT_OK


def run(args) -> int:
    """Everything after argument parsing; returns the exit code."""
    _check_worker_options(args)
    spec = load_sweep(args.sweep)
    base = load(spec.scenario)
    runs = expand(spec, base)
    folder = _folder(args, spec)
    _write_inputs(folder, spec, base, runs)
    records = read_records(folder / RESULTS)
    done = records.done() & {r.key for r in runs}
    todo = [r for r in runs if r.key not in done]
    _print_plan(folder, spec, base, runs, records, done, todo, args.resume)
    started = time.perf_counter()
    complete, description = True, "nothing to run"
    if todo:
        complete, description = _run_todo(args, spec, folder, runs, records, done, todo)
    wall = time.perf_counter() - started
    summary = _finish(folder, spec, runs, _report_meta(spec, base, description, wall, len(todo), complete))
    return _print_outcome(summary, folder, wall, complete)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    signal.signal(signal.SIGTERM, _raise_interrupt)
    # A scheduler that does not answer, a folder that cannot be written: input problems, not crashes.
    return run_command(argv, lambda: run(_parser().parse_args(argv)), (ScenarioError,), (OSError, TimeoutError))


if __name__ == "__main__":
    sys.exit(main())
