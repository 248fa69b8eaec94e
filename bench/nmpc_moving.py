"""What moving obstacles cost the NMPC per step: each moving scenario with its obstacles and without, side by side.

    python bench/nmpc_moving.py [--scenarios aisle_crossing passing_car] [--seeds 0 1 2 3 4 5] [--solvers ipopt rti]

For each (scenario, seed, solver) the closed loop runs twice, interleaved so both share the machine's load (their
order alternating seed by seed): as shipped (the tracker's clearance rows join the predicted moving discs, and its
reference waits for them) and with ``map.moving`` emptied (the same plan, the problem without moving terms). Reported per step: the solve time the
tracker measures (its parameters, the moving predictions included, and the backend) and the wall time of the whole
``step`` (the yield check and the warm start too), as medians and 95th percentiles pooled over the ticks of the
seeds, and the ratio with / without. Compiled code as shipped (``controller.compiled``; the first run compiles
each distinct problem once into the user's cache). Writes bench/results/nmpc_moving.json and .md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np

from provenance import ROOT, command, git_commit, load_average
from stack.pipeline import default_tracker, run_scenario
from stack.scenario import load


class _TimedTracker:
    """A tracker whose every ``step`` is timed (the wall time the loop waits for its command)."""

    def __init__(self, inner, times: list[float]):
        self._inner, self._times = inner, times

    def step(self, t, measured):
        t0 = time.perf_counter()
        out = self._inner.step(t, measured)
        self._times.append(1e3 * (time.perf_counter() - t0))
        return out

    def retarget(self, reference) -> None:
        self._inner.retarget(reference)


def closed_loop(sc, seed: int) -> dict:
    """One run of ``sc``: solve and step times of its closed loop [ms], and how it ended."""
    steps: list[float] = []

    def make(reference, vehicle, cfg, world):
        return _TimedTracker(default_tracker(reference, vehicle, cfg, world), steps)

    out = run_scenario(sc, seed, [], make_tracker=make)
    run, m = out.results["closed_loop"], out.metrics["runs"]["closed_loop"]
    return {"solve_ms": run.solve_ms.tolist(), "step_ms": steps, "outcome": m["outcome"],
            "min_moving_distance_m": m.get("min_moving_distance_m"), "moving_wait_s": m.get("moving_wait_s", 0.0),
            "failures": m["solver_failures"]}


def stats(runs: list[dict], key: str) -> tuple[float, float]:
    ms = np.concatenate([r[key] for r in runs])
    return float(np.median(ms)), float(np.percentile(ms, 95))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["aisle_crossing", "passing_car"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    ap.add_argument("--solvers", nargs="+", default=["ipopt", "rti"], choices=["ipopt", "sqp", "rti"])
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    args = ap.parse_args()
    load_before = load_average()
    rows, raw = [], {}
    for name in args.scenarios:
        shipped = load(ROOT / "scenarios" / f"{name}.yaml")
        for solver in args.solvers:
            with_moving = dataclasses.replace(shipped, controller=dataclasses.replace(shipped.controller,
                                                                                      solver=solver))
            without = dataclasses.replace(with_moving, map=dataclasses.replace(with_moving.map, moving=()))
            runs = {"with": [], "without": []}
            for i, seed in enumerate(args.seeds):
                pair = (("with", with_moving), ("without", without))
                # ABBA: the order alternates seed by seed, so a drift in the machine's speed favours neither.
                for label, sc in (pair if i % 2 == 0 else pair[::-1]):
                    print(f"{name} {solver} seed {seed}: {label} moving obstacles", flush=True)
                    runs[label].append(closed_loop(sc, seed))
            raw[f"{name}/{solver}"] = runs
            w, wo = (stats(runs["with"], "solve_ms"), stats(runs["without"], "solve_ms"))
            ws, wos = (stats(runs["with"], "step_ms"), stats(runs["without"], "step_ms"))
            rows.append((name, solver, wo, w, wos, ws, runs["with"]))
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()} {platform.processor()}",
            "commit": git_commit(), "command": command(), "load_before": load_before, "load_after": load_average()}
    lines = ["# NMPC with moving obstacles", "",
             f"{meta['when']}, commit {meta['commit']}, `{meta['command']}`, seeds {args.seeds}, load average "
             f"{meta['load_before']} before and {meta['load_after']} after (1, 5, 15 min).", "",
             "Per control step, pooled over the seeds' ticks, the two variants of each case interleaved seed by seed, "
             "their order alternating (ABBA). "
             "'solve' is the tracker's own solve time (parameters and moving predictions included); 'step' the "
             "wall time of its whole step (the yield check too). Target (issue 14): with / without <= 1.5.", "",
             "| scenario | solver | solve without med / p95 [ms] | solve with med / p95 [ms] | ratio med / p95 | "
             "step without med / p95 [ms] | step with med / p95 [ms] | ratio med / p95 | goal | closest [m] | "
             "waited [s] |", "|" + "---|" * 11]
    for name, solver, wo, w, wos, ws, with_runs in rows:
        goal = f"{sum(r['outcome'] == 'goal' for r in with_runs)}/{len(with_runs)}"
        closest = min(r["min_moving_distance_m"] for r in with_runs)
        waited = np.median([r["moving_wait_s"] for r in with_runs])
        lines.append(f"| {name} | {solver} | {wo[0]:.2f} / {wo[1]:.2f} | {w[0]:.2f} / {w[1]:.2f} | "
                     f"{w[0] / wo[0]:.2f} / {w[1] / wo[1]:.2f} | {wos[0]:.2f} / {wos[1]:.2f} | "
                     f"{ws[0]:.2f} / {ws[1]:.2f} | {ws[0] / wos[0]:.2f} / {ws[1] / wos[1]:.2f} | {goal} | "
                     f"{closest:.3f} | {waited:.1f} |")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "nmpc_moving.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "nmpc_moving.json").write_text(json.dumps({"meta": meta, "runs": raw}), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
