"""Sweep benchmark: the parallel Monte Carlo sweep (200 disturbance seeds) on 1 and on 2 worker processes.

    python bench/sweep.py [--runs N] [--workers 1 2] [--sweep FILE] [--out bench/results] [--keep DIR]

Runs ``stack-sweep`` (metrics only, the local process pool) once per worker count, one after the other, on the
same runs: the first N seeds of scenarios/sweeps/parallel_montecarlo.yaml (all 200 by default; a smaller N goes
through a temporary copy of the sweep file). Writes bench/results/sweep.json and sweep.md: wall time per worker
count and the speed-up, open- and closed-loop success rates with counts, NMPC solve times from the table, and
whether both worker counts produced the same table (timing columns aside).

Times are wall-clock on this machine and include the pool's start-up; "sweep" time is what stack-sweep reports
for running the runs (from starting the pool to the last record), "command" time the whole invocation (imports,
expansion, table, plots and report too).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import yaml

from stack.scenario import load
from stack.sweep.expand import expand
from stack.sweep.report import Rate
from stack.sweep.spec import SEED, load_sweep
from stack.sweep.table import is_timing

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "scenarios" / "sweeps" / "parallel_montecarlo.yaml"
DONE = re.compile(r"^(?:done|interrupted) in ([0-9.]+) s:", re.M)


def sweep_file(path: Path, n: int | None, folder: Path) -> tuple[Path, int]:
    """The sweep to run: ``path`` itself, or a copy in ``folder`` keeping its first ``n`` seeds."""
    spec = load_sweep(path)
    if [a.paths for a in spec.axes] != [(SEED,)]:
        raise SystemExit(f"{path}: expected a sweep whose only axis is the seed")
    runs = expand(spec, load(spec.scenario))
    if n is None or n == len(runs):
        return path, len(runs)
    if not 1 <= n <= len(runs):
        raise SystemExit(f"--runs must be within [1, {len(runs)}], got {n}")
    seeds = [r.seed for r in runs[:n]]
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    data.update(scenario=str(spec.scenario), runs=n, name=f"{spec.name}_first{n}",
                axes={SEED: {"range": [seeds[0], seeds[-1] + 1]} if seeds == list(range(seeds[0], seeds[-1] + 1))
                      else seeds})
    out = folder / f"{spec.name}_first{n}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return out, n


def run_sweep(sweep: Path, workers: int, out: Path) -> dict:
    """One stack-sweep invocation; its exit code, times and folder."""
    cmd = [sys.executable, "-m", "stack.sweep.cli", str(sweep), "--workers", str(workers), "--out", str(out)]
    print(f"workers {workers}: {' '.join(cmd)}", file=sys.stderr)
    started = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    command_s = time.perf_counter() - started
    sys.stderr.write(proc.stdout)
    if proc.returncode not in (0, 5):  # 5: every run recorded, some raised (they count as failures)
        sys.stderr.write(proc.stderr)
        raise SystemExit(f"stack-sweep --workers {workers} exited with {proc.returncode}")
    m = DONE.search(proc.stdout)
    return {"workers": workers, "exit_code": proc.returncode, "command_s": command_s,
            "sweep_s": float(m.group(1)) if m else float("nan"), "folder": str(out)}


def _pct(values, q: float) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else float("nan")


def summarise(rows: list[dict]) -> dict:
    """Success rates with counts and NMPC solve times [ms] over the runs of one table."""
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    rates = {label: Rate(sum(bool(r.get(f"{label}.success")) for r in ok), n)
             for label in ("open_loop", "closed_loop")}
    rates["plan_found"] = Rate(sum(bool(r.get("plan.found")) for r in ok), n)
    driven = [r for r in ok if r.get("closed_loop.ticks")]
    med = [r.get("closed_loop.solve_time_ms.median") for r in driven]
    p95 = [r.get("closed_loop.solve_time_ms.p95") for r in driven]
    mx = [r.get("closed_loop.solve_time_ms.max") for r in driven]
    return {
        "runs": n, "errors": n - len(ok),
        **{f"{k}_success" if k != "plan_found" else k: {"k": r.k, "n": r.n, "rate": r.fraction, "text": r.text()}
           for k, r in rates.items()},
        "solve_ms": {"runs": len(driven), "median_of_run_medians": _pct(med, 50), "p95_of_run_medians": _pct(med, 95),
                     "median_of_run_p95": _pct(p95, 50), "p95_of_run_p95": _pct(p95, 95),
                     "max": max((x for x in mx if x is not None), default=float("nan"))},
        "solver_failures": sum(int(r.get("closed_loop.solver_failures") or 0) for r in ok),
        "closed_loop_ticks": sum(int(r.get("closed_loop.ticks") or 0) for r in ok),
    }


def markdown(result: dict) -> str:
    meta, sessions, s = result["meta"], result["sessions"], result["summary"]
    base = sessions[0]["sweep_s"]
    lines = ["# Sweep benchmark", "",
             f"{meta['when']}, {meta['machine']}, {meta['cores']} cores, command `{meta['command']}`.", "",
             f"`{meta['sweep']}`: {s['runs']} runs (disturbance seeds {meta['seeds']}) of `{meta['scenario']}`, "
             "metrics only, on the local process pool. \"sweep\" is stack-sweep's own time for running the runs "
             "(pool start-up to last record), \"command\" the whole invocation (imports, expansion, table, plots, "
             "report).", "",
             f"| workers | sweep [s] | per run [s] | speed-up vs {sessions[0]['workers']} | command [s] | "
             "solve median / p95 [ms] (medians over runs) | exit |", "|---|---|---|---|---|---|---|"]
    for x in sessions:
        sm = x["solve_ms"]
        lines.append(f"| {x['workers']} | {x['sweep_s']:.1f} | {x['sweep_s'] / s['runs']:.2f} | "
                     f"{base / x['sweep_s']:.2f} | {x['command_s']:.1f} | "
                     f"{sm['median_of_run_medians']:.1f} / {sm['median_of_run_p95']:.1f} | {x['exit_code']} |")
    same = result["tables_identical"]
    lines += ["", f"Tables of all worker counts identical apart from timing columns: **{'yes' if same else 'NO'}**.",
              "", "| | runs |", "|---|---|",
              f"| plan found | {s['plan_found']['text']} |",
              f"| open loop success | {s['open_loop_success']['text']} |",
              f"| closed loop success | {s['closed_loop_success']['text']} |",
              f"| runs that raised | {s['errors']} |", "",
              f"NMPC solve times of the {meta['solve_times_from']}-worker run over {s['solve_ms']['runs']} closed-loop "
              "runs [ms] (each run reports its median, p95 and max per-tick solve time; wall time, load-dependent):",
              "", "| statistic | ms |", "|---|---|"]
    names = {"median_of_run_medians": "median of the run medians", "p95_of_run_medians": "p95 of the run medians",
             "median_of_run_p95": "median of the run p95s", "p95_of_run_p95": "p95 of the run p95s",
             "max": "largest single solve"}
    for k, name in names.items():
        lines.append(f"| {name} | {s['solve_ms'][k]:.1f} |")
    ticks = s["closed_loop_ticks"]
    rate = f" ({100 * s['solver_failures'] / ticks:.2f} % of {ticks} ticks)" if ticks else ""
    lines += ["", f"Failed solves: {s['solver_failures']}{rate}.", ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=None, metavar="N", help="the first N seeds only (default: all 200)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], metavar="W", help="worker counts (default 1 2)")
    ap.add_argument("--sweep", type=Path, default=SWEEP, help="a sweep varying only the seed")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results", help="where sweep.json and sweep.md go")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR",
                    help="keep the sweep folders under DIR (default: a temporary folder, removed)")
    args = ap.parse_args()
    if any(w < 1 for w in args.workers):
        ap.error("--workers must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        sweep, n = sweep_file(args.sweep, args.runs, Path(tmp))
        sessions = [run_sweep(sweep, w, work / f"workers{w}-{time.strftime('%Y%m%d-%H%M%S')}") for w in args.workers]
        tables = [pq.read_table(Path(x["folder"]) / "results.parquet").to_pylist() for x in sessions]
        if args.keep is None:
            for x in sessions:
                x["folder"] = None
    comparable = [[{k: v for k, v in r.items() if not is_timing(k)} for r in t] for t in tables]
    for x, t in zip(sessions, tables):
        x["solve_ms"] = summarise(t)["solve_ms"]
    seeds = sorted(r["seed"] for r in tables[0])
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {platform.python_version()}",
            "cores": os.cpu_count(), "command": " ".join(["python bench/sweep.py", *sys.argv[1:]]),
            "sweep": str(args.sweep.relative_to(ROOT) if args.sweep.is_relative_to(ROOT) else args.sweep),
            "scenario": load_sweep(args.sweep).scenario.name, "runs": n,
            "seeds": f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else str(seeds),
            "solve_times_from": sessions[0]["workers"]}
    result = {"meta": meta, "sessions": sessions,
              "speedup": {str(x["workers"]): sessions[0]["sweep_s"] / x["sweep_s"] for x in sessions},
              "tables_identical": all(c == comparable[0] for c in comparable[1:]) and all(len(t) == n for t in tables),
              "summary": summarise(tables[0])}
    (args.out / "sweep.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    (args.out / "sweep.md").write_text(markdown(result), encoding="utf-8")
    print(markdown(result))
    return 0 if result["tables_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
