"""NMPC benchmark: per-step solve time over the closed loop of every scenario, for each solver backend, side by side.

    python bench/nmpc.py [--scenarios DIR] [--seeds 0 1 2] [--solvers ipopt ipopt-compiled sqp sqp-compiled rti
                         rti-compiled sqp-hpipm-compiled rti-hpipm-compiled] [--out bench/results] [--cache DIR]

Each (scenario, seed) is planned once and then driven by the NMPC tracker with every backend in turn, under
the scenario's own disturbances with that seed, so the backends see the same reference, the same
realisation and the same machine load. Solve times are pooled over all ticks of all seeds; tracking errors
are the worst over the seeds. ``ipopt-compiled`` is IPOPT on the generated code (``controller.compiled``), ``rti-compiled`` the RTI;
the time to compile it is measured apart, before the runs, into a fresh cache directory (so it is the compile,
not a load; ``--cache DIR`` reuses one). Writes bench/results/nmpc.json and nmpc.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import platform
import sys
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack.control.nmpc import build_tracker_problem
from stack.optim.compiled import CACHE_ENV, CodeCache
from stack.pipeline import run_scenario
from stack.scenario import ScenarioError, load

DESCRIPTIONS = {
    "ipopt": "IPOPT (MUMPS), warm-started primal-dual, to convergence",
    "ipopt-compiled": "the same IPOPT on generated C (controller.compiled, the default)",
    "sqp": "Gauss-Newton SQP to convergence, qrqp QPs with the clearance rows (IPOPT retries a failed QP)",
    "rti": "real-time iteration: one Gauss-Newton QP (qrqp) per period (IPOPT retries a failed QP)",
    "sqp-compiled": "the same SQP with its QP data on generated C",
    "rti-compiled": "the same real-time iteration with its QP data on generated C (the IPOPT rescue interpreted)",
    "sqp-hpipm-compiled": "the compiled SQP with its QPs on HPIPM (controller.qp_solver), structure-exploiting",
    "rti-hpipm-compiled": "the compiled real-time iteration with its QP on HPIPM",
}


VARIANTS = {"ipopt": ("ipopt", False, "qrqp"), "ipopt-compiled": ("ipopt", True, "qrqp"),
            "sqp": ("sqp", False, "qrqp"), "sqp-compiled": ("sqp", True, "qrqp"), "rti": ("rti", False, "qrqp"),
            "rti-compiled": ("rti", True, "qrqp"), "sqp-hpipm-compiled": ("sqp", True, "hpipm"),
            "rti-hpipm-compiled": ("rti", True, "hpipm")}
"""Benchmark name -> (controller.solver, controller.compiled, controller.qp_solver)."""


def variant(sc, name: str):
    """``sc`` with the controller of benchmark variant ``name``."""
    solver, compiled, qp_solver = VARIANTS[name]
    cfg = sc.controller
    return dataclasses.replace(sc, controller=dataclasses.replace(cfg, solver=solver, compiled=compiled,
                                                                  qp_solver=qp_solver))


def compile_time(sc, name: str) -> str:
    """How long building the compiled tracker of variant ``name`` of ``sc`` took, and whether that compiled it
    or loaded it (an earlier scenario or variant with the same problem compiled it already)."""
    cfg = variant(sc, name).controller
    notices: list[str] = []

    def notice(line: str) -> None:
        notices.append(line)
        print(f"  {line}", file=sys.stderr)

    t0 = time.perf_counter()
    build_tracker_problem(sc.vehicle, cfg, code=CodeCache.default(notice))
    took = time.perf_counter() - t0
    return f"{took:.1f} s ({'compiled' if any('compiling' in n for n in notices) else 'loaded'})"


def bench_one(sc, seed: int, solver: str) -> dict:
    """One closed loop of ``sc`` with variant ``solver``: its per-tick solve times and its tracking metrics."""
    sc = variant(sc, solver)
    out = run_scenario(sc, seed, [])
    if out.plan is None:
        raise SystemExit(f"{sc.name}: no plan ({out.failure.reason}); the benchmark needs one")
    run = out.results["closed_loop"]
    m = out.metrics["runs"]["closed_loop"]
    open_loop = out.metrics["runs"]["open_loop"]
    return {"scenario": sc.name, "seed": seed, "solver": solver, "solve_ms": run.solve_ms.tolist(),
            "iterations": run.iterations.tolist(), "failures": int(run.failed.sum()), "outcome": m["outcome"],
            "rms_cross_track_m": m["rms_cross_track_m"], "max_cross_track_m": m["max_cross_track_m"],
            "rms_cross_track_settled_m": m["rms_cross_track_settled_m"],
            "final_position_error_m": m["final_position_error_m"], "final_yaw_error_deg": m["final_yaw_error_deg"],
            "open_loop_rms_cross_track_m": open_loop["rms_cross_track_m"]}


def summarise(runs: list[dict]) -> dict:
    """Pooled solve-time statistics and worst-case tracking over the seeds of one (scenario, solver)."""
    ms = np.concatenate([r["solve_ms"] for r in runs])
    its = np.concatenate([r["iterations"] for r in runs])
    return {
        "seeds": len(runs), "ticks": int(ms.size),
        "solve_median_ms": float(np.median(ms)), "solve_p95_ms": float(np.percentile(ms, 95)),
        "solve_max_ms": float(ms.max()), "iterations_median": float(np.median(its)),
        "iterations_max": int(its.max()), "failures": sum(r["failures"] for r in runs),
        "goal_reached": f"{sum(r['outcome'] == 'goal' for r in runs)}/{len(runs)}",
        "rms_cross_track_max_m": max(r["rms_cross_track_m"] for r in runs),
        "rms_settled_max_m": max(r["rms_cross_track_settled_m"] for r in runs),
        "max_cross_track_max_m": max(r["max_cross_track_m"] for r in runs),
        "final_position_error_max_m": max(r["final_position_error_m"] for r in runs),
        "open_loop_rms_over_closed_min": min(r["open_loop_rms_cross_track_m"] / max(r["rms_cross_track_m"], 1e-12)
                                             for r in runs),
    }


def markdown(summary: dict, meta: dict) -> str:
    cols = [("ticks", "{}"), ("solve_median_ms", "{:.2f}"), ("solve_p95_ms", "{:.2f}"), ("solve_max_ms", "{:.1f}"),
            ("iterations_median", "{:.0f}"), ("iterations_max", "{}"), ("failures", "{}"), ("goal_reached", "{}"),
            ("rms_cross_track_max_m", "{:.3f}"), ("rms_settled_max_m", "{:.3f}"), ("max_cross_track_max_m", "{:.3f}"),
            ("final_position_error_max_m", "{:.3f}"), ("open_loop_rms_over_closed_min", "{:.1f}")]
    lines = ["# NMPC benchmark", "", f"{meta['when']}, {meta['machine']}, commit {meta['commit']}, command "
             f"`{meta['command']}`, seeds {meta['seeds']}, load average {meta['load_before']} before and "
             f"{meta['load_after']} after (1, 5, 15 min; a quiet machine reads near 0).", "",
             "Solve times are wall-clock per control step, pooled over every tick of every seed (one process, "
             "one solve at a time, the backends interleaved per seed so they share the machine's load). "
             "Tracking columns are the worst over the seeds; the last column is the smallest ratio of "
             "open-loop replay to closed-loop cross-track RMS.", "",
             "Backends: " + "; ".join(f"`{k}` {v}" for k, v in DESCRIPTIONS.items()) + ".", "",
             "Building each compiled tracker before the runs (" + meta.get("cache_note", "") + "; 'loaded' where "
             "an earlier scenario or variant had compiled the same problem): " +
             ", ".join(f"{k} {v}" for k, v in meta.get("compile_s", {}).items()) + ".", "",
             "| scenario | solver | " + " | ".join(c for c, _ in cols) + " |", "|" + "---|" * (len(cols) + 2)]
    for key, s in summary.items():
        scen, solver = key.split("/")
        lines.append(f"| {scen} | {solver} | " + " | ".join(fmt.format(s[c]) for c, fmt in cols) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="scenarios")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--solvers", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--out", default="bench/results")
    ap.add_argument("--cache", type=Path, default=None,
                    help="compiled-code cache to use (default: a fresh temporary one, so compile times are measured)")
    args = ap.parse_args()
    fresh = tempfile.TemporaryDirectory(prefix="nmpc-bench-cache-") if args.cache is None else None
    # The runs build their trackers through the default cache; point it here for this process.
    os.environ[CACHE_ENV] = str(args.cache or fresh.name)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, list[dict]] = {}
    compiled: dict[str, str] = {}
    load_before = load_average()
    for path in sorted(Path(args.scenarios).glob("*.yaml")):
        try:
            sc = load(path)
        except ScenarioError as e:
            print(f"skipping {e}", file=sys.stderr)
            continue
        for name in args.solvers:
            if VARIANTS[name][1]:
                compiled[f"{sc.name}/{name}"] = compile_time(sc, name)
        for seed in args.seeds:
            for solver in args.solvers:
                r = bench_one(sc, seed, solver)
                runs.setdefault(f"{sc.name}/{solver}", []).append(r)
                print(f"  {sc.name:14s} seed {seed} {solver:14s}: median {np.median(r['solve_ms']):6.2f} ms, "
                      f"{r['outcome']}, RMS {r['rms_cross_track_m']:.3f} m", file=sys.stderr)
    summary = {k: summarise(v) for k, v in runs.items()}
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {platform.python_version()}",
            "command": command(), "commit": git_commit(), "seeds": args.seeds, "load_before": load_before,
            "load_after": load_average(), "compile_s": compiled,
            "stack": str(Path(sys.modules["stack"].__file__).parent),  # the code measured
            "cache_note": "compiled into a fresh cache" if fresh else f"from the cache {args.cache}: a load when "
                                                                       "it has them"}
    slim = [{k: v for k, v in r.items() if k not in ("solve_ms", "iterations")} for rs in runs.values() for r in rs]
    (out / "nmpc.json").write_text(json.dumps({"meta": meta, "summary": summary, "runs": slim}, indent=2) + "\n")
    (out / "nmpc.md").write_text(markdown(summary, meta))
    print(markdown(summary, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
