"""What the observer costs a tracker step: the NMPC's whole step (observer, parameters, solve, command) with the
observer off, on without the geometry, and on with it (the default), interleaved run by run so the modes share
the machine's load; and the observer's own update alone.

    python bench/observer_step.py [--rounds 3] [--scenarios parallel garage]

writes bench/results/observer_step.md and .json. Run it alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack.pipeline import default_tracker, run_scenario
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[1]
MODES = {"observer off": dict(estimate_bias=False), "bias and speed only": dict(estimate_bias=True, geometry=False),
         "with the geometry (default)": dict(estimate_bias=True, geometry=True)}


class _Timed:
    """A tracker whose every step's wall time is kept, and whose observer updates are timed apart."""

    def __init__(self, inner, steps: list[float], updates: list[float]):
        self._inner, self._steps = inner, steps
        obs = getattr(inner, "_observer", None)
        if obs is not None:
            update = obs.update

            def timed(*a, **k):
                t0 = time.perf_counter()
                update(*a, **k)
                updates.append(time.perf_counter() - t0)
            obs.update = timed

    def step(self, t, measured):
        t0 = time.perf_counter()
        out = self._inner.step(t, measured)
        self._steps.append(time.perf_counter() - t0)
        return out

    def retarget(self, reference):
        self._inner.retarget(reference)


def _scenario(sc, mode: dict):
    ctl = sc.controller
    observer = dataclasses.replace(ctl.observer, estimate_geometry=mode.get("geometry", True))
    return dataclasses.replace(sc, controller=dataclasses.replace(ctl, estimate_bias=mode["estimate_bias"],
                                                                  observer=observer))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scenarios", nargs="+", default=["parallel", "garage", "perpendicular"])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    load_before, t0 = load_average(), time.perf_counter()
    results = {}
    for name in args.scenarios:
        sc = load(ROOT / "scenarios" / f"{name}.yaml")
        steps = {m: [] for m in MODES}
        updates = {m: [] for m in MODES}
        for rnd in range(args.rounds + 1):  # round 0 warms up (builds and loads every problem)
            for mode, spec in MODES.items():
                s, u = ([], []) if rnd == 0 else (steps[mode], updates[mode])

                def tracker(reference, vehicle, cfg, world, s=s, u=u):
                    return _Timed(default_tracker(reference, vehicle, cfg, world), s, u)
                run_scenario(_scenario(sc, spec), rnd, [], make_tracker=tracker)
        results[name] = {m: {"steps": len(steps[m]), "step_median_ms": 1e3 * float(np.median(steps[m])),
                             "update_median_ms": 1e3 * float(np.median(updates[m])) if updates[m] else None}
                         for m in MODES}
        print(name, results[name], file=sys.stderr, flush=True)
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(), "command": command(),
            "load_before": load_before, "load_after": load_average(), "wall_s": time.perf_counter() - t0}
    lines = ["# What the observer costs a tracker step", "",
             f"{meta['when']}, commit {meta['commit']}, command `{meta['command']}`, load average "
             f"{meta['load_before']} before and {meta['load_after']} after, {meta['wall_s']:.0f} s, run alone.", "",
             "The NMPC's whole step (IPOPT, compiled) per closed-loop tick, medians over runs 1-"
             f"{args.rounds} (seeds 1-{args.rounds}; run 0 warms up), the three modes interleaved run by run; and "
             "the observer's own update per tick.", "",
             "| scenario | mode | steps | step median ms | observer update median ms | added to the step's median ms |",
             "|---|---|---|---|---|---|"]
    for name, r in results.items():
        base = r["observer off"]["step_median_ms"]
        for mode, e in r.items():
            upd = "-" if e["update_median_ms"] is None else f"{e['update_median_ms']:.3f}"
            lines.append(f"| {name} | {mode} | {e['steps']} | {e['step_median_ms']:.3f} | {upd} | "
                         f"{e['step_median_ms'] - base:+.3f} |")
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "observer_step.json").write_text(json.dumps({"meta": meta, "results": results}, indent=1) + "\n")
    (args.out / "observer_step.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
