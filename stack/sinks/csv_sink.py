"""open_loop.csv / closed_loop.csv: the plan's columns plus errors, written row by row as the run goes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stack.core.kinematics import trailer_axle
from stack.core.records import RunContext, RunResult, StepRecord
from stack.sinks.files import PLAN_COLUMNS

RUN_COLUMNS = PLAN_COLUMNS + ("v_r_applied", "delta_f_applied", "e_ct", "e_yaw", "clearance", "solve_ms",
                              "swept_clearance", "safety_stopping")
"""v_r and delta_f are the commands; the applied columns what the actuators delivered; swept_clearance the safety
layer's least clearance this tick (inf unsupervised), safety_stopping 1 where the layer commanded."""


class CsvSink:
    """One CSV per run in ``folder``, flushed every tick so an interrupted run keeps what it did."""

    def __init__(self, folder: Path):
        self._folder = Path(folder)
        self._files: dict[str, object] = {}
        self._vehicle = None

    def begin(self, context: RunContext) -> None:
        self._vehicle = context.rig  # the runs are the simulated rig's

    def step(self, r: StepRecord) -> None:
        f = self._files.get(r.run)
        if f is None:
            f = open(self._folder / f"{r.run}.csv", "w", encoding="utf-8")
            f.write(",".join(RUN_COLUMNS) + "\n")
            self._files[r.run] = f
        xt = trailer_axle(r.x, self._vehicle)
        row = np.concatenate(([r.t], r.x, xt, r.u_command, r.u_applied,
                              [r.e_ct, r.e_yaw, r.clearance, r.diagnostics.solve_ms, r.safety_clearance,
                               float(r.stopping)]))
        f.write(",".join(f"{v:.10g}" for v in row) + "\n")
        f.flush()

    def end_run(self, result: RunResult, metrics: dict) -> None:
        f = self._files.pop(result.run, None)
        if f is not None:
            f.close()

    def close(self, metrics: dict) -> None:
        for f in self._files.values():
            f.close()
        self._files.clear()
