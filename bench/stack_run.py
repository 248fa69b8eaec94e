"""Wall time of ``stack-run scenarios/parallel.yaml``, imports and every file included, as a user sees it.

    python bench/stack_run.py [--runs N] [--against DIR] [--scenario FILE] [--out bench/results]

Runs the command N times (default 10) in fresh processes, each into a new temporary folder. With ``--against``
(another checkout, e.g. ``git worktree add /tmp/base <commit>``) the two are run alternately, this checkout and
that one in turn, so they share the machine's ups and downs: its speed changes by up to 2x from minute to minute.
Reports the median and the spread per checkout, and the NMPC median of each run (the machine's speed at the time).
Writes bench/results/stack_run.json and stack_run.md.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import provenance

ROOT = provenance.ROOT
SOLVE = re.compile(r"NMPC solve \[ms\] med/p95/max\s+([\d.]+)/([\d.]+)/([\d.]+)")


def one_run(checkout: Path, scenario: Path, folder: Path) -> dict:
    """One ``stack-run`` of ``checkout`` (``python -m stack.cli``, its code first on the path), timed from launch
    to exit."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "stack.cli", str(scenario), "--out", str(folder)], cwd=checkout,
                          env=env, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"stack-run of {checkout} failed ({proc.returncode}):\n{proc.stderr}")
    solve = SOLVE.search(proc.stdout)
    return {"wall_s": wall, "nmpc_median_ms": float(solve.group(1)) if solve else None}


def commit_of(checkout: Path) -> str:
    """The commit a checkout is at, as the table names it."""
    proc = subprocess.run(["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return proc.stdout.strip() or "unknown"


def summary(runs: list[dict]) -> dict:
    walls = [r["wall_s"] for r in runs]
    return {"runs": len(walls), "median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls),
            "nmpc_median_ms": statistics.median(r["nmpc_median_ms"] for r in runs if r["nmpc_median_ms"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--against", type=Path, help="another checkout, run alternately with this one")
    ap.add_argument("--scenario", type=Path, default=Path("scenarios/parallel.yaml"))
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    checkouts = {"this": ROOT} | ({"against": args.against.resolve()} if args.against else {})
    runs: dict[str, list[dict]] = {k: [] for k in checkouts}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            for label, checkout in checkouts.items():
                r = one_run(checkout, (ROOT / args.scenario).resolve(), Path(tmp) / f"{label}-{i}")
                runs[label].append(r)
                print(f"{i + 1}/{args.runs} {label}: {r['wall_s']:.2f} s (NMPC median {r['nmpc_median_ms']} ms)",
                      flush=True)
    result = {"command": provenance.command(), "commit": provenance.git_commit(),
              "load_average": provenance.load_average(), "scenario": str(args.scenario),
              "checkouts": {k: {"path": str(v), "commit": commit_of(v)} for k, v in checkouts.items()},
              "summary": {k: summary(v) for k, v in runs.items()}, "runs": runs}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "stack_run.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    lines = [f"# stack-run wall time: `{args.scenario}`", "",
             f"`{result['command']}` at {result['commit']}, load average {result['load_average']} at the end.",
             "Fresh processes, imports and every file included; checkouts run alternately.", "",
             "| checkout | runs | median [s] | min [s] | max [s] | NMPC median of the runs [ms] |",
             "|---|---|---|---|---|---|"]
    for label, s in result["summary"].items():
        where = result["checkouts"][label]
        lines.append(f"| {label}: {where['commit']} ({where['path']}) | {s['runs']} | {s['median_s']:.2f} | "
                     f"{s['min_s']:.2f} | {s['max_s']:.2f} | {s['nmpc_median_ms']:.1f} |")
    (args.out / "stack_run.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
