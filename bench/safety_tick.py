"""What the safety layer adds to a tick: its own wall time per tick (the pose update and the check), in closed
loops of shipped scenarios at the default disturbances.

    python bench/safety_tick.py [--scenarios parallel garage perpendicular car_park] [--repeats 3] [--out bench/results]

Each scenario's closed loop runs ``--repeats`` times in this one process (the first run compiles and warms up,
and is left out), with the layer's two calls timed where the loop makes them. Reported per scenario: the median,
p95 and max of the layer's time per tick, and the median of the NMPC's solve for scale. Run it alone: a timing
taken beside other work is not a measurement. Writes safety_tick.json and safety_tick.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack import pipeline
from stack.safety import SafetyLayer
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[1]


class TimedLayer(SafetyLayer):
    """The safety layer with its per-tick work timed: :meth:`observe` and then :meth:`check` or :meth:`ramp`."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.ticks: list[float] = []
        self._begun = 0.0

    def observe(self, measured):
        self._begun = time.perf_counter()
        pose = super().observe(measured)
        self._pending = time.perf_counter() - self._begun
        return pose

    def check(self, *args, **kwargs):
        t0 = time.perf_counter()
        verdict = super().check(*args, **kwargs)
        self.ticks.append(self._pending + time.perf_counter() - t0)
        return verdict


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["parallel", "garage", "perpendicular", "car_park"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    layers: list[TimedLayer] = []

    def timed_layer(sc, world):
        layer = TimedLayer(sc.safety, sc.vehicle, world.checker, sc.controller.dt)
        layers.append(layer)
        return layer

    pipeline.safety_layer = timed_layer  # the pipeline's own factory, timed
    rows = []
    load_before, t0 = load_average(), time.perf_counter()
    for name in args.scenarios:
        sc = load(ROOT / "scenarios" / f"{name}.yaml")
        ticks, solves = [], []
        for repeat in range(args.repeats):
            layers.clear()
            out = pipeline.run_scenario(sc, repeat, [])
            if repeat == 0:
                continue  # compiles, loads and warms up
            ticks += layers[-1].ticks
            solve = out.results["closed_loop"].solve_ms
            solves += list(solve[solve > 0])
        ms = 1e3 * np.array(ticks)
        rows.append({"scenario": name, "ticks": len(ms), "median_ms": float(np.median(ms)),
                     "p95_ms": float(np.percentile(ms, 95)), "max_ms": float(ms.max()),
                     "nmpc_median_ms": float(np.median(solves))})
        print(f"  {name}: {rows[-1]['median_ms']:.3f} ms median over {len(ms)} ticks", file=sys.stderr, flush=True)
    lines = ["# The safety layer's time per tick", "",
             f"{time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, command `{command()}`, load average "
             f"{load_before} before and {load_average()} after, {time.perf_counter() - t0:.0f} s, run alone.", "",
             "The layer's own wall time per closed-loop tick (its pose update and its check: the sweep of both paths "
             f"and the exact clearance of every sample), over runs 2-{args.repeats} of each scenario (seeds 1-"
             f"{args.repeats - 1}, default disturbances), the first run left out (it compiles and warms up). The "
             "NMPC's median solve of the same ticks for scale.", "",
             "| scenario | ticks | median ms | p95 ms | max ms | NMPC solve median ms |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['scenario']} | {r['ticks']} | {r['median_ms']:.3f} | {r['p95_ms']:.3f} | {r['max_ms']:.3f} | "
              f"{r['nmpc_median_ms']:.2f} |" for r in rows]
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "safety_tick.json").write_text(json.dumps(rows, indent=1) + "\n")
    (args.out / "safety_tick.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
