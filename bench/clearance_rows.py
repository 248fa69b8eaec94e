"""The tracker's clearance rows, this checkout's against another's, side by side: per-step solve times.

    python bench/clearance_rows.py --against DIR [--scenarios parallel perpendicular] [--seeds 0 1 2]
                                   [--solvers ipopt rti] [--out bench/results]

Each (scenario, seed, solver) runs as a fresh process of each checkout in turn (this one, then DIR's, then the next
case), so both share the machine's load; each process runs the scenario's closed loop (``run_scenario``, IPOPT or
the real-time iteration on generated code, loaded from the user's compiled cache: compile once before) and
reports every tick's solve time. Run it alone. Writes ``clearance_rows.md`` beside the other results.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import dataclasses, json, sys
from stack.pipeline import run_scenario
from stack.scenario import load
sc = load(sys.argv[1])
sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, solver=sys.argv[3], compiled=True))
out = run_scenario(sc, int(sys.argv[2]), [])
run, m = out.results["closed_loop"], out.metrics["runs"]["closed_loop"]
print(json.dumps({"solve_ms": run.solve_ms.tolist(), "outcome": m["outcome"], "refined": out.metrics["plan"]["refined"],
                  "final_position_error_m": m["final_position_error_m"], "min_clearance_m": m["min_clearance_m"]}))
"""


def one(checkout: Path, scenario: Path, seed: int, solver: str) -> dict:
    """One closed loop in a fresh process of ``checkout``'s interpreter and code."""
    python = checkout / ".venv" / "bin" / "python"
    python = python if python.exists() else ROOT / ".venv" / "bin" / "python"
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    res = subprocess.run([str(python), "-c", CHILD, str(scenario), str(seed), solver], cwd=checkout,
                         capture_output=True, text=True, check=False, env=env)
    if res.returncode != 0:
        raise SystemExit(f"{checkout}: {scenario.name} seed {seed} {solver} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _head(checkout: Path) -> str:
    """The other checkout's commit."""
    res = subprocess.run(["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                         check=False)
    return res.stdout.strip() or "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", type=Path, required=True, help="the other checkout (a git worktree)")
    ap.add_argument("--scenarios", nargs="+", default=["parallel", "perpendicular"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--solvers", nargs="+", default=["ipopt", "rti"])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    base = args.against.resolve()
    for name in args.scenarios:  # compile (or load) every tracker first, so that no timed run compiles
        for solver in args.solvers:
            for checkout in (ROOT, base):
                one(checkout, checkout / "scenarios" / f"{name}.yaml", args.seeds[0], solver)
    load_before = load_average()
    pooled: dict[tuple[str, str, str], list[float]] = {}
    notes: dict[tuple[str, str, str], list[dict]] = {}
    for name in args.scenarios:
        for seed in args.seeds:
            for solver in args.solvers:
                for label, checkout in (("this", ROOT), ("against", base)):
                    r = one(checkout, checkout / "scenarios" / f"{name}.yaml", seed, solver)
                    pooled.setdefault((name, solver, label), []).extend(r["solve_ms"])
                    notes.setdefault((name, solver, label), []).append(r)
                    print(f"  {name:14s} seed {seed} {solver:5s} {label:8s}: median {np.median(r['solve_ms']):6.2f} ms,"
                          f" {r['outcome']}, final {r['final_position_error_m']:.3f} m", file=sys.stderr)
    lines = ["# Clearance rows: exact bodies against the disc covers", "",
             f"{time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()} against `{base}` "
             f"({_head(base)}), command `{command()}`, load average {load_before} before and {load_average()} "
             "after. Fresh processes of each checkout alternately, every tick of every seed pooled.", "",
             "| scenario | solver | checkout | ticks | median ms | p95 ms | max ms | goal | max final error m |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (name, solver, label), ms in pooled.items():
        rs = notes[name, solver, label]
        a = np.asarray(ms)
        lines.append(f"| {name} | {solver} | {label} | {a.size} | {np.median(a):.2f} | {np.percentile(a, 95):.2f} | "
                     f"{a.max():.1f} | {sum(r['outcome'] == 'goal' for r in rs)}/{len(rs)} | "
                     f"{max(r['final_position_error_m'] for r in rs):.3f} |")
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "clearance_rows.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
